"""The colcon build of both packages succeeds (as on a normal ROS 2 Jazzy install).

One real ``colcon build`` (via ``scripts/colcon_check.sh``, the same steps as
``make colcon-check``) of a copy of this tree in ``tmp_path/ws/src/susp_ros``
against the venv underlay; the results are then checked here independently:
``colcon list`` build types, executables under ``install/susp_ros/lib/susp_ros``,
the ament index, and a shell that sources ``install/setup.bash``.
"""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from susp_ros.rosenv import ros_env

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
COLCON_PATHS = ["--base-paths", "src/susp_ros", "src/susp_ros/msg_defs"]
# the module's first test carries the colcon build of its workspace fixture (up to 900 s)
pytestmark = pytest.mark.timeout(1200)


def _nodes() -> list[str]:
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "NODES" for t in node.targets):
            return list(ast.literal_eval(node.value))
    raise AssertionError("setup.py has no NODES = {...} assignment")


def _underlay_env() -> dict[str, str]:
    env = ros_env()
    env.update(VIRTUAL_ENV=str(VENV), AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f"{VENV / 'bin'}{os.pathsep}{env.get('PATH', '/usr/bin:/bin')}")
    for k in ("COLCON_PREFIX_PATH", "PYTHONPATH", "COLCON_CURRENT_PREFIX"):
        env.pop(k, None)
    return env


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    if not (VENV / "bin" / "colcon").exists():
        pytest.fail(f"colcon is not installed in {VENV} (colcon-common-extensions in requirements.txt; run make setup)")
    ws = tmp_path_factory.mktemp("colcon") / "ws"
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "colcon_check.sh"), str(ws)], env=_underlay_env(),
                          capture_output=True, text=True, timeout=900)
    log = ws / "colcon_check.log"
    assert proc.returncode == 0, (f"colcon_check.sh failed:\n{proc.stdout}\n{proc.stderr}\n--- log tail ---\n"
                                  + (log.read_text()[-4000:] if log.exists() else "(no log)"))
    assert "colcon-check: OK" in proc.stdout
    return ws


def test_colcon_lists_both_packages_with_build_types(workspace):
    out = subprocess.run(["colcon", "list", *COLCON_PATHS], cwd=workspace, env=_underlay_env(),
                         capture_output=True, text=True, timeout=120, check=True).stdout
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.strip()}
    assert set(rows) == {"susp_ros", "susp_interfaces"}, out
    assert rows["susp_ros"][1:] == ["src/susp_ros", "(ros.ament_python)"], out
    assert rows["susp_interfaces"][1:] == ["src/susp_ros/msg_defs", "(ros.ament_cmake)"], out


def test_default_crawl_misses_the_nested_interface_package(workspace):
    """Why the paths must be named: plain ``colcon list`` finds only susp_ros."""
    out = subprocess.run(["colcon", "list", "--names-only"], cwd=workspace, env=_underlay_env(),
                         capture_output=True, text=True, timeout=120, check=True).stdout
    assert out.split() == ["susp_ros"], out


def test_executables_and_ament_index_in_install(workspace):
    install = workspace / "install"
    lib = install / "susp_ros" / "lib" / "susp_ros"
    for exe in [*_nodes(), "susp"]:
        path = lib / exe
        assert path.is_file(), f"{path} missing"
        assert os.access(path, os.X_OK), f"{path} is not executable"
    assert (install / "susp_ros" / "share" / "ament_index" / "resource_index" / "packages" / "susp_ros").is_file()
    assert (install / "susp_ros" / "share" / "susp_ros" / "package.xml").is_file()
    assert (install / "susp_interfaces" / "share" / "ament_index" / "resource_index" / "packages"
            / "susp_interfaces").is_file()
    for sub in ("config", "launch"):
        pattern = "*.yaml" if sub == "config" else "*.launch.py"
        for f in sorted((ROOT / sub).glob(pattern)):
            assert (install / "susp_ros" / "share" / "susp_ros" / sub / f.name).is_file(), f"{f.name} not installed"


def test_build_left_source_tree_clean(workspace):
    src = workspace / "src" / "susp_ros"
    assert not (src / "build").exists(), "setup.py wrote build/ into the source tree under colcon"
    assert not list(src.rglob("*.egg-info")), "an egg-info was written into the source tree"


def test_sourced_install_finds_packages(workspace):
    script = ("import susp_interfaces.msg, susp_ros\n"
              "from ament_index_python.packages import get_package_prefix\n"
              "print(get_package_prefix('susp_ros'))\n"
              "print(susp_interfaces.msg.__file__)\n"
              "print(susp_ros.__file__)\n"
              "m = susp_interfaces.msg.VehicleState(); m.seat_acceleration = 1.5\n"
              "print(m.seat_acceleration)\n")
    proc = subprocess.run(["bash", "-c", '. install/setup.bash && python -c "$0"', script], cwd=workspace,
                          env=_underlay_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    prefix, interfaces_file, susp_file, value = proc.stdout.split()
    assert prefix == str(workspace / "install" / "susp_ros")
    assert interfaces_file.startswith(str(workspace / "install" / "susp_interfaces") + "/")
    assert susp_file.startswith(str(workspace / "install" / "susp_ros") + "/")
    assert value == "1.5"


def test_installed_launcher_outside_environment_prints_how_to_source(workspace):
    """A colcon-installed node run without the ROS environment: a hint, no traceback."""
    python = next((p for p in ("/usr/bin/python3", "/root/.pyenv/versions/3.11.7/bin/python3")
                   if Path(p).exists() and subprocess.run([p, "-c", "import rclpy"], capture_output=True,
                                                          env={"PATH": "/usr/bin:/bin"}).returncode != 0), None)
    if python is None:
        pytest.skip("no Python without rclpy on this machine")
    exe = workspace / "install" / "susp_ros" / "lib" / "susp_ros" / "plant"
    env = {"PATH": "/usr/bin:/bin", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "ROS_DOMAIN_ID": os.environ.get("ROS_DOMAIN_ID", "42")}
    proc = subprocess.run([python, str(exe)], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stdout + proc.stderr
    assert f"source {workspace / 'install' / 'setup.bash'}" in proc.stderr, proc.stderr

