"""Dependencies of the package go only downwards, and no node imports another node.

Read from the source with ``ast`` (every import, inside functions too), so a
lazy import cannot hide a cycle.  Layers, lowest first: the names and
environment modules (``errors``, ``topics``, ``rosenv``, ``dds``), ``core``,
``optim`` / ``episode`` (the episode's protocols, no ROS), ``bag`` with ``config`` and ``parameters``
(the parameter table), ``nodes``, then ``graph`` and the reports, then ``commands`` and ``cli``.
Inside the core the modules have ranks of their own (:data:`CORE_RANK`): a module imports only
modules of a strictly lower rank (or its own subpackage), so neither a cycle nor an upward import
can come back; and no two modules of ``commands`` import each other.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "susp_ros"

#: rank of each part of the package: a module may import only parts of lower or equal rank
RANK = {
    "susp_ros": 0, "errors": 0, "topics": 0, "rosenv": 1, "dds": 1,
    "core": 2, "optim": 3, "episode": 3, "bag": 4, "config": 4, "parameters": 4, "nodes": 5, "studies": 5,
    "graph": 6, "netns": 6, "plots": 6, "animate": 6, "report": 6, "report_frequency": 6, "report_nonlinear": 6,
    "report_studies": 6,
    "commands": 7, "cli": 7,
}
#: rank of each module (or subpackage) of the core, lowest first: imports go to strictly lower ranks only
CORE_RANK = {
    "rules": 0, "jit": 0,
    "params": 1, "iso2631": 1, "road": 1, "discretize": 1,
    "model": 2,
    "control": 3, "lqr": 3, "metrics": 3, "scene": 3,
    "simulate": 4, "frequency": 4, "nonlinear": 4,
    "spectral_comfort": 5,
    "plan": 6,
    "evaluate": 7,
}
#: modules of nodes/ that are not nodes: every node may use them; they use no node
NODE_HELPERS = {"base", "lane", "params", "qos", "runner", "schemas", "convert", "clients", "steptrace", "wire",
                "__init__"}
#: the node that composes the others into one process (its job is to import them)
COMPOSER = "container"


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every ``susp_ros...`` module named by an import statement of ``path``."""
    name = _module(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                names = [target] + [f"{target}.{a.name}" for a in node.names]
            else:
                names = [node.module or ""]
            out.update(n for n in names if n.startswith("susp_ros"))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("susp_ros"))
    return out


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


SOURCES = sorted(ROOT.rglob("*.py"))


def test_every_part_of_the_package_has_a_layer():
    assert {_part(_module(p)) for p in SOURCES} <= set(RANK), sorted({_part(_module(p)) for p in SOURCES} - set(RANK))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT.parent)))
def test_imports_go_only_downwards(path):
    part = _part(_module(path))
    up = sorted(m for m in _imports(path) if _part(m) in RANK and RANK[_part(m)] > RANK[part])
    assert not up, f"{path.relative_to(ROOT.parent)} ({part}, layer {RANK[part]}) imports higher layers: {up}"


def test_no_node_imports_another_node():
    nodes = {p.stem for p in (ROOT / "nodes").glob("*.py")} - NODE_HELPERS
    assert {"plant", "controller", "iso_metrics", "road_profile", "recorder", "player"} <= nodes
    bad = []
    for p in sorted((ROOT / "nodes").glob("*.py")):
        if p.stem == COMPOSER:
            continue
        for m in _imports(p):
            parts = m.split(".")
            if len(parts) >= 3 and parts[1] == "nodes" and parts[2] in nodes and parts[2] != p.stem:
                bad.append(f"{p.stem} -> {parts[2]}")
            if p.stem in NODE_HELPERS and len(parts) >= 3 and parts[1] == "nodes" and parts[2] in nodes:
                bad.append(f"helper {p.stem} -> node {parts[2]}")
    assert not bad, bad


@pytest.mark.parametrize("name", ["errors", "topics", "rosenv", "dds"])
def test_the_lowest_layer_imports_no_ros(name):
    """Names and waits are read by the bag package, graph.py and the launch file without rclpy."""
    tree = ast.parse((ROOT / f"{name}.py").read_text())
    top = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
    mods = {a.name.split(".")[0] for n in top if isinstance(n, ast.Import) for a in n.names} | \
           {(n.module or "").split(".")[0] for n in top if isinstance(n, ast.ImportFrom) and not n.level}
    assert not mods & {"rclpy", "rcl_interfaces", "rosgraph_msgs", "susp_interfaces", "launch", "launch_ros"}, mods


def _core_part(module: str) -> str | None:
    """``susp_ros.core.<part>...`` -> part (None for the package ``susp_ros.core`` or outside the core)."""
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "core" else None


CORE_SOURCES = [p for p in SOURCES if _core_part(_module(p)) is not None]


def test_every_module_of_the_core_has_a_rank():
    assert {_core_part(_module(p)) for p in CORE_SOURCES} == set(CORE_RANK)


@pytest.mark.parametrize("path", CORE_SOURCES, ids=lambda p: str(p.relative_to(ROOT.parent)))
def test_core_imports_go_only_to_lower_ranks(path):
    me = _core_part(_module(path))
    assert me is not None
    targets = {t for m in _imports(path) if (t := _core_part(m)) is not None and t in CORE_RANK and t != me}
    bad = sorted(t for t in targets if CORE_RANK[t] >= CORE_RANK[me])
    assert not bad, (f"{path.relative_to(ROOT.parent)} (core.{me}, rank {CORE_RANK[me]}) imports core modules of "
                     f"its rank or higher: {[(t, CORE_RANK[t]) for t in bad]}")


def test_no_two_commands_import_each_other():
    mods = {p.stem: p for p in (ROOT / "commands").glob("*.py") if p.stem != "__init__"}
    edges = {a: {m.split(".")[2] for m in _imports(p) if m.startswith("susp_ros.commands.")
                 and len(m.split(".")) > 2 and m.split(".")[2] in mods} - {a} for a, p in mods.items()}
    cycles = sorted(f"{a} <-> {b}" for a in edges for b in edges[a] if a < b and a in edges[b])
    assert not cycles, cycles


def test_the_two_protocol_nodes_stay_adapters():
    """The plant and the optimizer nodes keep only their ROS side (the protocols live in episode/ and optim/)."""
    for name in ("plant", "optimizer"):
        n = len((ROOT / "nodes" / f"{name}.py").read_text().splitlines())
        assert n < 200, f"nodes/{name}.py has {n} lines"
