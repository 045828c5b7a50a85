"""Parameter schemas of the nodes (:class:`ParamSpec`) and the check of ``--params-file`` / ``-p`` at start-up.

Each node declares its parameters from :class:`ParamSpec` lists with a
``ParameterDescriptor`` (description with unit, ``FloatingPointRange`` /
``IntegerRange``, read-only flag).  An on-set callback
(:class:`~susp_ros.nodes.base.SuspNode`) rejects NaN, inf, non-positive and
out-of-range values with a reason from :meth:`ParamSpec.check`, which asks
the core's one validator (:mod:`susp_ros.core.rules`): the same words as
``susp eval``.
"""
from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from ..core.params import load_params_file, yaml_loader
from ..core.road import parameter_reason as core_reason
from ..core.rules import LOG_WEIGHT_RULE, RULES, Rule
from ..errors import ConfigError

__all__ = ["ParamSpec", "core_spec", "qos_depth_spec", "FLUSH_SPEC", "check_params_files"]

_PARAM_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
                float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}

#: parameter families whose every member is validated by the core (the same words as ``susp eval``)
_CORE_PREFIXES = ("vehicle.", "design.", "lqr.", "road.")


@dataclass(frozen=True)
class ParamSpec:
    """Schema of one ROS parameter.

    Attributes
    ----------
    name : dotted parameter name
    default : default value (its Python type sets the parameter type)
    description : text, with the unit in brackets
    lo, hi : inclusive range for numbers (None = unbounded)
    positive : reject values <= 0
    read_only : cannot be changed after start-up
    choices : allowed values for strings
    core : validated by the core's rule of the same name (:func:`susp_ros.core.road.parameter_reason`);
        always so for ``vehicle.*``, ``design.*``, ``lqr.*`` and ``road.*``
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    positive: bool = False
    read_only: bool = False
    choices: tuple[str, ...] | None = None
    core: bool = False

    @property
    def by_core(self) -> bool:
        """Checked by the core's rule of this name (:func:`susp_ros.core.rules.reason`)."""
        return self.core or self.name.startswith(_CORE_PREFIXES)

    def rule(self) -> Rule:
        """This number parameter's range as a core :class:`~susp_ros.core.rules.Rule` (the one validator)."""
        lo, lo_open = self.lo, False
        if self.positive and (lo is None or lo <= 0):
            lo, lo_open = 0.0, True
        units = re.findall(r"\[([^\]]*)\]", self.description)
        return Rule(lo, self.hi, lo_open=lo_open, unit=units[-1] if units else "",
                    integer=isinstance(self.default, int))

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if self.by_core:
            # no descriptor range: rclpy would refuse with its own words before :meth:`check` runs,
            # and the core's words are the ones susp eval uses; the range is stated instead
            rule = RULES.get(self.name) or (LOG_WEIGHT_RULE if self.name.startswith("lqr.log_weight.") else None)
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

    def check(self, value: Any) -> str | None:
        """Reason why ``value`` is not acceptable, or None.

        A parameter with a rule in the core (:data:`susp_ros.core.rules.RULES`, ``lqr.*``, ``road.*``)
        is answered by that rule, a number by :meth:`rule`: the core's one validator, with the words
        ``susp eval`` uses.
        """
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f"{self.name} = {value!r} must be a bool"
        if self.by_core:
            return core_reason(self.name, value)
        if isinstance(self.default, int | float):
            return self.rule().reason(self.name, value)
        if isinstance(self.default, str) and self.choices and value not in self.choices:
            return f"{self.name} = {value!r} must be one of {', '.join(self.choices)}"
        return None


def core_spec(name: str, default: Any, description: str, **kw: Any) -> ParamSpec:
    """A :class:`ParamSpec` whose range is the core rule's (:data:`~susp_ros.core.rules.RULES`)."""
    rule = RULES[name]
    return ParamSpec(name, default, description, rule.lo, rule.hi, positive=rule.lo_open and rule.lo == 0.0,
                     core=True, **kw)


def qos_depth_spec(topics: str) -> ParamSpec:
    """The read-only ``qos_depth`` parameter of a node publishing or reading ``topics`` (e.g. ``/road_input``)."""
    return ParamSpec("qos_depth", 10000, f"history depth of {topics} [-]", 10, 1000000, read_only=True)


#: the parameter of every episode node that bounds its end-of-episode flush (:func:`susp_ros.dds.flush`)
FLUSH_SPEC = ParamSpec(
    "flush_timeout", 1.0, "at an episode's end, max wall time to wait until every matched reliable reader "
    "(recorder, topic echo) acknowledged this node's messages; 0 = do not wait [s]", 0.0, 60.0)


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
    names = {node_name}
    for i, a in enumerate(ros[:-1]):
        if a in ("-r", "--remap") and ros[i + 1].startswith(("__node:=", "__name:=")):
            names.add(ros[i + 1].split(":=", 1)[1])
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
        value = yaml.safe_load(text)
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

    Sections for this node (``node_name``, ``/node_name`` or ``/**/node_name``, the node in any
    namespace, as the installed files write it) may only hold this node's parameters; shared
    ``/**`` sections may hold others'.  A
    ``-p name:=value`` override (its value read as YAML, as rcl does) must
    name a parameter of this node and satisfy its schema.

    Raises
    ------
    ConfigError
        Naming the file and, for an unknown key of this node or a bad value,
        the key; or naming the ``-p`` parameter and the reason.
    """
    import yaml

    by_name = {s.name: s for s in specs}
    for key, text in _param_overrides(argv, node_name):
        spec = by_name.get(key)
        if spec is None:
            if key != "use_sim_time":
                raise ConfigError(f"-p {key}:={text}: node {node_name!r} has no parameter {key!r}")
            continue
        _check_override(key, text, spec)
    for f in _params_files(argv):
        load_params_file(f)  # raises ConfigError naming the file
        with open(f) as fh:
            data = yaml.load(fh, Loader=yaml_loader())  # noqa: S506 - SafeLoader reading 1e5 as rcl does
        for section, body in data.items():
            own = section in (node_name, "/" + node_name, "/**/" + node_name)
            if not own and section not in ("/**", "**"):
                continue
            flat = _flatten(body["ros__parameters"])
            for k, v in flat.items():
                spec = by_name.get(k)
                if spec is None:
                    if own and k != "use_sim_time":
                        raise ConfigError(f"parameter file {f!r}: unknown key {k!r} for node {node_name!r}")
                    continue
                if (reason := spec.check(v)):
                    raise ConfigError(f"parameter file {f!r}: key {k!r}: {reason}")


def _flatten(m: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in (m or {}).items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out
