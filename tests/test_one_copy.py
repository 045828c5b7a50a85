"""One copy of the code under test: the tests and every process they start import this source tree.

A module written into this tree's ``susp_ros/`` during the test (a stand-in for an edit) must be
what a child process imports, when started the way the node tests start nodes: the environment of
:func:`susp_ros.rosenv.ros_env` and the interpreter that the launchers' ``#!/usr/bin/env python3``
finds on that environment's PATH, ahead of the copy that ``make setup`` installed into the venv.
"""
from __future__ import annotations

import shutil
import subprocess
import uuid
from pathlib import Path

import susp_ros
from susp_ros.rosenv import exe_path, ros_env

ROOT = Path(__file__).resolve().parent.parent


def _launcher_python(env: dict[str, str]) -> str:
    """The interpreter a node launcher (``#!/usr/bin/env python3``) runs with under ``env``."""
    first = Path(exe_path("plant")).read_text().splitlines()[0]
    assert first == "#!/usr/bin/env python3", first
    py = shutil.which("python3", path=env.get("PATH"))
    assert py is not None, env.get("PATH")
    return py


def test_in_process_imports_this_tree() -> None:
    assert Path(susp_ros.__file__).resolve() == ROOT / "susp_ros" / "__init__.py"


def test_child_process_imports_an_edit_of_this_tree(tmp_path: Path) -> None:
    name = f"_one_copy_probe_{uuid.uuid4().hex[:12]}"
    probe = ROOT / "susp_ros" / f"{name}.py"
    token = uuid.uuid4().hex
    probe.write_text(f"TOKEN = {token!r}\n")
    try:
        env = ros_env()
        code = (f"import susp_ros, susp_ros.{name} as p, susp_ros.nodes as c; "
                "print(p.TOKEN); print(susp_ros.__file__); print(c.__file__)")
        out = subprocess.run([_launcher_python(env), "-c", code], env=env, cwd=tmp_path, capture_output=True,
                             text=True, timeout=120)
    finally:
        probe.unlink()
    assert out.returncode == 0, out.stderr
    got_token, pkg, node_module = out.stdout.split()
    assert got_token == token
    assert Path(pkg).resolve() == ROOT / "susp_ros" / "__init__.py"
    assert Path(node_module).resolve() == ROOT / "susp_ros" / "nodes" / "__init__.py"
