"""The nodes' parameter schemas (:class:`ParamSpec`) and the check of ``--params-file`` / ``-p`` at start-up.

Each node declares its parameters from the one parameter table
(:mod:`susp_ros.parameters`, ``SPECS = node_specs("plant")``) with a
``ParameterDescriptor`` (description with unit, ``FloatingPointRange`` /
``IntegerRange``, read-only flag).  An on-set callback
(:class:`~susp_ros.nodes.base.SuspNode`) rejects NaN, inf, non-positive and
out-of-range values with a reason from :meth:`ParamSpec.check`, which asks
the core's one validator (:mod:`susp_ros.core.rules`): the same words as
``susp eval``.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from ..core.params import read_params_sections, yaml_loader
from ..core.rules import RULES
from ..errors import ConfigError
from ..parameters import ParamSpec as Row
from ..parameters import extra_specs
from ..parameters import node_specs as table_node_specs
from ..parameters import spec as table_spec

__all__ = ["ParamSpec", "node_specs", "start_up_specs", "core_spec", "qos_depth_spec", "FLUSH_SPEC",
           "check_params_files"]

_PARAM_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
                float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


@dataclass(frozen=True)
class ParamSpec(Row):
    """A row of the parameter table (:class:`susp_ros.parameters.ParamSpec`) with its ROS descriptor."""

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if self.by_core:
            # no descriptor range: rclpy would refuse with its own words before :meth:`check` runs,
            # and the core's words are the ones susp eval uses; the range is stated instead
            rule = self.core_rule()
            d.type = _PARAM_TYPES.get(type(self.default), ParameterType.PARAMETER_NOT_SET)
            d.additional_constraints = (f"{rule.describe()} (susp_ros.core.rules)" if rule is not None
                                        else "checked by susp_ros.core.rules")
            return d
        if isinstance(self.default, bool):
            d.type = ParameterType.PARAMETER_BOOL
        elif isinstance(self.default, int):
            d.type = ParameterType.PARAMETER_INTEGER
            if self.lo is not None and self.hi is not None:
                d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)]
        elif isinstance(self.default, float):
            d.type = ParameterType.PARAMETER_DOUBLE
            if self.lo is not None and self.hi is not None:
                d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi),
                                                             step=0.0)]
        elif isinstance(self.default, str):
            d.type = ParameterType.PARAMETER_STRING
            if self.choices:
                d.additional_constraints = "one of: " + ", ".join(self.choices)
        elif isinstance(self.default, list):
            d.type = ParameterType.PARAMETER_STRING_ARRAY
        return d


def _node_spec(row: Row) -> ParamSpec:
    return ParamSpec(**{f.name: getattr(row, f.name) for f in fields(row)})


def node_specs(node: str) -> list[ParamSpec]:
    """The parameters ``node`` declares, from the one table (:func:`susp_ros.parameters.node_specs`)."""
    return [_node_spec(r) for r in table_node_specs(node)]


def start_up_specs(node: str, specs: Iterable[ParamSpec]) -> list[ParamSpec]:
    """``specs`` plus what rclpy (``use_sim_time``, ``start_type_description_service``) or the node's own
    code declares for ``node``: every name a parameter dump of the node holds."""
    own = list(specs)
    names = {s.name for s in own}
    return own + [_node_spec(r) for r in extra_specs(node) if r.name not in names]


def core_spec(name: str, default: Any, description: str, **kw: Any) -> ParamSpec:
    """A :class:`ParamSpec` whose range is the core rule's (:data:`~susp_ros.core.rules.RULES`)."""
    rule = RULES[name]
    return ParamSpec(name, default, description, rule.lo, rule.hi, positive=rule.lo_open and rule.lo == 0.0,
                     core=True, **kw)


def qos_depth_spec(topics: str) -> ParamSpec:
    """The read-only ``qos_depth`` parameter of a node publishing or reading ``topics`` (e.g. ``/road_input``)."""
    return ParamSpec("qos_depth", 10000, f"history depth of {topics} [-]", 10, 1000000, read_only=True)


#: the parameter of every episode node that bounds its end-of-episode flush (:func:`susp_ros.dds.flush`)
FLUSH_SPEC = _node_spec(table_spec("iso_metrics", "flush_timeout"))  # (a section without the car: cheap)


def _params_files(argv: Sequence[str]) -> list[str]:
    files = []
    for i, a in enumerate(argv):
        if a == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
    return files


def _ros_args_scopes(argv: Sequence[str]) -> list[str]:
    """The arguments inside ``--ros-args ... [--]`` scopes (where rcl reads ``-p`` and ``-r``)."""
    out: list[str] = []
    inside = False
    for a in argv:
        if a == "--ros-args":
            inside = True
        elif a == "--":
            inside = False
        elif inside:
            out.append(a)
    return out


def _node_names(argv: Sequence[str], node_name: str) -> set[str]:
    """``node_name`` and the name a ``-r __node:=other`` rename gives it."""
    ros = _ros_args_scopes(argv)
    names = {node_name}
    for i, a in enumerate(ros[:-1]):
        if a in ("-r", "--remap") and ros[i + 1].startswith(("__node:=", "__name:=")):
            names.add(ros[i + 1].split(":=", 1)[1])
    return names


def _param_overrides(argv: Sequence[str], node_name: str) -> list[tuple[str, str]]:
    """``(name, value text)`` of every ``-p`` / ``--param`` override that applies to ``node_name``.

    rcl's forms are ``-p name:=value`` and ``-p node:name:=value`` (for one
    node only); a ``-r __node:=other`` rename makes ``other`` the node's name.

    Raises
    ------
    ConfigError
        For a ``-p`` without ``name:=value``.
    """
    ros = _ros_args_scopes(argv)
    names = _node_names(argv, node_name)
    out = []
    for i, a in enumerate(ros):
        if a not in ("-p", "--param"):
            continue
        rule = ros[i + 1] if i + 1 < len(ros) else ""
        if ":=" not in rule or not rule.split(":=", 1)[0]:
            raise ConfigError(f"bad {a} argument {rule!r}: expected {a} name:=value")
        key, text = rule.split(":=", 1)
        if ":" in key:
            node, key = key.split(":", 1)
            if node.lstrip("/") not in names:
                continue
        out.append((key, text))
    return out


def _check_override(key: str, text: str, spec: ParamSpec) -> None:
    """Raise :class:`ConfigError` unless ``-p key:=text`` (the value read as YAML, as rcl does) fits ``spec``."""
    import yaml

    try:
        value = yaml.load(text, Loader=yaml_loader())  # noqa: S506 - a SafeLoader subclass; 2e5 is a double
    except yaml.YAMLError:
        value = text
    if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
        raise ConfigError(f"-p {key}:={text}: {key} is a double parameter; write {float(value)!r}")
    if isinstance(spec.default, str) and not isinstance(value, str):
        raise ConfigError(f"-p {key}:={text}: {key} is a string parameter, got {type(value).__name__} "
                          f"{value!r} (YAML-quote it)")
    if (reason := spec.check(value)):
        raise ConfigError(f"-p {key}:={text}: {reason}")


def check_params_files(argv: Sequence[str], specs: Iterable[ParamSpec], node_name: str) -> None:
    """Validate ``--params-file`` and ``-p`` arguments before rclpy reads them.

    Sections for this node (``node_name``, ``/node_name``, ``/ns/node_name`` or ``/**/node_name``, as
    the installed files and ``ros2 param dump`` write it) may only hold this node's parameters
    (``specs``), or those rclpy declares for every node (``use_sim_time``,
    ``start_type_description_service``: :func:`start_up_specs`); shared ``/**`` sections may hold
    others'.  A ``-p name:=value`` override (its value read as YAML, as rcl does) must name a
    parameter of this node and satisfy its schema.

    Raises
    ------
    ConfigError
        Naming the file and, for an unknown key of this node or a bad value,
        the key; or naming the ``-p`` parameter and the reason.
    """
    by_name = {s.name: s for s in start_up_specs(node_name, specs)}
    names = _node_names(argv, node_name)
    for key, text in _param_overrides(argv, node_name):
        spec = by_name.get(key)
        if spec is None:
            raise ConfigError(f"-p {key}:={text}: node {node_name!r} has no parameter {key!r}")
        _check_override(key, text, spec)
    for f in _params_files(argv):
        for section, flat in read_params_sections(f).items():  # raises ConfigError naming the file
            own = section.lstrip("/").rsplit("/", 1)[-1] in names and section not in ("/**", "**")
            if not own and section not in ("/**", "**"):
                continue
            for k, v in flat.items():
                spec = by_name.get(k)
                if spec is None:
                    if own:
                        raise ConfigError(f"parameter file {f!r}: unknown key {k!r} for node {node_name!r}")
                    continue
                if (reason := spec.check(v)):
                    raise ConfigError(f"parameter file {f!r}: key {k!r}: {reason}")
