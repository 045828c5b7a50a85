"""Every accepted episode goal ends with a result, also when the plant is stopped during it; a goal refused
for a bad field says why in the plant's log.  Real processes over DDS, real signals, rclpy's action client."""
from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from waiting import wait_until

from susp_ros.core.params import PAPER_DESIGNS


def _spin_until(g: Any, pred: Callable[[], object], timeout: float, what: str) -> None:
    import rclpy

    end = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < end, f"timed out after {timeout:g} s waiting for {what}"
        rclpy.spin_once(g._node, timeout_sec=0.05)


def _send(g: Any, episode_id: int, duration: float, feedback: list[float] | None = None) -> Any:
    from susp_interfaces.action import RunEpisode

    cb = None if feedback is None else (lambda m: feedback.append(m.feedback.progress))
    fut = g._action.send_goal_async(RunEpisode.Goal(episode_id=episode_id, duration=duration), feedback_callback=cb)
    _spin_until(g, fut.done, 30.0, "the plant to answer the goal")
    return fut.result()


def _log(d: Path, name: str = "plant") -> str:
    p = d / f"{name}.log"
    return p.read_text(errors="replace") if p.exists() else ""


def _stopped_result(g: Any, handle: Any, sig: signal.Signals) -> tuple[Any, int | None]:
    """Signal the plant; its result (within 10 s) and exit code."""
    rfut = handle.get_result_async()
    plant = g.procs.get("plant") or g.procs["graph_container"]
    os.kill(plant.pid, sig)
    _spin_until(g, rfut.done, 10.0, f"the goal's result after {sig.name}")
    return rfut.result(), plant.proc.wait(timeout=10.0)


@pytest.mark.parametrize("sig,composed", [(signal.SIGINT, False), (signal.SIGTERM, False), (signal.SIGINT, True)],
                         ids=["SIGINT", "SIGTERM", "SIGINT-composed"])
def test_signal_mid_episode_aborts_the_goal_with_the_reason(tmp_path, sig, composed):
    from action_msgs.msg import GoalStatus

    from susp_ros.graph import Graph

    with Graph(log_dir=tmp_path, composed=composed) as g:
        g.set_design(PAPER_DESIGNS["paper-ga-active"], "active")
        seen: list[float] = []
        handle = _send(g, 41, 10.0, seen)
        assert handle.accepted
        _spin_until(g, lambda: seen and seen[-1] >= 0.05, 60.0, "the episode to be running")
        res, code = _stopped_result(g, handle, sig)
        assert seen[-1] < 1.0, "the episode ended before the signal"
    r = res.result.result
    assert res.status == GoalStatus.STATUS_ABORTED, res.status
    assert r.message == f"the plant was stopped by {sig.name} mid-episode", r.message
    assert r.success is False and r.feasible is False and r.episode_id == 41
    assert 0 < r.steps < 10000
    log = _log(tmp_path, "graph_container" if composed else "plant")
    assert code == 0, log
    assert "Traceback" not in log


def test_signal_during_the_reset_aborts_the_goal_too(tmp_path):
    """The plant alone: the goal waits for road_profile's reset service when SIGINT comes."""
    from action_msgs.msg import GoalStatus

    from susp_ros.graph import Graph

    with Graph(log_dir=tmp_path, nodes=("plant",)) as g:
        handle = _send(g, 42, 1.0)
        assert handle.accepted
        t0 = time.monotonic()
        res, code = _stopped_result(g, handle, signal.SIGINT)
        elapsed = time.monotonic() - t0
    assert res.status == GoalStatus.STATUS_ABORTED
    assert res.result.result.message == "the plant was stopped by SIGINT mid-episode"
    assert res.result.result.steps == 0
    assert code == 0, _log(tmp_path)
    assert elapsed < 5.0  # not the 10 s reset timeout


def test_goal_with_a_bad_duration_is_rejected_and_the_log_says_why(tmp_path):
    from susp_ros.graph import Graph

    with Graph(log_dir=tmp_path, nodes=("plant",)) as g:
        assert not _send(g, 43, -1.0).accepted
        wait_until(lambda: "rejecting episode goal 43: duration -1.0 must be a finite number >= 0 s"
                   in _log(tmp_path), 10.0, "the plant to log why it rejected the goal")
        assert not _send(g, 44, float("nan")).accepted
        wait_until(lambda: "rejecting episode goal 44: duration nan" in _log(tmp_path), 10.0, "the NaN rejection")
        codes = g.stop(timeout=10.0)
    assert codes == {"plant": 0}
