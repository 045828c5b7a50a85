"""Waiting on a condition in tests (never a fixed sleep for something to happen)."""
from __future__ import annotations

import time
from collections.abc import Callable

#: how often a condition is polled (s)
POLL = 0.05


def wait_until(pred: Callable[[], object], timeout: float, what: str) -> None:
    """Poll ``pred()`` until it is true; fail the test after ``timeout`` s, naming ``what`` was awaited."""
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(POLL)
