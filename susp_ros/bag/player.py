"""Play a bag back onto its topics with the original timing, like ``ros2 bag play``.

:class:`Player` creates one publisher per recorded topic whose message type
is importable here (looked up by name, ``pkg/msg/Type`` -> ``pkg.msg``),
with the QoS adapted from the recorded ``offered_qos_profiles``, and
publishes the recorded CDR bytes unchanged (``Publisher.publish(bytes)``).

Timing: message *i* is published at wall time
``t0 + (t_i - t_first) / rate`` where ``t_i`` is its publish time (its log
time if the bag has no publish times) and ``t0`` the wall time playback
started; messages go out in log-time order.  Deadlines are absolute, so
errors do not accumulate.  ``start_offset`` skips the first seconds of the
bag; ``loop`` starts again at the end; ``clock_hz > 0`` publishes
``rosgraph_msgs/Clock`` on ``/clock`` at that wall rate with the bag time
being played (the recorded ``/clock`` topic is then not republished).
"""
from __future__ import annotations

import math
import os
import queue
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core.rules import Rule
from ..dds import wait_matched, wait_subscribers
from ..errors import BagError
from ..topics import TOPIC_CLOCK
from .reader import BagMessage, BagReader
from .typesupport import import_message_type, playback_qos, qos_from_yaml

__all__ = ["PlayOptions", "PlayReport", "Player", "MATCH_SETTLE"]

_NS = 1_000_000_000
_SLICE = 0.05  # longest sleep between checks for a stop request (s)
_PREFETCH = 20000  # messages read ahead of the playback position
_END = object()
#: the graph must show every subscriber matched for this long before playing (s): four participant
#: announcement periods of config/fastdds_discovery.xml, so that subscribers still being discovered count
#: (one period, 0.25 s, lost a running subscriber's first messages about once in two suite runs)
MATCH_SETTLE = 1.0


def _prefetched(source: Iterator[BagMessage], stop: Callable[[], bool]) -> Iterator[BagMessage]:
    """Iterate ``source`` in a reader thread, ``_PREFETCH`` messages ahead.

    Reading a chunk means decompressing it and parsing all of its messages;
    done inline, that would stall playback at every chunk boundary.
    Exceptions of the reader are re-raised in the consumer.
    """
    q: queue.Queue[Any] = queue.Queue(maxsize=_PREFETCH)
    done = threading.Event()

    def produce() -> None:
        try:
            for m in source:
                while not done.is_set():
                    try:
                        q.put(m, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if done.is_set():
                    return
            q.put(_END)
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer
            q.put(exc)

    th = threading.Thread(target=produce, name="bag-prefetch", daemon=True)
    th.start()
    try:
        while True:
            try:
                item = q.get(timeout=_SLICE)
            except queue.Empty:
                if stop():
                    return
                continue
            if item is _END:
                return
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        done.set()
        th.join(timeout=1.0)


@dataclass(frozen=True)
class PlayOptions:
    """How to play a bag.

    Attributes:
        rate: Playback speed factor (> 0; 2 = twice as fast).
        loop: Start again at the end, until stopped.
        start_offset: Seconds of bag time to skip at the start (>= 0).
        clock_hz: Publish ``/clock`` from the bag time at this wall rate (0 = off).
        topics: Only these topics (empty: all playable topics).
        delay: Wall seconds to wait before the first message.
        wait_for_subscribers: Wait (at most ``wait_timeout``) until every
            publisher has this many subscribers before starting.
        wait_timeout: See ``wait_for_subscribers`` (s).
        match_timeout: Before the first message, wait at most this long (s)
            until every subscriber of a played topic that the ROS graph
            shows has matched its publisher (a reliable, volatile publisher
            never resends what it published before a subscriber matched, so
            a ``ros2 topic echo`` started first would lose the first
            messages), and the graph has stayed so for :data:`MATCH_SETTLE`
            s (the discovery profile's announcement period: participants
            still being discovered show up meanwhile).  0 = do not wait.
        ack_timeout: After the last message, wait at most this long (s) until
            reliable subscribers acknowledged everything, so that nothing is
            lost when the process exits (Fast DDS acknowledges on its writer
            heartbeat, every 3 s by default; 0 = do not wait).
    """

    rate: float = 1.0
    loop: bool = False
    start_offset: float = 0.0
    clock_hz: float = 0.0
    topics: tuple[str, ...] = ()
    delay: float = 0.0
    wait_for_subscribers: int = 0
    wait_timeout: float = 10.0
    match_timeout: float = 2.0
    ack_timeout: float = 5.0

    def check(self) -> None:
        """Raise ValueError naming the first bad option (in the words of the core's one validator)."""
        for name, rule in _OPTION_RULES.items():
            if (why := rule.reason(name, getattr(self, name))):
                raise ValueError(why)


#: the range of every option (:class:`susp_ros.core.rules.Rule`: finite numbers)
_OPTION_RULES: dict[str, Rule] = {
    "rate": Rule(0.0, None, lo_open=True),
    **{n: Rule(0.0, None, unit="s") for n in ("start_offset", "delay", "wait_timeout", "match_timeout", "ack_timeout")},
    "clock_hz": Rule(0.0, None, unit="Hz"),
    "wait_for_subscribers": Rule(0.0, None, integer=True),
}


@dataclass
class PlayReport:
    """What :meth:`Player.play` did.

    Attributes:
        published: Messages published (all loops).
        per_topic: Messages published per topic.
        skipped: Topics not played, with the reason.
        loops: Passes over the bag completed.
        wall_s: Wall time from the first to the last message (s).
        max_late_s: Largest lateness of a message against its deadline (s).
        stopped: Playback was interrupted.
    """

    published: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    loops: int = 0
    wall_s: float = 0.0
    max_late_s: float = 0.0
    stopped: bool = False


def _clock_message(ns: int) -> Any:
    from rosgraph_msgs.msg import Clock

    m = Clock()
    m.clock.sec, m.clock.nanosec = divmod(max(0, ns), _NS)
    return m


class Player:
    """Publishers for a bag's topics and the timed playback loop.

    Args:
        node: Node that owns the publishers.
        path: Bag file (or rosbag2 directory with one ``.mcap``).
        options: Playback options.

    Raises:
        BagError: The bag cannot be read, or none of its topics can be played.
        ValueError: Bad options.
    """

    def __init__(self, node: Node, path: str | os.PathLike[str], options: PlayOptions) -> None:
        options.check()
        self.node = node
        self.options = options
        self.reader = BagReader(path)
        self.report = PlayReport()
        self._pubs: dict[str, Any] = {}
        self._clock_pub: Any = None
        self._make_publishers()

    def _make_publishers(self) -> None:
        wanted = set(self.options.topics)
        rep = self.report
        for name, info in self.reader.topics.items():
            if wanted and name not in wanted:
                continue
            if name == TOPIC_CLOCK and self.options.clock_hz > 0:
                rep.skipped[name] = "replaced by the player's own /clock (clock option)"
                continue
            if info.encoding != "cdr":
                rep.skipped[name] = f"message encoding {info.encoding!r} is not cdr"
                continue
            try:
                cls = import_message_type(info.type_name)
            except BagError as exc:
                rep.skipped[name] = str(exc)
                continue
            qos = playback_qos(qos_from_yaml(info.qos_yaml))
            self._pubs[name] = self.node.create_publisher(cls, name, qos)
        for name in sorted(wanted - set(self.reader.topics)):
            rep.skipped[name] = "not in the bag"
        if self.options.clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.node.create_publisher(
                Clock, TOPIC_CLOCK, QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                               reliability=ReliabilityPolicy.RELIABLE))
        if not self._pubs:
            reasons = "; ".join(f"{t}: {r}" for t, r in rep.skipped.items()) or "it has no messages"
            raise BagError(f"bag {self.reader.path}: nothing to play ({reasons})")

    @property
    def topics(self) -> list[str]:
        """Topics being played."""
        return list(self._pubs)

    def close(self) -> None:
        """Destroy the publishers and close the bag."""
        for p in self._pubs.values():
            self.node.destroy_publisher(p)
        if self._clock_pub is not None:
            self.node.destroy_publisher(self._clock_pub)
        self._pubs.clear()
        self.reader.close()

    # -- playback --------------------------------------------------------
    def wait_for_subscribers(self, stop: Callable[[], bool]) -> bool:
        """Wait until every publisher has ``wait_for_subscribers`` subscribers; False on timeout."""
        return wait_subscribers(list(self._pubs.values()), self.options.wait_for_subscribers,
                                self.options.wait_timeout, stop)

    def _publishers(self) -> list[tuple[Any, str]]:
        """``(publisher, topic)`` of every played topic, the player's own /clock included."""
        pubs = [(pub, topic) for topic, pub in self._pubs.items()]
        if self._clock_pub is not None:
            pubs.append((self._clock_pub, TOPIC_CLOCK))
        return pubs

    def wait_matched(self, stop: Callable[[], bool]) -> list[str]:
        """Wait (at most ``match_timeout`` s) until every subscriber the ROS graph shows has matched the player's
        publishers, and the graph has shown so for :data:`MATCH_SETTLE` s (:func:`susp_ros.dds.wait_matched`).

        Returns:
            The topics still unmatched at the timeout (empty when all matched or stopped).
        """
        return wait_matched(self.node, self._publishers(), self.options.match_timeout, settle=MATCH_SETTLE,
                            stop=stop)

    def _messages(self) -> Iterator[BagMessage]:
        r = self.reader
        start = r.start_time + round(self.options.start_offset * _NS)
        return r.messages(list(self._pubs), start=start)

    def _sleep_until(self, due: float, bag_at: Callable[[float], int], stop: Callable[[], bool]) -> bool:
        """Sleep until wall time ``due`` publishing /clock ticks; False if stopped."""
        period = 1.0 / self.options.clock_hz if self._clock_pub is not None else 0.0
        while True:
            if stop():
                return False
            now = time.monotonic()
            if period and now >= self._next_clock:
                self._clock_pub.publish(_clock_message(bag_at(now)))
                self._next_clock += period * max(1, math.floor((now - self._next_clock) / period) + 1)
            rem = due - now
            if rem <= 0:
                return True
            nxt = min(rem, _SLICE, (self._next_clock - now) if period else _SLICE)
            time.sleep(max(nxt, 0.0))

    def play_once(self, stop: Callable[[], bool]) -> bool:
        """One pass over the bag; False if stopped."""
        rate = self.options.rate
        rep = self.report
        t_first: int | None = None
        t0 = 0.0
        last = 0.0
        use_pub = True

        def bag_at(wall: float) -> int:
            return (t_first or 0) + int((wall - t0) * rate * _NS)

        for m in _prefetched(self._messages(), stop):
            if t_first is None:
                use_pub = m.publish_time > 0
                t_first = m.publish_time if use_pub else m.log_time
                t0 = time.monotonic()
                self._next_clock = t0
            t = m.publish_time if use_pub else m.log_time
            due = t0 + max(0, t - t_first) / _NS / rate
            if not self._sleep_until(due, bag_at, stop):
                rep.stopped = True
                return False
            self._pubs[m.topic].publish(m.data)
            last = time.monotonic()
            rep.max_late_s = max(rep.max_late_s, last - due)
            rep.published += 1
            rep.per_topic[m.topic] = rep.per_topic.get(m.topic, 0) + 1
        rep.wall_s += last - t0 if t_first is not None else 0.0
        rep.loops += 1
        return True

    def play(self, stop: Callable[[], bool] = lambda: False) -> PlayReport:
        """Play (and loop) until the end or ``stop()`` is true; then wait for acknowledgements.

        Raises:
            BagError: A chunk of the bag cannot be read.
        """
        end = time.monotonic() + self.options.delay
        while time.monotonic() < end and not stop():
            time.sleep(min(_SLICE, max(0.0, end - time.monotonic())))
        if not self.wait_for_subscribers(stop) and not stop():
            self.node.get_logger().warning(
                f"not every topic has {self.options.wait_for_subscribers} subscriber(s) after "
                f"{self.options.wait_timeout:g} s; playing anyway")
        if (late := self.wait_matched(stop)):
            self.node.get_logger().warning(
                f"{', '.join(late)}: a subscriber shown in the graph has not matched within "
                f"{self.options.match_timeout:g} s (incompatible QoS?); playing anyway")
        while not stop():
            if not self.play_once(stop) or not self.options.loop:
                break
        self.report.stopped = self.report.stopped or stop()
        if not self.report.stopped and self.options.ack_timeout > 0:
            self._wait_acked(self.options.ack_timeout)
        return self.report

    def _wait_acked(self, timeout: float) -> None:
        from rclpy.duration import Duration

        end = time.monotonic() + timeout
        for p in self._pubs.values():
            left = end - time.monotonic()
            if left <= 0:
                return
            try:
                if p.get_subscription_count():
                    p.wait_for_all_acked(Duration(nanoseconds=int(left * _NS)))
            except Exception:  # noqa: BLE001 - context shut down meanwhile
                return
