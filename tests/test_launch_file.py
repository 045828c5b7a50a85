"""``launch/sim.launch.py`` starts what :class:`susp_ros.graph.Graph` starts, with Jazzy's launch API.

launch / launch_ros are not installable here, so the launch file runs
against minimal stand-ins of the launch modules that record their arguments
and resolve substitutions the way launch does.  The stand-ins accept only
what Jazzy's first release (launch 3.4.2, launch_ros 0.26.5) accepts where
it matters: ``PathJoinSubstitution`` items are ``str`` or substitutions
(``launch.utilities.normalize_to_list_of_substitutions`` raises TypeError on
anything else, e.g. a nested list), and a parameter file given as a list of
substitutions is their concatenation (``launch_ros.parameter_descriptions.ParameterFile``).
Only names that exist in those releases' modules can be imported.
"""
from __future__ import annotations

import importlib.util
import os
import sys
import types
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAUNCH_FILE = ROOT / "launch" / "sim.launch.py"

#: public names of launch.substitutions in launch 3.4.2 (launch/substitutions/__init__.py);
#: the ones the stand-ins implement are a subset
JAZZY_SUBSTITUTIONS = {
    "AnonName", "AllSubstitution", "AndSubstitution", "AnySubstitution", "NotSubstitution", "OrSubstitution",
    "Command", "EnvironmentVariable", "EqualsSubstitution", "FileContent", "FindExecutable", "IfElseSubstitution",
    "LaunchConfiguration", "LaunchLogDir", "LocalSubstitution", "NotEqualsSubstitution", "PathJoinSubstitution",
    "PythonExpression", "SubstitutionFailure", "TextSubstitution", "ThisLaunchFile", "ThisLaunchFileDir",
}
#: keyword arguments of launch_ros.actions.Node.__init__ in launch_ros 0.26.5
JAZZY_NODE_KWARGS = {
    "executable", "package", "name", "namespace", "exec_name", "parameters", "remappings", "ros_arguments",
    "arguments", "output", "condition", "respawn", "respawn_delay", "emulate_tty", "additional_env",
    "cwd", "env", "prefix", "sigterm_timeout", "sigkill_timeout", "on_exit", "shell", "log_cmd", "cached_output",
}


class Substitution:
    def perform(self, ctx: dict[str, Any]) -> str:
        raise NotImplementedError


def _normalize(items: Any) -> list[Any]:
    """launch 3.4.2's normalize_to_list_of_substitutions: str, a substitution, or an iterable of those."""
    if isinstance(items, str | Substitution):
        return [items]
    out = []
    for x in items:
        if not isinstance(x, str | Substitution):
            raise TypeError(f"Failed to normalize given item of type '{type(x)}', when only "
                            "'str' or 'launch.Substitution' were expected.")
        out.append(x)
    return out


def perform(value: Any, ctx: dict[str, Any]) -> str:
    """The text of a str, a substitution, or a list of them (concatenated, as launch does)."""
    return "".join(x if isinstance(x, str) else x.perform(ctx) for x in _normalize(value))


class LaunchConfiguration(Substitution):
    def __init__(self, variable_name: str) -> None:
        self.name = variable_name

    def perform(self, ctx: dict[str, Any]) -> str:
        return ctx["args"][self.name]


class PathJoinSubstitution(Substitution):
    def __init__(self, substitutions: Any) -> None:
        self.items = _normalize(substitutions)

    def perform(self, ctx: dict[str, Any]) -> str:
        return os.path.join(*[perform(x, ctx) for x in self.items])


class FindPackageShare(Substitution):
    def __init__(self, package: str) -> None:
        self.package = package

    def perform(self, ctx: dict[str, Any]) -> str:
        return ctx["share"][self.package]


class DeclareLaunchArgument:
    def __init__(self, name: str, *, default_value: Any = None, description: str = "", choices: Any = None) -> None:
        self.name, self.default_value, self.description = name, default_value, description


class OpaqueFunction:
    def __init__(self, *, function: Any, args: Any = None, kwargs: Any = None) -> None:
        self.function, self.args, self.kwargs = function, list(args or []), dict(kwargs or {})


class LaunchContext(dict):
    """What an OpaqueFunction's function gets: ``launch_configurations`` (and, here, the stand-ins' ctx)."""

    @property
    def launch_configurations(self) -> dict[str, str]:
        return self["args"]


class IfCondition:
    def __init__(self, predicate_expression: Any) -> None:
        self.predicate = predicate_expression

    def evaluate(self, ctx: dict[str, Any]) -> bool:
        text = perform(self.predicate, ctx).strip().lower()
        if text not in ("true", "false", "1", "0"):
            raise ValueError(f"IfCondition: {text!r} is not a boolean")
        return text in ("true", "1")


class Node:
    def __init__(self, **kw: Any) -> None:
        unknown = set(kw) - JAZZY_NODE_KWARGS
        assert not unknown, f"launch_ros 0.26 Node has no argument(s) {unknown}"
        self.kw = kw
        for p in kw.get("parameters", []):  # launch_ros normalize_parameters: a dict or a path
            if not isinstance(p, dict):
                _normalize(p)

    def parameter_files(self, ctx: dict[str, Any]) -> list[str]:
        return [perform(p, ctx) for p in self.kw.get("parameters", []) if not isinstance(p, dict)]

    def parameter_dict(self, ctx: dict[str, Any]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for p in self.kw.get("parameters", []):
            if isinstance(p, dict):
                out.update({k: v if isinstance(v, bool | int | float) else perform(v, ctx) for k, v in p.items()})
        return out


class LaunchDescription:
    def __init__(self, initial_entities: Any = None) -> None:
        self.entities = list(initial_entities or [])


def _module(name: str, **attrs: Any) -> types.ModuleType:
    m = types.ModuleType(name)
    m.__dict__.update(attrs)
    return m


@pytest.fixture(scope="module")
def description() -> LaunchDescription:
    """``generate_launch_description()`` of the launch file, run against the stand-ins."""
    fakes = {
        "launch": _module("launch", LaunchDescription=LaunchDescription, Substitution=Substitution),
        "launch.actions": _module("launch.actions", DeclareLaunchArgument=DeclareLaunchArgument,
                                  OpaqueFunction=OpaqueFunction),
        "launch.conditions": _module("launch.conditions", IfCondition=IfCondition),
        "launch.substitutions": _module("launch.substitutions", LaunchConfiguration=LaunchConfiguration,
                                        PathJoinSubstitution=PathJoinSubstitution),
        "launch_ros": _module("launch_ros"),
        "launch_ros.actions": _module("launch_ros.actions", Node=Node),
        "launch_ros.substitutions": _module("launch_ros.substitutions", FindPackageShare=FindPackageShare),
    }
    assert set(vars(fakes["launch.substitutions"])) & JAZZY_SUBSTITUTIONS == {"LaunchConfiguration",
                                                                              "PathJoinSubstitution"}
    saved = {k: sys.modules.get(k) for k in fakes}
    sys.modules.update(fakes)
    try:
        spec = importlib.util.spec_from_file_location("sim_launch", LAUNCH_FILE)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod.generate_launch_description()
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v


def _args(ld: LaunchDescription) -> dict[str, DeclareLaunchArgument]:
    return {e.name: e for e in ld.entities if isinstance(e, DeclareLaunchArgument)}


def _ctx(ld: LaunchDescription, share: Path, **overrides: str) -> dict[str, Any]:
    args = {n: a.default_value for n, a in _args(ld).items()}
    args.update(overrides)
    return {"args": args, "share": {"susp_ros": str(share)}}


def _graph(**kw: Any) -> Any:
    from susp_ros.graph import Graph
    g = Graph(**kw)
    g.stop()  # nothing started: only removes its temporary directory
    return g


def test_stand_in_rejects_a_nested_list_as_launch_3_4_does():
    with pytest.raises(TypeError, match="Failed to normalize given item of type"):
        PathJoinSubstitution([FindPackageShare("susp_ros"), "config", ["design_", LaunchConfiguration("d"), ".yaml"]])


def test_declared_arguments(description):
    args = _args(description)
    assert set(args) == {"design", "record", "bag_dir", "law", "namespace", "view"}
    assert args["record"].default_value == "false"
    assert args["view"].default_value == "false"
    from susp_ros.core.control import LAWS
    from susp_ros.nodes.controller import SPECS
    law = next(s for s in SPECS if s.name == "law")
    assert args["law"].default_value == law.default  # the node's own default: launching changes nothing
    assert all(name in args["law"].description for name in LAWS)
    for a in args.values():
        assert a.description


def test_nodes_are_the_graph_nodes(description):
    from susp_ros.graph import GRAPH_NODES

    nodes = [e for e in description.entities if isinstance(e, Node) and "condition" not in e.kw]
    assert [n.kw["executable"] for n in nodes] == list(GRAPH_NODES)
    assert [n.kw["name"] for n in nodes] == list(GRAPH_NODES)
    assert all(n.kw["package"] == "susp_ros" for n in nodes)


@pytest.mark.parametrize("design", sorted(p.stem[len("design_"):] for p in (ROOT / "config").glob("design_*.yaml")))
def test_parameter_files_are_the_graphs(description, design):
    """Every graph node gets Graph's default files, then config/design_<design>.yaml (an existing file)."""
    from susp_ros.config import config_dir

    cfg = config_dir()
    ctx = _ctx(description, cfg.parent, design=design)
    design_file = cfg / f"design_{design}.yaml"
    assert design_file.is_file()
    want = _graph(params_files=[design_file]).params_files
    for n in description.entities:
        if isinstance(n, Node) and "condition" not in n.kw:
            assert n.parameter_files(ctx) == want, n.kw["name"]
            # the controller's law comes from the launch argument `law` (default: the node's default)
            assert n.parameter_dict(ctx) == ({"law": "lqr"} if n.kw["name"] == "controller" else {})


def test_default_design_exists(description):
    from susp_ros.config import config_dir

    default = _args(description)["design"].default_value
    assert (config_dir() / f"design_{default}.yaml").is_file()
    for name in ("paper_ga_passive", "paper_ga_active", "paper_sa_passive", "paper_sa_active"):
        assert name in _args(description)["design"].description


@pytest.mark.parametrize("record,started", [("false", False), ("true", True)])
def test_recorder_as_the_graph_starts_it(description, tmp_path, record, started):
    recs = [e for e in description.entities if isinstance(e, Node) and e.kw["executable"] == "recorder"]
    assert len(recs) == 1
    rec = recs[0]
    ctx = _ctx(description, tmp_path, record=record, bag_dir=str(tmp_path / "bags"))
    assert rec.kw["condition"].evaluate(ctx) is started
    assert rec.kw["name"] == "recorder"
    assert rec.parameter_files(ctx) == []
    assert rec.parameter_dict(ctx) == _graph(record_dir=tmp_path / "bags").recorder_params()


def test_every_executable_is_installed_by_setup_py(description):
    import ast

    tree = ast.parse((ROOT / "setup.py").read_text())
    nodes = next(ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
                 and any(getattr(t, "id", "") == "NODES" for t in n.targets))
    for e in description.entities:
        if isinstance(e, Node):
            assert e.kw["executable"] in nodes


@pytest.mark.parametrize("view,started", [("false", False), ("true", True)])
def test_car_view_behind_the_view_argument(description, view, started):
    """``view:=true`` starts car_view with the graph's parameter files, as ``Graph(view=True)`` does."""
    from susp_ros.config import config_dir

    cfg = config_dir()
    views = [e for e in description.entities if isinstance(e, Node) and e.kw["executable"] == "car_view"]
    assert len(views) == 1
    ctx = _ctx(description, cfg.parent, view=view)
    assert views[0].kw["condition"].evaluate(ctx) is started
    assert views[0].kw["name"] == "car_view"
    want = _graph(params_files=[cfg / "design_paper_ga_passive.yaml"], view=True).params_files
    assert views[0].parameter_files(ctx) == want


def _check(ld: LaunchDescription) -> OpaqueFunction:
    """The launch file's argument check: the one OpaqueFunction, before every node."""
    entities = ld.entities
    checks = [i for i, e in enumerate(entities) if isinstance(e, OpaqueFunction)]
    assert len(checks) == 1
    assert all(i > checks[0] for i, e in enumerate(entities) if isinstance(e, Node))
    assert all(i < checks[0] for i, e in enumerate(entities) if isinstance(e, DeclareLaunchArgument))
    return entities[checks[0]]


def test_default_arguments_pass_the_check(description):
    from susp_ros.config import config_dir

    check = _check(description)
    assert check.function(LaunchContext(_ctx(description, config_dir().parent))) == []


@pytest.mark.parametrize("name,value,valid", [
    ("design", "paper_ga_activ", "paper_ga_active, paper_ga_passive, paper_sa_active, paper_sa_passive"),
    ("law", "nonsense", "lqr, skyhook, groundhook, hybrid, semi_skyhook"),
    ("record", "yes", "true, false, 1, 0"),
    ("view", "maybe", "true, false, 1, 0"),
    ("namespace", "/0g", "not a valid ROS namespace"),
])
def test_a_bad_argument_stops_the_launch_with_one_line(description, name, value, valid):
    """launch prints an OpaqueFunction's exception as one line and starts nothing after it (launch_service.py:
    'Caught exception in launch (see debug for traceback): <message>')."""
    from susp_ros.config import config_dir
    from susp_ros.core.control import LAWS

    assert ", ".join(LAWS) == "lqr, skyhook, groundhook, hybrid, semi_skyhook"  # the oracle's list is the core's
    check = _check(description)
    with pytest.raises(ValueError) as err:
        check.function(LaunchContext(_ctx(description, config_dir().parent, **{name: value})))
    text = str(err.value)
    assert "\n" not in text and f"{name}:={value!r}" in text and valid in text, text


def test_every_design_file_and_law_passes(description):
    from susp_ros.config import config_dir
    from susp_ros.core.control import LAWS

    check = _check(description)
    designs = [p.stem[len("design_"):] for p in config_dir().glob("design_*.yaml")]
    for d in designs:
        for law in LAWS:
            for rec in ("true", "False"):
                ctx = _ctx(description, config_dir().parent, design=d, law=law, record=rec, namespace="/g0")
                assert check.function(LaunchContext(ctx)) == []
