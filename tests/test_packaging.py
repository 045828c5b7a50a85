"""The installed package is what ``ros2 run`` and launch look for, and the venv is usable.

Checks the real install made by ``make setup`` in the venv this test runs in
(``sys.prefix``): the ament index, ``share/susp_ros``, every node executable
under ``lib/susp_ros`` with its run bit, the ``susp`` command, both
package.xml files against catkin_pkg, what ``. .venv/bin/activate`` gives a
fresh shell, and what a node launcher says when run outside the environment.
"""
from __future__ import annotations

import ast
import os
import shlex
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
LIB = VENV / "lib" / "susp_ros"
SHARE = VENV / "share" / "susp_ros"
OUTSIDE_PYTHONS = ("/usr/bin/python3", "/root/.pyenv/versions/3.11.7/bin/python3")
CLEAN_ENV = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root"), "LANG": "C.UTF-8",
             "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": os.environ.get("ROS_DOMAIN_ID", "42")}


def nodes() -> dict[str, str]:
    """setup.py's NODES, read with ast (setup.py is never imported)."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "NODES" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no NODES = {...} assignment")


@pytest.fixture(scope="module", autouse=True)
def _in_venv():
    if sys.prefix == sys.base_prefix:
        pytest.fail("run the tests with the project's venv (. .venv/bin/activate; make test)")


def _bash(script: str, env: dict[str, str] | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    """Run ``script`` in a fresh ``bash -c`` with a minimal environment (like a new login shell)."""
    return subprocess.run(["bash", "-c", script], env={**CLEAN_ENV, **(env or {})}, capture_output=True,
                          text=True, timeout=timeout)


# --- ament index and share/ -------------------------------------------------

def test_registered_in_ament_index_under_venv_prefix(monkeypatch):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(VENV))  # what activate sets
    assert get_package_prefix("susp_ros") == sys.prefix
    assert get_package_share_directory("susp_ros") == str(SHARE)
    assert get_package_prefix("susp_interfaces") == sys.prefix
    assert (VENV / "share" / "ament_index" / "resource_index" / "packages" / "susp_ros").is_file()


def test_package_xml_installed():
    from catkin_pkg.package import parse_package
    installed = SHARE / "package.xml"
    assert installed.is_file()
    pkg = parse_package(str(installed))
    assert pkg.name == "susp_ros"
    assert pkg.get_build_type() == "ament_python"
    assert pkg.version == parse_package(str(ROOT / "package.xml")).version


@pytest.mark.parametrize("sub,pattern", [("config", "*.yaml"), ("config", "*.xml"), ("config", "*.json"),
                                         ("config", "*.rviz"), ("config", "*.csv"), ("launch", "*.launch.py")])
def test_config_and_launch_files_installed(sub, pattern):
    for f in sorted((ROOT / sub).glob(pattern)):
        installed = SHARE / sub / f.name
        assert installed.is_file(), f"{f.relative_to(ROOT)} is not installed to {installed}"


# --- executables ---------------------------------------------------------------

def test_nodes_declared():
    n = nodes()
    assert n, "setup.py declares no node executables"
    for exe, module in n.items():
        assert exe.isidentifier() and module.startswith("susp_ros.nodes."), (exe, module)


@pytest.mark.parametrize("exe", sorted(nodes()))
def test_node_executable_installed(exe):
    path = LIB / exe
    assert path.is_file(), f"{path} missing (ros2 run susp_ros {exe} would say 'No executable found')"
    mode = path.stat().st_mode
    assert mode & stat.S_IXUSR and mode & stat.S_IXGRP and mode & stat.S_IXOTH, f"{path} lacks its run bits"
    assert os.access(path, os.X_OK)
    text = path.read_text()
    assert text.startswith("#!"), f"{path} has no shebang"
    assert f"from {nodes()[exe]} import main" in text


def test_susp_on_venv_path():
    susp = VENV / "bin" / "susp"
    assert susp.is_file() and os.access(susp, os.X_OK)
    proc = subprocess.run([str(susp), "--help"], capture_output=True, text=True, timeout=60,
                          env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert proc.returncode == 0, proc.stderr
    assert "usage: susp" in proc.stdout


# --- package.xml of both packages ----------------------------------------------

@pytest.mark.parametrize("rel,name,build_type", [("package.xml", "susp_ros", "ament_python"),
                                                  ("msg_defs/package.xml", "susp_interfaces", "ament_cmake")])
def test_package_xml_parses_and_validates(rel, name, build_type):
    from catkin_pkg.package import parse_package
    warnings: list[str] = []
    pkg = parse_package(str(ROOT / rel), warnings=warnings)
    pkg.validate(warnings=warnings)  # raises InvalidPackage on e.g. a fake maintainer e-mail
    assert not warnings, warnings
    assert pkg.package_format == 3
    assert pkg.name == name
    assert pkg.get_build_type() == build_type
    if name == "susp_interfaces":
        assert "rosidl_interface_packages" in [g.name for g in pkg.member_of_groups]
    else:
        deps = {d.name for d in pkg.exec_depends + pkg.build_depends}
        assert {"rclpy", "susp_interfaces", "std_msgs"} <= deps


# Every dependency key must resolve with rosdep on a normal ROS 2 Jazzy install
# (`rosdep install` fails on one unknown key). Checked against ros/rosdistro:
# jazzy/distribution.yaml (ROS packages) and rosdep/{base,python}.yaml (system
# and pip keys). pymoo has no key (installed with pip, docs/colcon.md). A new
# dependency goes here after checking it there.
ROS_PACKAGES = {"action_msgs", "ament_cmake", "ament_index_python", "builtin_interfaces", "rcl_interfaces",
                "rclpy", "ros2launch", "rosgraph_msgs", "rosidl_default_generators", "rosidl_default_runtime",
                "std_msgs", "susp_interfaces",
                # common_interfaces and geometry2 in jazzy/distribution.yaml (the car_view node)
                "geometry_msgs", "visualization_msgs", "tf2_msgs"}
ROSDEP_KEYS = {"mcap-ros2-support", "python-control-pip", "python3-catkin-pkg", "python3-matplotlib",
               "python3-numpy", "python3-pytest", "python3-scipy", "python3-yaml"}


@pytest.mark.parametrize("rel", ["package.xml", "msg_defs/package.xml"])
def test_dependencies_are_known_rosdep_keys(rel):
    from catkin_pkg.package import parse_package
    pkg = parse_package(str(ROOT / rel))
    deps = {d.name for d in (pkg.build_depends + pkg.buildtool_depends + pkg.build_export_depends
                             + pkg.exec_depends + pkg.test_depends)}
    unknown = sorted(deps - ROS_PACKAGES - ROSDEP_KEYS)
    assert not unknown, (f"{rel}: {unknown} not verified as Jazzy packages or rosdep keys "
                         "(see ros/rosdistro rosdep/python.yaml; e.g. control is 'python-control-pip')")


# --- activate ----------------------------------------------------------------------

def test_activate_gives_the_whole_environment():
    activate = shlex.quote(str(VENV / "bin" / "activate"))
    proc = _bash(f". {activate} && . {activate} && "  # twice: no duplicate entries
                 'echo "APP=$AMENT_PREFIX_PATH"; echo "RADR=$ROS_AUTOMATIC_DISCOVERY_RANGE"; '
                 'echo "FDDS=$FASTRTPS_DEFAULT_PROFILES_FILE"; '
                 'echo "PLANT=$(command -v plant)"; echo "SUSP=$(command -v susp)"; '
                 'python -c "import susp_interfaces.msg as m; m.VehicleState(); m.RoadInput(); '
                 'm.ActuatorCommand(); from ament_index_python.packages import get_package_prefix as g; '
                 'print(\'PREFIX=\' + g(\'susp_ros\'))"')
    assert proc.returncode == 0, proc.stderr
    out = dict(line.split("=", 1) for line in proc.stdout.splitlines() if "=" in line)
    assert out["APP"] == str(VENV)
    assert out["RADR"] == "LOCALHOST"
    assert out["FDDS"] == str(SHARE / "config" / "fastdds_discovery.xml")
    assert out["PLANT"] == str(LIB / "plant")
    assert out["SUSP"] == str(VENV / "bin" / "susp")
    assert out["PREFIX"] == str(VENV)


def test_activate_keeps_user_settings():
    activate = shlex.quote(str(VENV / "bin" / "activate"))
    proc = _bash(f'. {activate} && echo "RADR=$ROS_AUTOMATIC_DISCOVERY_RANGE"; echo "APP=$AMENT_PREFIX_PATH"; '
                 'echo "FDDS=$FASTRTPS_DEFAULT_PROFILES_FILE"',
                 env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "AMENT_PREFIX_PATH": "/opt/ros/jazzy",
                      "FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"})
    assert proc.returncode == 0, proc.stderr
    out = dict(line.split("=", 1) for line in proc.stdout.splitlines() if "=" in line)
    assert out["RADR"] == "SUBNET"
    assert out["FDDS"] == "/etc/mine.xml"
    assert out["APP"] == f"{VENV}:/opt/ros/jazzy"


# --- outside the environment -----------------------------------------------------------

def _python_without_rclpy() -> str:
    for p in OUTSIDE_PYTHONS:
        if Path(p).exists() and subprocess.run([p, "-c", "import rclpy"], env=CLEAN_ENV,
                                               capture_output=True).returncode != 0:
            return p
    pytest.skip("no Python without rclpy on this machine")


@pytest.mark.parametrize("how", ["python", "shebang"])
def test_launcher_outside_environment_prints_how_to_activate(how):
    exe = LIB / "plant"
    if how == "python":
        cmd = ["/usr/bin/env", "-i", "PATH=/usr/bin:/bin", "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST",
               f"ROS_DOMAIN_ID={CLEAN_ENV['ROS_DOMAIN_ID']}", _python_without_rclpy(), str(exe)]
    else:  # `#!/usr/bin/env python3` finds the system python on a PATH without the venv
        if subprocess.run(["python3", "-c", "import rclpy"], env=CLEAN_ENV, capture_output=True).returncode == 0:
            pytest.skip("the python3 on /usr/bin:/bin has rclpy")
        cmd = [str(exe)]
    proc = subprocess.run(cmd, env=CLEAN_ENV, capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stderr
    assert "Activate the environment" in proc.stderr
    assert f". {VENV / 'bin' / 'activate'}" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) <= 3
