"""``recorder`` node: records episode topics into MCAP bags the way ``ros2 bag record`` does.

Subscribes to its ``topics`` with serialized (raw) subscriptions and writes
the CDR bytes as received, with log and publish time taken from each
message's header stamp (sim time; ``/clock`` from its ``clock`` field;
a message without a stamp gets the stamp of the message received before it).  One bag per
episode by default (``episode_<id>.mcap``, see :mod:`susp_ros.bag.episodes`),
or one file (``per_episode: false``).  When an episode's ``/episode_result``
arrives its design, metrics and objective are stored in the bag as the
``susp_trial`` metadata record.  SIGINT / SIGTERM close every open bag
completely (summary and index); after SIGKILL ``susp bag recover`` gets back
every complete chunk.

Closing bags is timed in wall (steady) time whatever the node's clock, so a
recorder started with ``use_sim_time:=true`` (as the launch file starts it)
closes the last episode's bag although ``/clock`` stops with the episode.

Lost messages are reported as warnings: a gap in the ``step`` sequence of an
episode's lockstep topic (``/road_input``, ``/vehicle_state``,
``/actuator_command``), and every sample DDS reports lost on any topic (the
subscriptions' ``message_lost`` event).  The episode topics are published with
deep keep-last histories (nodes/qos.py) and the graph's nodes wait at an
episode's end until the recorder acknowledged their messages, so under load
the recorder falls behind but loses nothing.

Run it with ``ros2 run susp_ros recorder --ros-args -p output_dir:=bags``
(or ``.venv/lib/susp_ros/recorder ...`` / ``susp bag record`` here).

Parameters (read-only after start unless noted)
-----------------------------------------------
topics : string[]   topics to record; ``name`` or ``name:pkg/msg/Type``
                    (types of the episode topics are known; others are
                    looked up in the ROS graph when a publisher appears)
output_dir : string directory of the per-episode bags (default ``bags``)
per_episode : bool  one bag per episode (default true)
output : string     the file when ``per_episode`` is false
                    (default ``<output_dir>/recording_<date>_<time>.mcap``)
chunk_size : int    MCAP chunk size in bytes before compression (default 786432)
compression : string ``zstd`` (default), ``lz4`` or ``none``
close_delay : double seconds between an episode's result and closing its bag (dynamic)
idle_close : double  close a bag after this many seconds without messages, 0 = never (dynamic)
trial_params : string JSON object of the episode's flat parameters, stored in the trial record (dynamic)
"""
from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import QoSMessageLostInfo, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from ..bag.definitions import normalize_type_name, type_hash
from ..bag.episodes import ChannelSpec, EpisodeBags, SingleBag
from ..bag.trial import trial_from_result
from ..bag.typesupport import StampReader, StepReader, import_message_type, qos_to_yaml, stamp_reader, step_reader
from ..errors import BagError, ConfigError
from ..topics import RECORDED_TOPICS, TOPIC_CLOCK, TOPIC_RESULT, TOPIC_TYPES, absolute
from .base import SuspNode
from .lane import take_queued
from .params import ParamSpec, node_specs
from .qos import lockstep_qos, result_qos
from .runner import run_node

__all__ = ["RecorderNode", "main", "DEFAULT_TOPICS", "KNOWN_TYPES", "SPECS", "subscription_qos"]

NODE_NAME = "recorder"
RESULT_TOPIC = absolute(TOPIC_RESULT)
CLOCK_TOPIC = absolute(TOPIC_CLOCK)
#: every topic of an episode, with its type
KNOWN_TYPES: dict[str, str] = TOPIC_TYPES
DEFAULT_TOPICS: list[str] = list(RECORDED_TOPICS)
#: reader history depth per topic (samples buffered while the recorder catches up)
READER_DEPTH = 10000
#: messages taken from one subscription per callback before the executor serves the others
DRAIN_MAX = 1000

SPECS: list[ParamSpec] = node_specs("recorder")


def subscription_qos(topic: str, offered: Sequence[QoSProfile] = ()) -> QoSProfile:
    """QoS the recorder subscribes ``topic`` with.

    Episode topics use the fixed project QoS (reliable; ``/episode_result``
    transient-local); other topics adapt to the offered profiles like
    rosbag2: reliable only if every publisher is, transient-local only if
    every publisher is.  The reader keeps up to :data:`READER_DEPTH` samples
    per topic (a 10 s episode at 1 kHz), so a recorder that falls behind for
    a while catches up instead of losing samples.
    """
    if topic == RESULT_TOPIC:
        return result_qos(100)
    if topic in KNOWN_TYPES or not offered:
        return lockstep_qos(READER_DEPTH)
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=READER_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def parse_topic_entry(entry: str) -> tuple[str, str | None]:
    """``"/name"`` or ``"/name:pkg/msg/Type"`` -> (name, full type or a known type or None).

    Raises:
        ConfigError: Malformed entry.
    """
    name, _, typ = entry.strip().partition(":")
    if not name.startswith("/") or len(name) < 2:
        raise ConfigError(f"parameter 'topics': {entry!r} is not an absolute topic name like '/vehicle_state'")
    if typ:
        try:
            return name, normalize_type_name(typ)
        except ValueError as exc:
            raise ConfigError(f"parameter 'topics': {entry!r}: {exc}") from None
    return name, KNOWN_TYPES.get(name)


class _Topic:
    __slots__ = ("name", "type_name", "cls", "read", "step", "episode", "last_step", "stride", "lost")

    def __init__(self, name: str, type_name: str, cls: type, read: StampReader, step: StepReader | None) -> None:
        self.name = name
        self.type_name = type_name
        self.cls = cls
        self.read = read
        self.step = step
        self.episode: int | None = None
        self.last_step = -1
        self.stride = 0  # smallest step increment seen in this episode (a 100 Hz controller: 10)
        self.lost = 0  # messages found missing (step gaps and DDS message_lost events)

    def gap(self, data: bytes) -> tuple[int, int, int] | None:
        """``(episode, missing, step)`` when this message's step skips samples of its episode, else None."""
        if self.step is None:
            return None
        es = self.step(data)
        if es is None:
            return None
        episode, step = es
        if episode != self.episode:
            self.episode, self.last_step, self.stride = episode, step, 0
            return None
        diff = step - self.last_step
        if diff <= 0:
            return None  # a repeat, or an old sample: no gap
        self.last_step = step
        if not self.stride or diff < self.stride:
            self.stride = diff
            return None
        missing = diff // self.stride - 1
        return (episode, missing, step) if missing > 0 else None


class RecorderNode(SuspNode):
    """Records raw messages of its topics into MCAP bags (see the module docstring)."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(NODE_NAME, SPECS, **kw)
        p = self.snapshot()
        entries = [parse_topic_entry(e) for e in p["topics"]]
        if not entries:
            raise ConfigError("parameter 'topics' is empty: nothing to record")
        self._topics: dict[str, _Topic] = {}
        self._wanted: set[str] = set()
        self._subs: list[tuple[Any, str]] = []  # (subscription, topic)
        self._last_stamp = 0
        self.received = 0
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._lost_reported = False
        self._sink = self._make_sink(p, [n for n, _ in entries])
        for name, typ in entries:
            if typ is None:
                self._wanted.add(name)
            else:
                self._subscribe(name, typ)
        # wall-clock timers: with use_sim_time, ROS-time timers stop with /clock at an episode's end
        if self._wanted:
            self.create_timer(0.25, self._discover_callback, clock=self._steady)
        self.create_timer(0.1, self._poll_callback, clock=self._steady)
        self.get_logger().info(f"recording {len(entries)} topic(s): {', '.join(n for n, _ in entries)}")

    # -- set-up ------------------------------------------------------------
    def _notify(self, text: str) -> None:
        self.console_logger().info(text)

    def _make_sink(self, p: dict[str, Any], names: list[str]) -> EpisodeBags | SingleBag:
        log = self._notify
        if p["per_episode"]:
            others = [n for n in names if n != RESULT_TOPIC and n in KNOWN_TYPES and n != CLOCK_TOPIC]
            return EpisodeBags(p["output_dir"], self._channel_spec, chunk_size=p["chunk_size"],
                               compression=p["compression"], close_delay=p["close_delay"],
                               idle_close=p["idle_close"], results_open_bags=not others, notify=log)
        out = p["output"] or str(Path(p["output_dir"]) / time.strftime("recording_%Y%m%d_%H%M%S.mcap"))
        return SingleBag(out, self._channel_spec, chunk_size=p["chunk_size"], compression=p["compression"],
                         notify=log)

    def _subscribe(self, topic: str, type_name: str, offered: Sequence[QoSProfile] = ()) -> None:
        try:
            cls = import_message_type(type_name)
        except BagError as exc:
            raise ConfigError(f"cannot record {topic}: {exc}") from None
        self._topics[topic] = _Topic(topic, type_name, cls, stamp_reader(cls), step_reader(cls))
        self._wanted.discard(topic)

        holder: list[Any] = []

        def callback(data: bytes, topic: str = topic) -> None:
            self._message_callback(topic, data)
            self._drain(holder[0], topic)

        def lost_callback(info: QoSMessageLostInfo, topic: str = topic) -> None:
            self._lost(topic, int(info.total_count_change), "reported lost by DDS")

        events = SubscriptionEventCallbacks(message_lost=lost_callback)
        try:
            sub = self.create_subscription(cls, topic, callback, subscription_qos(topic, offered), raw=True,
                                           event_callbacks=events)
        except Exception as exc:  # noqa: BLE001 - an rmw without the message_lost event
            self.get_logger().warning(f"{topic}: cannot watch for lost messages ({exc}); step gaps still warn")
            sub = self.create_subscription(cls, topic, callback, subscription_qos(topic, offered), raw=True)
        holder.append(sub)
        self._subs.append((sub, topic))

    def _lost(self, topic: str, n: int, how: str) -> None:
        if n <= 0:
            return
        t = self._topics[topic]
        t.lost += n
        self.warn_throttled(f"lost {topic}", f"{topic}: {n} message(s) {how}; {t.lost} lost on this topic so "
                            "far: its bag is incomplete", period=1.0)

    def _drain(self, sub: Any, topic: str, limit: int = DRAIN_MAX) -> int:
        """Take the messages already queued on ``sub`` (up to ``limit``) in this callback; how many.

        rclpy's executor takes one message per wake-up and rebuilds its wait
        set each time, which caps a Python subscriber near 5000 messages/s;
        draining the queue here records 80000+ messages/s (bench/bench_recorder.py).
        """
        return take_queued(sub, lambda data: self._message_callback(topic, data), limit=limit, quiet=True)

    def drain_all(self, timeout: float = 5.0) -> int:
        """Record every message queued on any subscription (at most ``timeout`` wall seconds); how many.

        Called before a bag closes (and at shutdown): a recorder that fell
        behind under load still has the end of the episode queued in its
        readers when the episode's result arrives, and the bag must hold it.
        """
        end = time.monotonic() + timeout
        total = 0
        while True:
            n = sum(self._drain(sub, topic) for sub, topic in self._subs)
            total += n
            if n == 0 or time.monotonic() > end:
                return total

    def _discover_callback(self) -> None:
        """Subscribe to wanted topics of unknown type once a publisher shows their type."""
        if not self._wanted:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._wanted and types:
                offered = [i.qos_profile for i in self.get_publishers_info_by_topic(name)]
                try:
                    self._subscribe(name, types[0], offered)
                    self.get_logger().info(f"found {name} ({types[0]}): recording it")
                except ConfigError as exc:
                    self._wanted.discard(name)
                    self.get_logger().error(str(exc))

    def _channel_spec(self, topic: str) -> ChannelSpec:
        t = self._topics[topic]
        infos = self.get_publishers_info_by_topic(topic)
        h = next((str(i.topic_type_hash) for i in infos if i.topic_type_hash.version > 0), "")
        h = h or type_hash(t.type_name)
        return ChannelSpec(topic, t.type_name, qos_to_yaml([i.qos_profile for i in infos]), h)

    # -- messages ------------------------------------------------------------
    def _message_callback(self, topic: str, data: bytes) -> None:
        self.received += 1
        t = self._topics[topic]
        if t.step is not None and (g := t.gap(data)) is not None:
            self._lost(topic, g[1], f"of episode {g[0]} missing before step {g[2]}")
        stamp, episode = t.read(data)
        if stamp is None:
            stamp = self._last_stamp
        else:
            self._last_stamp = stamp
        if topic == RESULT_TOPIC and episode is not None:
            self._result(t, data, stamp, episode)
            return
        self._sink.write(topic, data, stamp, episode)

    def _result(self, t: _Topic, data: bytes, stamp: int, episode: int) -> None:
        sink = self._sink
        if isinstance(sink, EpisodeBags) and not sink.wants_result(episode):
            self.get_logger().debug(f"ignoring the result of episode {episode}: no bag of it was recorded")
            return
        sink.write(t.name, data, stamp, episode)
        try:
            trial = trial_from_result(deserialize_message(data, t.cls), self._trial_params())
        except Exception as exc:  # noqa: BLE001 - a malformed result must not stop the recording
            self.get_logger().error(f"episode {episode}: cannot decode its result: {exc}")
            return
        sink.finish(episode, trial, time.monotonic())

    def _trial_params(self) -> dict[str, Any] | None:
        text = self.get_parameter("trial_params").value
        if not text:
            return None
        try:
            value = json.loads(text)
        except ValueError:
            self.warn_throttled("trial_params", "parameter trial_params is not JSON; not storing it")
            return None
        return value if isinstance(value, dict) else None

    def _poll_callback(self) -> None:
        sink = self._sink
        if isinstance(sink, EpisodeBags):
            sink.close_delay = float(self.get_parameter("close_delay").value)
            sink.idle_close = float(self.get_parameter("idle_close").value)
            if sink.late:
                self.warn_throttled("late", f"{sink.late} message(s) arrived after their episode's bag closed "
                                    "and were dropped; raise close_delay")
            if sink.due(time.monotonic()):
                self.drain_all()  # what is still queued belongs in the bags about to close
        sink.poll(time.monotonic())

    # -- shutdown ------------------------------------------------------------
    def lost_counts(self) -> dict[str, int]:
        """Messages found missing per topic (step gaps and DDS message_lost events)."""
        return {n: t.lost for n, t in self._topics.items() if t.lost}

    def close_bags(self) -> None:
        """Record what is still queued (up to 2 s), then complete every open bag (idempotent)."""
        self.begin_stop()
        if self._sink.open_paths():
            with contextlib.suppress(Exception):  # shutting down: close the bags whatever happens
                self.drain_all(timeout=2.0)
        self._sink.close_all()
        if (lost := self.lost_counts()) and not self._lost_reported:
            self._lost_reported = True
            self.console_logger().warning("messages lost while recording: "
                                                + ", ".join(f"{t} {n}" for t, n in lost.items()))

    def destroy_node(self) -> None:
        """Close the bags, then destroy the node."""
        try:
            self.close_bags()
        finally:
            super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    """Console script: run the recorder until SIGINT / SIGTERM (exit code 0)."""
    return run_node(RecorderNode, SPECS, NODE_NAME, args)
