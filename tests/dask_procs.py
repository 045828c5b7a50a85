"""Dask schedulers and workers started with Dask's own commands (``dask scheduler``, ``dask worker``), for tests.

Each is a process group of its own (a worker is a nanny and its worker process): :func:`stop` ends the
whole group.  The scheduler writes its address to a scheduler file; :func:`start_scheduler` waits
for it.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from waiting import poll_until

DASK = str(Path(sys.executable).parent / "dask")


def _popen(argv: Sequence[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    fh = open(log, "ab")  # noqa: SIM115 - closed with the process by the OS
    return subprocess.Popen(list(argv), env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)


def start_scheduler(tmp: Path, env: dict[str, str], host: str = "127.0.0.1",
                    wrap: Sequence[str] = (), timeout: float = 60.0) -> tuple[subprocess.Popen, str]:
    """``dask scheduler`` on ``host`` (a free port, no dashboard); returns the process and its address."""
    sf = tmp / "scheduler.json"
    sf.unlink(missing_ok=True)
    p = _popen([*wrap, DASK, "scheduler", "--host", host, "--port", "0", "--no-dashboard", "--scheduler-file",
                str(sf)], env, tmp / "scheduler.log")
    if not poll_until(lambda: p.poll() is not None or (sf.exists() and sf.stat().st_size > 0), timeout, poll=0.05) \
            or p.poll() is not None:
        stop(p)
        raise RuntimeError(f"dask scheduler did not start: {(tmp / 'scheduler.log').read_text()[-2000:]}")
    return p, str(json.loads(sf.read_text())["address"])


def start_worker(address: str, tmp: Path, env: dict[str, str], name: str = "w", host: str = "127.0.0.1",
                 wrap: Sequence[str] = ()) -> subprocess.Popen:
    """``dask worker ADDRESS`` with one thread, no dashboard, listening on ``host``."""
    return _popen([*wrap, DASK, "worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                   "--host", host, "--name", name], env, tmp / f"worker_{name}.log")


def wait_workers(address: str, n: int, timeout: float = 60.0) -> None:
    """Until ``n`` workers are connected to the scheduler at ``address``."""
    from distributed import Client

    with Client(address, timeout=timeout) as c:
        c.wait_for_workers(n, timeout=timeout)


def stop(p: subprocess.Popen, sig: int = signal.SIGTERM) -> int:
    """End ``p``'s process group (SIGKILL after 10 s)."""
    if p.poll() is None:
        try:
            os.killpg(p.pid, sig)
            p.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        except ProcessLookupError:
            pass
    return p.returncode
