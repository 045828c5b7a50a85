"""Waiting in tests: on a condition (never a fixed sleep for something to happen), in one place.

* :func:`wait_until` polls a condition and fails the test, naming what was awaited, at the timeout;
* :func:`poll_until` is the same wait returning whether the condition came true (for callers that
  report their own failure or treat the timeout as an answer);
* :func:`spin_for` keeps an rclpy node spinning for a fixed window: not a wait for something to
  happen, but "collect whatever else arrives in this window" (the caller says why it needs one);
* :func:`sleep_until` paces a publisher against a deadline on the monotonic clock.
"""
from __future__ import annotations

import time
from collections.abc import Callable

#: how often a condition is polled (s)
POLL = 0.05


def poll_until(pred: Callable[[], object], timeout: float, *, poll: float = POLL,
               step: Callable[[], object] | None = None) -> bool:
    """Poll ``pred()`` until it is true or ``timeout`` s have passed; True if it came true.

    ``step`` is called between polls instead of sleeping ``poll`` s (e.g. one ``rclpy.spin_once``).
    """
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            return bool(pred())
        if step is None:
            time.sleep(poll)
        else:
            step()
    return True


def wait_until(pred: Callable[[], object], timeout: float, what: str, *, poll: float = POLL,
               step: Callable[[], object] | None = None) -> None:
    """Poll ``pred()`` until it is true; fail the test after ``timeout`` s, naming ``what`` was awaited."""
    if not poll_until(pred, timeout, poll=poll, step=step):
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def spin_for(seconds: float, step: Callable[[], object]) -> None:
    """Call ``step`` (one bounded ``spin_once``) for ``seconds`` of wall time."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        step()


def sleep_until(deadline: float, slice_s: float = 0.0002) -> None:
    """Sleep in short slices until ``time.monotonic()`` reaches ``deadline`` (pacing a publisher)."""
    while time.monotonic() < deadline:
        time.sleep(slice_s)
