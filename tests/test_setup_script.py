"""``make setup``: idempotent, and one clear line (no success stamp) on bad input.

Real runs of ``make setup`` / ``scripts/setup.sh``:

* a second run with nothing changed is fast (< 15 s) and neither installs nor builds;
* no network to the package registries (pip pointed at a closed port on
  127.0.0.1, this machine's pip config and local wheel folders neutralised):
  non-zero exit, exactly one ``make setup: FAILED:`` line naming pip and the
  registry, no ``.susp_setup_ok`` stamp in that venv;
* a broken venv (``bin/python`` a dangling symlink or a non-executable file,
  no ``bin/activate``, or a venv moved after creation): one FAILED line saying
  it is broken and how to fix it, no stamp (a stale one is removed), and
  nothing installed anywhere else.
"""
from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
STAMP = ".susp_setup_ok"
FAILED = "make setup: FAILED:"


def _fresh_shell_env(**extra: str) -> dict[str, str]:
    """The caller's environment without the project venv (like a new terminal), plus ``extra``."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("VIRTUAL_ENV", "PYTHONHOME", "PYTHONPATH", "AMENT_PREFIX_PATH", "SUSP_VENV", "PYTHON")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "/usr/bin:/bin").split(os.pathsep)
                                  if p and Path(p).resolve() != (VENV / "bin").resolve())
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.update(extra)
    return env


def _offline_pip_env(**extra: str) -> dict[str, str]:
    """pip with no registry: no config files, no find-links, index on a closed local port."""
    env = {k: v for k, v in _fresh_shell_env().items() if not k.startswith("PIP_")}
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_INDEX_URL="http://127.0.0.1:9/simple",
               PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_DEFAULT_TIMEOUT="5")
    env.update(extra)
    return env


def _failed_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith(FAILED)]


def _no_stamp(venv: Path) -> None:
    assert not (venv / STAMP).exists(), f"{venv / STAMP} claims success after a failed setup"


# --- idempotent ------------------------------------------------------------------

def _inputs_fingerprint() -> str:
    """Content hash of every file make setup's steps hash (to tell our own no-op from a concurrent edit)."""
    h = hashlib.sha256()
    patterns = ["requirements.txt", "constraints.txt", "setup.py", "setup.cfg", "package.xml", "resource/*",
                "config/*", "launch/*", "msg_defs/CMakeLists.txt", "msg_defs/package.xml", "msg_defs/*/*",
                "susp_ros/**/*.py", "susp_ros/py.typed"]
    for pattern in patterns:
        for f in sorted(ROOT.glob(pattern)):
            if f.is_file():
                h.update(str(f.relative_to(ROOT)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


@pytest.mark.timeout(2400)  # up to three pairs of make setup runs; the first of a pair may install (1800 s)
def test_second_make_setup_is_fast_and_does_nothing():
    if VENV.resolve() != (ROOT / ".venv").resolve():
        pytest.skip(f"tests do not run in {ROOT / '.venv'} (make setup's venv)")
    env = _fresh_shell_env()
    for _attempt in range(3):  # the tree may be edited while we run (other work in the same checkout)
        before = _inputs_fingerprint()
        first = subprocess.run(["make", "-s", "-C", str(ROOT), "setup"], env=env, capture_output=True, text=True,
                               timeout=1800)
        assert first.returncode == 0, first.stdout + first.stderr
        t0 = time.monotonic()
        second = subprocess.run(["make", "-s", "-C", str(ROOT), "setup"], env=env, capture_output=True, text=True,
                                timeout=300)
        elapsed = time.monotonic() - t0
        if _inputs_fingerprint() == before:
            break
    else:
        pytest.fail("the source tree changed during every attempt; cannot judge idempotency")
    assert second.returncode == 0, second.stdout + second.stderr
    out = second.stdout + second.stderr
    busy = [line for line in out.splitlines() if re.search(r"\b(installing|building)\b", line, re.I)]
    assert not busy, f"second make setup did work again: {busy}"
    assert elapsed < 15, f"second make setup took {elapsed:.1f} s (limit 15 s)"
    assert "make setup: ready" in second.stdout
    assert (VENV / STAMP).is_file()


# --- no network ----------------------------------------------------------------------

def test_no_registry_fails_with_one_line_and_no_stamp(tmp_path):
    venv = tmp_path / "venv"
    t0 = time.monotonic()
    proc = subprocess.run(["make", "-s", "-C", str(ROOT), "setup"], env=_offline_pip_env(SUSP_VENV=str(venv)),
                          capture_output=True, text=True, timeout=120)
    elapsed = time.monotonic() - t0
    assert proc.returncode != 0
    lines = _failed_lines(proc.stderr)
    assert len(lines) == 1, proc.stderr
    assert "pip" in lines[0] and "registry" in lines[0], lines[0]
    assert "Traceback" not in proc.stdout + proc.stderr
    assert "ready" not in proc.stdout
    _no_stamp(venv)
    assert not (venv / ".susp_stamps" / "deps").exists(), "the dependency step was marked done"
    assert elapsed < 30, f"failing took {elapsed:.1f} s"

    # Again on the half-made venv it left: the same single line, still no stamp.
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "setup.sh")], env=_offline_pip_env(SUSP_VENV=str(venv)),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    lines = _failed_lines(proc.stderr)
    assert len(lines) == 1 and "pip" in lines[0], proc.stderr
    _no_stamp(venv)


# --- broken venv ---------------------------------------------------------------------------

def _base_python() -> Path:
    exe = Path(getattr(sys, "_base_executable", "") or Path(sys.base_prefix) / "bin" / "python3")
    return exe if exe.exists() else Path(sys.base_prefix) / "bin" / "python3"


@pytest.mark.parametrize("kind", ["dangling-symlink", "not-executable", "no-activate", "moved"])
def test_broken_venv_fails_with_one_clear_line(tmp_path, kind):
    venv = tmp_path / "venv"
    python = venv / "bin" / "python"
    if kind == "moved":  # a real venv moved after creation: its activate points at the old place
        old = tmp_path / "old_venv"
        subprocess.run([str(_base_python()), "-m", "venv", "--without-pip", str(old)], check=True, timeout=60)
        old.rename(venv)
        if str(old) not in (venv / "bin" / "activate").read_text():
            pytest.skip("this Python's venv activate script is relocatable")
    else:
        (venv / "bin").mkdir(parents=True)
        if kind == "dangling-symlink":
            python.symlink_to(tmp_path / "gone" / "python3.11")
        elif kind == "not-executable":
            python.write_text("not a program\n")
            python.chmod(0o644)
        else:  # a python that runs, but no activate script
            python.symlink_to(_base_python())
    (venv / STAMP).touch()  # a stale claim of success from an earlier run
    t0 = time.monotonic()
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "setup.sh")], env=_offline_pip_env(SUSP_VENV=str(venv)),
                          capture_output=True, text=True, timeout=60)
    elapsed = time.monotonic() - t0
    assert proc.returncode != 0
    lines = _failed_lines(proc.stderr)
    assert len(lines) == 1, proc.stderr
    line = lines[0]
    assert "broken" in line and str(venv) in line, line
    assert f"rm -rf {venv}" in line and "make setup" in line, line  # how to fix it
    assert "Traceback" not in proc.stdout + proc.stderr
    assert "installing" not in proc.stdout and "building" not in proc.stdout, proc.stdout
    log = venv / "setup.log"
    assert not log.exists() or not log.read_text().strip(), "setup ran pip/cmake with a broken venv"
    _no_stamp(venv)
    assert elapsed < 30
