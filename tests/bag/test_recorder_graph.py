"""The recorder in the episode graph as the launch file starts it (``use_sim_time:=true``), the latest
result for a late subscriber, and complete bags on a loaded machine (issue 9, findings 5, 6 and 8).

Real processes over DDS: :class:`susp_ros.graph.Graph` starts the recorder
(``use_sim_time:=true``, as ``launch/sim.launch.py`` does) and the episode
nodes, and runs episodes through the plant's action.

Oracles: a 1 s episode at 1 kHz has 1001 plant steps k = 0..1000; with
``clock_period`` 0.001 s the plant publishes ``/clock`` at every step (1001
samples), and the ``/road_input`` and ``/vehicle_state`` of every step.  A bag
is complete when ``susp bag info`` (an independent read of the MCAP summary)
reads it, and holds exactly those counts.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from bagtest_util import susp
from waiting import poll_until, spin_for

from susp_ros.bag.process import wait_for_bag

STEPS_1S = 1001  # k = 0..1000 at 1 kHz


def _params(tmp_path: Path, clock_period: float) -> Path:
    p = tmp_path / "episode.yaml"
    p.write_text(f"plant:\n  ros__parameters:\n    clock_period: {clock_period}\n")
    return p


def _info(env: dict[str, str], bag: Path) -> dict[str, Any]:
    p = susp(env, "bag", "info", "--json", str(bag))
    assert p.returncode == 0, f"susp bag info {bag}: {p.stderr.strip()}"
    return json.loads(p.stdout)


def _counts(info: dict[str, Any]) -> dict[str, int]:
    return {t["name"]: t["count"] for t in info["topics"]}


def test_sim_time_recorder_closes_bags_and_late_subscriber_gets_latest_result(
        tmp_path: Path, env: dict[str, str]) -> None:
    """Finding 5: bags close although /clock stopped; finding 6: the latest result replays first."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from susp_interfaces.msg import EpisodeResult

    from susp_ros.graph import Graph

    episodes = [41, 42, 43]
    with Graph(record_dir=tmp_path / "bags", log_dir=tmp_path / "logs") as g:
        for eid in episodes:
            res = g.run_episode(eid, duration=0.2)
            assert res.get("success", True) and not res.get("error"), res
            # closed by the recorder itself (close_delay 1 s of wall time), while it keeps running:
            # with ROS-time timers it never closed, /clock having stopped with the episode
            bag = wait_for_bag(tmp_path / "bags" / f"episode_{eid}.mcap", timeout=15)
            assert g.procs["recorder"].alive()
            info = _info(env, bag)
            assert [t["episode_id"] for t in info["trials"]] == [eid], info["trials"]
            assert _counts(info)["/vehicle_state"] == 201, _counts(info)
        # a late transient-local subscriber, as `ros2 topic echo /episode_result --once` makes one
        # (reliable, transient-local, depth 10): the first sample it gets must be the latest result
        node = rclpy.create_node("late_result_echo")
        got: list[int] = []
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(EpisodeResult, "/episode_result", lambda m: got.append(m.episode_id), qos)
        spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
        poll_until(lambda: got, 10, step=spin)
        spin_for(0.5, spin)  # anything else replayed would come right after
        node.destroy_node()
        assert got and got[0] == episodes[-1], got
        assert got == [episodes[-1]], got  # the history holds the latest result only
        rec = g.procs["recorder"]
    assert rec.proc.returncode == 0, (tmp_path / "logs" / "recorder.log").read_text()[-3000:]


_BURN = "import time\nend = time.monotonic() + {secs}\nwhile time.monotonic() < end:\n    pass\n"


class _Burners:
    """CPU-burning processes (one per core), each ending by itself after ``secs`` at the latest."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[bytes]] = []

    def start(self, n: int = 2, secs: float = 90.0) -> None:
        for _ in range(n):
            self.procs.append(subprocess.Popen([sys.executable, "-c", _BURN.format(secs=secs)]))

    def stop(self) -> None:
        for p in self.procs:
            p.kill()
            p.wait()
        self.procs.clear()


@pytest.fixture
def cpu_load() -> Any:
    """:class:`_Burners`, stopped at the end of the test whatever happens."""
    burners = _Burners()
    yield burners
    burners.stop()


def test_every_topic_complete_in_the_bag_under_cpu_load(tmp_path: Path, env: dict[str, str], cpu_load: Any) -> None:
    """Finding 8: with both cores busy, the bag of a 1 s episode at 1 kHz holds every sample of every topic."""
    from susp_ros.graph import Graph

    eid = 51
    with Graph(params_files=[_params(tmp_path, 0.001)], record_dir=tmp_path / "bags", log_dir=tmp_path / "logs") as g:
        cpu_load.start()
        res = g.run_episode(eid, duration=1.0)
        assert not res.get("error"), res
        bag = wait_for_bag(tmp_path / "bags" / f"episode_{eid}.mcap", timeout=60)
        cpu_load.stop()
    counts = _counts(_info(env, bag))
    log = (tmp_path / "logs" / "recorder.log").read_text()
    assert counts.get("/clock") == STEPS_1S, (counts, log[-2000:])
    assert counts.get("/road_input") == STEPS_1S, (counts, log[-2000:])
    assert counts.get("/vehicle_state") == STEPS_1S, (counts, log[-2000:])
    assert counts.get("/episode_result") == 1, counts
    assert counts.get("/iso_metrics/progress", 0) >= 10, counts  # every 0.1 s of sim time
    assert "lost" not in log and "missing" not in log, log[-2000:]
