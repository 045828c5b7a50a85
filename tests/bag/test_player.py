"""Playback: timing, order, offset, loop and /clock of the Player; player process -> subscriber process over DDS.

Timing tolerance.  The error of a message is | (arrival - first arrival) -
(recorded time - first recorded time) / rate | minus the median of that
difference (a constant latency is no timing error), arrival being the
reception time the subscriber's DDS layer stamps.  Over DDS between
processes (rates 1 and 2) the median error must be below 5 ms, three
quarters of the messages within 20 ms, and none later than 250 ms; for the
player's own schedule (no DDS) median 2 ms, 75 % within 10 ms.  On an idle
machine the errors are far smaller (median ~0.05 ms, 95 % within 1 ms); the
loose upper bounds are there because the test machine is shared and a
descheduled process makes the messages of that moment late (deadlines are
absolute, so lateness never accumulates).
"""
from __future__ import annotations

import json
import statistics
import time
from pathlib import Path
from typing import Any

import pytest
from bagtest_util import player, spawn_helper, susp, wait_until, wire
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from susp_interfaces.msg import VehicleState

from susp_ros.bag import BagWriter
from susp_ros.bag.player import Player, PlayOptions

HZ = 100.0
N = 120  # 1.2 s of bag at 100 Hz


def _vehicle_state(k: int, t_ns: int) -> bytes:
    m = VehicleState(episode_id=3, step=k, seat_acceleration=float(k))
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    return serialize_message(m)


def make_bag(path: Path, n: int = N, hz: float = HZ, *, unknown: bool = True) -> list[tuple[str, int, bytes]]:
    """A bag with /vehicle_state and /clock at ``hz``, /chatter at hz/4 and (optionally) an unplayable topic."""
    out: list[tuple[str, int, bytes]] = []
    with BagWriter(path) as w:
        w.add_topic("/vehicle_state", "susp_interfaces/msg/VehicleState")
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.add_topic("/chatter", "std_msgs/msg/String")
        if unknown:
            w.add_topic("/mystery", "nonexistent_pkg/msg/Nope")
        for k in range(n):
            t = 5_000_000_000 + round(k * 1e9 / hz)
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(t, 1_000_000_000)
            rows = [("/clock", serialize_message(c)), ("/vehicle_state", _vehicle_state(k, t))]
            if k % 4 == 0:
                rows.append(("/chatter", serialize_message(String(data=f"c{k}"))))
            if unknown and k == 1:
                rows.append(("/mystery", b"\x00\x01\x00\x00"))
            for topic, data in rows:
                w.write(topic, data, t)
                out.append((topic, t, data))
    return out


class _FakePub:
    def __init__(self, topic: str, log: list[tuple[str, float, Any]]) -> None:
        self.topic = topic
        self.topic_name = topic  # as rclpy's Publisher: the expanded (and remapped) name
        self.log = log

    def publish(self, data: Any) -> None:
        self.log.append((self.topic, time.monotonic(), data))

    def get_subscription_count(self) -> int:
        return 1

    def wait_for_all_acked(self, timeout: Any) -> bool:
        return True


class _FakeNode:
    """Just what Player uses of a node, recording every publish with its wall time."""

    def __init__(self) -> None:
        self.log: list[tuple[str, float, Any]] = []

    def create_publisher(self, cls: type, topic: str, qos: Any) -> _FakePub:
        return _FakePub(topic, self.log)

    def destroy_publisher(self, pub: Any) -> None:
        pass

    def get_logger(self) -> Any:
        import logging
        return logging.getLogger("fake")

    def count_subscribers(self, topic: str) -> int:
        return 1  # every _FakePub has its one subscriber matched


def _play(path: Path, **opts: Any) -> tuple[Player, list[tuple[str, float, Any]]]:
    node = _FakeNode()
    p = Player(node, path, PlayOptions(**opts))  # type: ignore[arg-type]
    p.play()
    return p, node.log


def test_player_schedule_order_and_skips(tmp_path: Path) -> None:
    bag = tmp_path / "b.mcap"
    rows = make_bag(bag)
    p, log = _play(bag, ack_timeout=0)
    assert "/mystery" in p.report.skipped and "nonexistent_pkg" in p.report.skipped["/mystery"]
    want = [(t, d) for t, _, d in rows if t != "/mystery"]
    assert [(t, d) for t, _, d in log] == want  # every message, in order, bytes unchanged
    times = [ns for t, ns, _ in rows if t != "/mystery"]
    timing = _timing([w for _, w, _ in log], times, 1.0)
    assert timing["median"] < 0.002 and timing["p75"] < 0.010 and timing["max"] < 0.250, timing


def test_player_rate_offset_loop_and_clock(tmp_path: Path) -> None:
    bag = tmp_path / "b.mcap"
    rows = make_bag(bag, unknown=False)
    _, log = _play(bag, rate=4.0, start_offset=0.6, ack_timeout=0)
    first_ns = rows[0][1]
    want = [(t, d) for t, ns, d in rows if ns >= first_ns + 600_000_000]
    assert [(t, d) for t, _, d in log] == want
    timing = _timing([w for _, w, _ in log], [ns for _, ns, _ in rows if ns >= first_ns + 600_000_000], 4.0)
    assert timing["median"] < 0.002 and timing["p75"] < 0.010, timing  # a quarter of the recorded deltas

    node = _FakeNode()
    player_ = Player(node, bag, PlayOptions(rate=10.0, loop=True, topics=("/vehicle_state",), ack_timeout=0))
    report = player_.play(stop=lambda: len(node.log) >= 2 * N + 5)
    assert report.loops == 2 and report.stopped
    data = [d for _, _, d in node.log]
    assert data[:N] == data[N:2 * N]  # the second pass repeats the first

    node = _FakeNode()
    player_ = Player(node, bag, PlayOptions(rate=1.0, clock_hz=50.0, topics=("/vehicle_state", "/clock"),
                                            ack_timeout=0))
    assert "/clock" in player_.report.skipped  # the recorded /clock is replaced by the player's
    player_.play()
    clocks = [m for t, _, m in node.log if t == "/clock"]
    assert len(clocks) >= 50  # 1.2 s at 50 Hz
    secs = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
    assert secs == sorted(secs) and 5.0 <= secs[0] < 5.05 and secs[-1] > 6.0


class _LateMatchNode(_FakeNode):
    """The graph shows one subscriber per topic; its publisher matches it only ``after`` s after creation
    (discovery and matching run in DDS threads), or never (``after`` None: incompatible QoS)."""

    def __init__(self, after: float | None) -> None:
        super().__init__()
        self.after = after
        self.created = time.monotonic()
        self.warnings: list[str] = []

    def create_publisher(self, cls: type, topic: str, qos: Any) -> _FakePub:
        node = self

        class _Pub(_FakePub):
            def get_subscription_count(self) -> int:
                return int(node.after is not None and time.monotonic() - node.created >= node.after)

        return _Pub(topic, self.log)

    def count_subscribers(self, topic: str) -> int:
        return 1

    def get_logger(self) -> Any:
        node = self

        class _Log:
            def warning(self, text: str) -> None:
                node.warnings.append(text)

            def info(self, text: str) -> None:
                pass

        return _Log()


def test_player_first_message_waits_until_discovered_subscribers_matched(tmp_path: Path) -> None:
    """The first message goes out only once the subscriber the graph shows has matched (issue 9, finding 12)."""
    bag = tmp_path / "b.mcap"
    make_bag(bag, n=20, unknown=False)
    node = _LateMatchNode(after=0.4)
    Player(node, bag, PlayOptions(topics=("/vehicle_state",), ack_timeout=0)).play()  # type: ignore[arg-type]
    assert len(node.log) == 20
    assert node.log[0][1] - node.created >= 0.4  # not before the match
    assert node.warnings == []

    never = _LateMatchNode(after=None)  # never matches: plays anyway after match_timeout, with a warning
    Player(never, bag, PlayOptions(topics=("/vehicle_state",), ack_timeout=0,  # type: ignore[arg-type]
                                   match_timeout=0.3)).play()
    assert len(never.log) == 20 and never.log[0][1] - never.created >= 0.3
    assert len(never.warnings) == 1 and "/vehicle_state" in never.warnings[0], never.warnings

    off = _LateMatchNode(after=None)  # match_timeout 0: no wait at all
    opts = PlayOptions(topics=("/vehicle_state",), ack_timeout=0, match_timeout=0)
    Player(off, bag, opts).play()  # type: ignore[arg-type]
    assert len(off.log) == 20 and off.warnings == []


def _arrivals(path: Path) -> list[tuple[str, bytes, float, float]]:
    """(topic, bytes, DDS reception time, DDS source time) of every message the listener got."""
    return [(t, bytes.fromhex(h), a, s) for t, h, a, s in json.loads(path.read_text())["arrivals"]]


def _timing(walls: list[float], times_ns: list[int], rate: float) -> dict[str, float]:
    """Median, 75th and 95th percentile and maximum timing error (s) of arrivals against recorded times.

    The error of message i is its offset ``wall_i - t_i / rate`` minus the median offset: a constant
    latency is not a timing error, a message early or late relative to the others is.
    """
    off = [w - ns / 1e9 / rate for w, ns in zip(walls, times_ns, strict=True)]
    mid = statistics.median(off)
    err = [abs(o - mid) for o in off]
    srt = sorted(err)
    return {"median": srt[len(srt) // 2], "p75": srt[int(0.75 * (len(srt) - 1))],
            "p95": srt[int(0.95 * (len(srt) - 1))], "max": srt[-1]}


@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_player_process_delivers_everything_in_time(tmp_path: Path, env: dict[str, str], rate: float) -> None:
    bag = tmp_path / "b.mcap"
    rows = [r for r in make_bag(bag) if r[0] == "/vehicle_state"]
    out = tmp_path / "arrivals.json"
    lst = spawn_helper(env, "listen", str(out), "--topics", "/vehicle_state:susp_interfaces/msg/VehicleState",
                       "--count", str(len(rows)), "--timeout", "20", log=tmp_path / "listen.log")
    wait_until(lambda: Path(str(out) + ".ready").exists(), 15, "the listener")
    pl = player(env, [str(bag), "--ros-args", "-p", f"rate:={rate}", "-p", "wait_for_subscribers:=1",
                      "-p", "topics:=['/vehicle_state']"], tmp_path / "player.log")
    try:
        assert lst.wait(timeout=30) == 0, (tmp_path / "listen.log").read_text()
        assert pl.proc.wait(timeout=15) == 0, (tmp_path / "player.log").read_text()
    finally:
        pl.stop()
        lst.kill()
    arr = _arrivals(out)
    assert [d for _, d, _, _ in arr] == [wire(d) for _, _, d in rows]  # all, in order, same bytes
    times = [ns for _, ns, _ in rows]
    timing = _timing([a for _, _, a, _ in arr], times, rate)
    sent = _timing([s for _, _, _, s in arr], times, rate)
    print(f"playback timing error at rate {rate}: reception {timing}, publication {sent}")
    assert timing["median"] < 0.005 and timing["p75"] < 0.020 and timing["max"] < 0.250, timing


def test_player_waits_until_discovered_subscribers_matched(tmp_path: Path, env: dict[str, str]) -> None:
    """Finding 12 of issue 9: an echo-like subscriber running before ``susp bag play`` gets every message.

    No ``--wait-for-subscribers``: the player itself waits (``match_timeout``) until the subscribers the
    graph shows have matched its publishers.  Three plays in a row, each a fresh player process that
    must discover the running subscriber; rate 2 as in the finding.
    """
    bag = tmp_path / "b.mcap"
    rows = [r for r in make_bag(bag, n=60) if r[0] == "/vehicle_state"]
    plays = 3
    out = tmp_path / "arrivals.json"
    lst = spawn_helper(env, "listen", str(out), "--topics", "/vehicle_state:susp_interfaces/msg/VehicleState",
                       "--count", str(plays * len(rows)), "--timeout", "90", log=tmp_path / "listen.log")
    try:
        wait_until(lambda: Path(str(out) + ".ready").exists(), 15, "the listener")
        time.sleep(1.0)  # not a wait: the subscriber has run a while before the player, as an echo would
        for i in range(plays):
            p = susp(env, "bag", "play", str(bag), "--rate", "2", "--topics", "/vehicle_state", timeout=60)
            assert p.returncode == 0, (i, p.stderr)
        assert lst.wait(timeout=30) == 0, (tmp_path / "listen.log").read_text()
    finally:
        lst.kill()
    got = [d for _, d, _, _ in _arrivals(out)]
    assert len(got) == plays * len(rows), (len(got), plays * len(rows))
    assert got == [wire(d) for _, _, d in rows] * plays  # every message of every play, in order


def test_susp_bag_play_rosbag2_layout_directory(tmp_path: Path, env: dict[str, str]) -> None:
    """A bag written by rosbags' rosbag2 writer (bag directory + metadata.yaml, MCAP storage) plays."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    String_ = store.types["std_msgs/msg/String"]
    d = tmp_path / "rosbag2_dir"
    sent = []
    with Writer(d, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        for k in range(30):
            raw = store.serialize_cdr(String_(data=f"hello {k}"), "std_msgs/msg/String")
            w.write(conn, 1_000_000_000 + k * 20_000_000, raw)
            sent.append(bytes(raw))
    out = tmp_path / "arrivals.json"
    lst = spawn_helper(env, "listen", str(out), "--topics", "/chatter:std_msgs/msg/String", "--count", "30",
                       "--timeout", "90", log=tmp_path / "listen.log")  # a loaded machine starts `susp` slowly
    wait_until(lambda: Path(str(out) + ".ready").exists(), 15, "the listener")
    p = susp(env, "bag", "play", str(d), "--wait-for-subscribers", "1", "--rate", "2")
    assert p.returncode == 0, p.stderr
    assert lst.wait(timeout=30) == 0
    got = [d_ for _, d_, _, _ in _arrivals(out)]
    assert got == [wire(s) for s in sent]


def test_player_exits_cleanly_on_sigterm(tmp_path: Path, env: dict[str, str]) -> None:
    import signal

    bag = tmp_path / "b.mcap"
    make_bag(bag, n=50)
    log = tmp_path / "player.log"
    pl = player(env, [str(bag), "--ros-args", "-p", "loop:=true"], log)
    # playing (not still importing, when SIGTERM would kill it before rclpy's handlers exist)
    wait_until(lambda: "playing" in log.read_text(errors="replace") or not pl.alive(), 60, "the player to start")
    time.sleep(0.5)  # not a wait: the scenario is a SIGTERM 0.5 s into the looping playback
    assert pl.alive()
    assert pl.stop(sig=signal.SIGTERM) == 0, (tmp_path / "player.log").read_text()
    assert "Traceback" not in (tmp_path / "player.log").read_text()



def test_player_without_a_bag_says_so_once(tmp_path: Path, env: dict[str, str]) -> None:
    """One line, the prefix once: ``player: error: no bag given ...`` (it read ``player: error: player: ...``)."""
    log = tmp_path / "player.log"
    pl = player(env, [], log)
    assert pl.proc.wait(timeout=60) == 2
    pl.stop()
    lines = log.read_text(errors="replace").strip().splitlines()
    assert lines == ["player: error: no bag given (parameter 'bag' or first argument)"], lines
