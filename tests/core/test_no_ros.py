"""The numerical core imports no ROS at all."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "susp_ros" / "core"
ROS_PREFIXES = ("rclpy", "rosidl", "rcl", "susp_interfaces", "std_msgs", "builtin_interfaces", "rosgraph",
                "rosbag2", "ament_index_python", "launch", "geometry_msgs", "sensor_msgs")
EXPECTED = {"discretize", "evaluate", "iso2631", "lqr", "metrics", "model", "params", "road", "simulate"}


def core_modules() -> list[str]:
    """Every module below susp_ros/core (sub-packages too), dotted relative to it: ``road.iso8608``."""
    out = []
    for p in CORE.rglob("*.py"):
        parts = p.relative_to(CORE).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts:
            out.append(".".join(parts))
    return sorted(out)


def test_core_module_list_is_complete():
    assert EXPECTED <= {m.split(".")[0] for m in core_modules()}


def test_core_imports_no_ros():
    mods = ["susp_ros.core", "susp_ros.errors"] + [f"susp_ros.core.{m}" for m in core_modules()]
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in mods)
        # exercise the lazy imports too (python-control inside lqr, yaml inside params)
        + "from susp_ros.core.evaluate import evaluate, EpisodeConfig\n"
        + "from susp_ros.core.params import PAPER_DESIGNS\n"
        + "evaluate(PAPER_DESIGNS['paper-ga-active'], EpisodeConfig(mode='active', duration=1.0))\n"
        + f"prefixes = {ROS_PREFIXES!r}\n"
        + "bad = sorted(m for m in sys.modules if m.split('.')[0] in prefixes or m.startswith(prefixes[:5]))\n"
        + "assert not bad, bad\n"
        + "print('ok', len(sys.modules))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    # a ROS-sourced shell may add ROS site-packages to the path; that must not matter
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("ok")


def test_core_sources_name_no_ros_package():
    """Static check as well: no import statement of a ROS package in the core's source."""
    for path in [*CORE.rglob("*.py"), ROOT / "susp_ros" / "errors.py"]:
        for n, line in enumerate(path.read_text().splitlines(), 1):
            s = line.strip()
            if s.startswith(("import ", "from ")):
                mod = s.split()[1].lstrip(".")
                assert mod.split(".")[0] not in ROS_PREFIXES, f"{path.name}:{n}: {s}"
