"""ament_python package susp_ros.

ROS 2 executables must live in ``<prefix>/lib/susp_ros/`` (that is where
``ros2 run`` and launch look).  colcon honours ``setup.cfg``'s script
directories, ``pip install`` does not, so every node executable is shipped as
a small launcher installed as a data file into ``lib/susp_ros`` by both.
The launchers are generated from one template at build time, into the build
directory (never the source tree); see ``_LaunchersMixin``.
"""
from __future__ import annotations

import os
import stat
from glob import glob

from setuptools import find_packages, setup

from distutils.command.install_data import install_data as _install_data  # noqa: E402,I100

PACKAGE = "susp_ros"

# executable name -> module whose ``main()`` it runs.  Keep in sync with
# susp_ros/nodes/__init__.py (a test checks it).
NODES = {
    "road_profile": "susp_ros.nodes.road_profile",
    "plant": "susp_ros.nodes.plant",
    "controller": "susp_ros.nodes.controller",
    "iso_metrics": "susp_ros.nodes.iso_metrics",
    "optimizer": "susp_ros.nodes.optimizer",
    "evaluator": "susp_ros.nodes.evaluator",
    "recorder": "susp_ros.nodes.recorder",
    "player": "susp_ros.nodes.player",
    "graph_container": "susp_ros.nodes.container",
    "car_view": "susp_ros.nodes.car_view",
}

def _read(path):
    with open(path) as f:
        return f.read()


LAUNCHER = '''#!/usr/bin/env python3
"""ROS 2 executable {exe!r} of package susp_ros (runs {module}.main)."""
import os
import signal
import sys


def _stopped_while_starting(signum, frame):
    # Ctrl-C or launch's SIGINT / SIGTERM before the node runs (still importing: no node, no DDS
    # participant, no file of its own yet): end at once with code 0, not with a KeyboardInterrupt
    # traceback from the middle of an import and exit code -2, nor through the interpreter's
    # finalisation (a second signal there killed it, and it hung once); the node's own handlers
    # (susp_ros.nodes.runner) replace this one before anything starts
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - exiting whatever the streams do
            pass
    os._exit(0)


for _sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_sig, _stopped_while_starting)

try:
    import rclpy  # noqa: F401
    import susp_ros  # noqa: F401
except ImportError as exc:  # outside the activated environment
    # this file is <prefix>/lib/susp_ros/{exe}: a venv (make setup) or a colcon install
    _prefix = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    if os.path.isfile(os.path.join(_prefix, "bin", "activate")):
        _how = ". " + os.path.join(_prefix, "bin", "activate")
    elif os.path.isfile(os.path.join(os.path.dirname(_prefix), "setup.bash")):
        _how = "source " + os.path.join(os.path.dirname(_prefix), "setup.bash")
    else:
        _how = ". <repo>/.venv/bin/activate   (or, on a ROS 2 install: source install/setup.bash)"
    sys.stderr.write("susp_ros: cannot start {exe!r}: " + str(exc) + "\\n"
                     "Activate the environment first:  " + _how + "\\n")
    sys.exit(1)
from {module} import main  # noqa: E402

sys.exit(main())
'''


def _write_launchers(out_dir: str) -> list[str]:
    """Write one launcher per node into ``out_dir`` (run bits set); return their paths."""
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for exe, module in NODES.items():
        path = os.path.join(out_dir, exe)
        text = LAUNCHER.format(exe=exe, module=module)
        if not os.path.exists(path) or _read(path) != text:
            with open(path, "w") as f:
                f.write(text)
        os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        paths.append(path)
    return paths


class _LaunchersMixin:
    """Add the generated launchers to the data files, written into the *build* directory.

    They are generated when the data files are installed, not when setup.py is
    evaluated, and under the build command's ``build_base`` (``build/`` for
    ``pip install .``; colcon's ``build/susp_ros/build`` for ``colcon build``),
    so nothing is written into the source tree by colcon.
    """

    def finalize_options(self):
        super().finalize_options()
        build_base = self.get_finalized_command("build").build_base
        launchers = _write_launchers(os.path.join(build_base, "launchers"))
        self.data_files = [*(self.data_files or []), ("lib/" + PACKAGE, launchers)]


class install_data(_LaunchersMixin, _install_data):  # noqa: N801
    pass


CMDCLASS = {"install_data": install_data}
try:  # colcon build --symlink-install installs data files with colcon's symlink_data
    from colcon_core.distutils.commands.symlink_data import symlink_data as _symlink_data
except ImportError:
    pass
else:
    class symlink_data(_LaunchersMixin, _symlink_data):  # noqa: N801
        pass

    CMDCLASS["symlink_data"] = symlink_data


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml") + glob("config/*.xml") + glob("config/*.json")
                                                + glob("config/*.csv")
                                                + glob("config/*.rviz"))),
        ("share/" + PACKAGE + "/launch", sorted(glob("launch/*.launch.py"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="susp_ros maintainers",
    maintainer_email="maintainers@susp-ros.org",
    description="ROS 2 simulation and design optimisation of passenger-car suspensions",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["susp = susp_ros.cli:main"]},
    cmdclass=CMDCLASS,
)
