"""Timestamps of the lockstep step in the plant and the controller, for ``bench/bench_step_budget.py --trace``.

Off unless the environment variable ``SUSP_STEP_TRACE`` names a directory; then each node that called
:func:`start` keeps ``(point, step, CLOCK_MONOTONIC ns)`` in memory and writes them to
``<dir>/<node>.json`` when its process exits.  CLOCK_MONOTONIC is one clock for every process of the
host, so the plant's points and the controller's line up.  Off, :func:`mark` does nothing.
"""
from __future__ import annotations

import atexit
import json
import os
import time
from pathlib import Path

__all__ = ["ENV", "mark", "start"]

#: the environment variable naming the directory of the traces
ENV = "SUSP_STEP_TRACE"

_points: list[tuple[str, int, int]] = []


def _off(point: str, step: int) -> None:
    return None


def _on(point: str, step: int) -> None:
    _points.append((point, int(step), time.monotonic_ns()))


#: ``mark(point, step)``: note that the node reached ``point`` of lockstep step ``step`` now
mark = _off


def start(node: str) -> None:
    """Trace this process's points as ``node`` if :data:`ENV` is set (the nodes call it once)."""
    global mark
    where = os.environ.get(ENV)
    if not where or mark is _on:
        return
    path = Path(where) / f"{node}.json"

    def write() -> None:
        path.write_text(json.dumps(_points))

    mark = _on
    atexit.register(write)
