"""Shared set-up of the suite: one copy of the code under test, the ROS environment, the test tiers.

One copy of the code under test
    The source tree of these tests is put first on ``sys.path`` *and* on
    ``PYTHONPATH``, so the tests and every process they start (node
    executables under ``<venv>/lib/susp_ros``, ``python -m susp_ros.cli``,
    helper scripts) import ``susp_ros`` from this tree, ahead of the copy that
    ``make setup`` installed into the venv's site-packages, whichever venv runs
    them: edit a file, run any test, and it tests that file
    (tests/test_one_copy.py).  The installed data files (share/susp_ros: the
    ament index, parameter files, launch files) are refreshed by ``make setup``
    when they change, which ``make test`` runs first.

ROS environment
    Localhost discovery and one ``ROS_DOMAIN_ID`` for the whole run, chosen
    before any rclpy context exists; each worker of ``pytest -n N`` has its
    own, from its own share of the domain ids (``SUSP_ROS_DOMAIN_IDS``).

Tiers
    Every test gets exactly one of the markers ``core``, ``ros``, ``e2e`` or
    ``packaging`` (registered in pyproject.toml) from its directory or file
    (:data:`TIER_OF_FILE`, then :data:`TIER_OF_DIR`); a test or module that
    carries one of them explicitly keeps its own.  ``pytest -m core`` runs the
    pure tier.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
sys.path.insert(0, str(ROOT))
os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT), *[p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                                                         if p and Path(p).resolve() != ROOT]])

from susp_ros.rosenv import discovery_defaults, pick_domain_id  # noqa: E402

discovery_defaults(os.environ)
if os.environ.get("PYTEST_XDIST_WORKER", "").startswith("gw"):
    # a worker of `pytest -n N` (scripts/run_tests.sh): its own share of the domain ids 5..94, and its own
    # run domain (each worker inherited the controller's), so that workers never hear each other
    _k, _n = int(os.environ["PYTEST_XDIST_WORKER"][2:]), int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    _size = 90 // max(_n, 1)
    os.environ["SUSP_ROS_DOMAIN_IDS"] = f"{5 + _k * _size}-{5 + (_k + 1) * _size - 1}"
    os.environ["ROS_DOMAIN_ID"] = str(pick_domain_id())
os.environ.setdefault("ROS_DOMAIN_ID", str(pick_domain_id()))
os.environ.setdefault("MPLBACKEND", "Agg")

TIERS = ("core", "ros", "e2e", "packaging")
#: tier of a test file (path relative to tests/), before its directory's
TIER_OF_FILE = {
    "bag/test_units.py": "core",          # pure parts of the bag package, no process
    "bag/test_reader_errors.py": "core",  # damaged files read back, no process
    "bag/test_live.py": "e2e",            # susp bag metrics on a live `susp sim`
    "nodes/test_sim_cli.py": "e2e",       # `susp sim` as a user runs it
    "nodes/test_optimize_bounds.py": "e2e",  # `susp optimize --bounds` through the optimizer node
    "nodes/test_road_flags_graph.py": "e2e",  # `susp sim` / `susp optimize` with the road flags
    "test_plots.py": "e2e",               # the demo's 22 paper figures rendered (matplotlib, seconds each)
    "test_plots_frequency.py": "e2e",     # `susp freq` figures
    "test_frequency_cli.py": "e2e",       # `susp freq` / `susp eval --method spectral` as a user runs them
    "test_nonsense_input.py": "e2e",      # every command given nonsense, in a subprocess each
    "test_dds.py": "ros",
    "test_colcon.py": "packaging",
    "test_packaging.py": "packaging",
    "test_setup_script.py": "packaging",
    "test_one_copy.py": "packaging",
}
#: tier of a directory under tests/ (files at the top level not in TIER_OF_FILE are core)
TIER_OF_DIR = {"core": "core", "optim": "core", "nodes": "ros", "bag": "ros"}


def tier_of(path: Path) -> str:
    """The tier of the test file ``path`` by its place under tests/."""
    rel = path.resolve().relative_to(TESTS).as_posix()
    if rel in TIER_OF_FILE:
        return TIER_OF_FILE[rel]
    top = rel.split("/", 1)[0] if "/" in rel else ""
    return TIER_OF_DIR.get(top, "core")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if not any(item.get_closest_marker(t) for t in TIERS):
            item.add_marker(getattr(pytest.mark, tier_of(Path(str(item.fspath)))))


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT
