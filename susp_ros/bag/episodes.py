"""Where the recorder puts each message: one bag per episode, or one bag for everything.

No ROS here; the recorder node feeds :class:`EpisodeBags` or :class:`SingleBag`
with ``(topic, bytes, log time, episode id)`` and tells it when an episode's
result arrived.

One bag per episode (:class:`EpisodeBags`)
    ``episode_<id>.mcap`` in the output directory (``episode_<id>_<n>.mcap``
    if that exists) is opened by the first message carrying a new episode id.
    The episode's ``/episode_result`` writes the trial record
    (:data:`~susp_ros.bag.reader.TRIAL_METADATA`) into the bag and closes it
    once ``close_delay`` seconds have passed since the result *and* since the
    bag's last message, so that messages of other topics still in flight (DDS
    does not order topics against each other; a recorder that fell behind
    under load receives the end of the episode after its result) land in it too.
    A bag that received nothing for ``idle_close`` seconds (an episode that
    ended without a result) is closed as it is.
    Messages without an episode id (``/clock``) go to the newest open bag;
    while none is open the last ``pending_limit`` of them are kept for the
    next one.  A message of an episode whose bag is already closed is counted
    in :attr:`EpisodeBags.late` and dropped.
"""
from __future__ import annotations

import collections
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from .reader import TRIAL_METADATA
from .writer import DEFAULT_CHUNK_SIZE, BagWriter

__all__ = ["ChannelSpec", "EpisodeBags", "SingleBag", "episode_bag_path"]


@dataclass(frozen=True)
class ChannelSpec:
    """What a bag needs to create a topic's channel."""

    topic: str
    type_name: str
    qos_yaml: str = ""
    type_hash: str = ""


ChannelLookup = Callable[[str], ChannelSpec]
Notify = Callable[[str], None]


def _quiet(_: str) -> None:
    pass


def episode_bag_path(output_dir: str | os.PathLike[str], episode_id: int) -> Path:
    """``episode_<id>.mcap`` in ``output_dir``, or the first free ``episode_<id>_<n>.mcap``."""
    d = Path(output_dir)
    p = d / f"episode_{episode_id}.mcap"
    n = 1
    while p.exists():
        p = d / f"episode_{episode_id}_{n}.mcap"
        n += 1
    return p


class _Bag:
    """A writer that creates channels on first use."""

    def __init__(self, path: Path, lookup: ChannelLookup, chunk_size: int, compression: str) -> None:
        self.writer = BagWriter(path, chunk_size=chunk_size, compression=compression)
        self._lookup = lookup
        self.close_at: float | None = None
        self.first_wall = 0.0
        self.last_wall = 0.0

    def write(self, topic: str, data: bytes, log_time: int) -> None:
        w = self.writer
        if not w.has_topic(topic):
            spec = self._lookup(topic)
            w.add_topic(topic, spec.type_name, qos_yaml=spec.qos_yaml, topic_type_hash=spec.type_hash)
        w.write(topic, data, log_time)
        self.last_wall = time.monotonic()
        if not self.first_wall:
            self.first_wall = self.last_wall

    def describe(self) -> str:
        """``N messages, first to last written in S s wall``."""
        n = self.writer.message_count
        span = self.last_wall - self.first_wall
        return f"{n} messages, first to last written in {span:.3f} s wall"


class SingleBag:
    """Everything into one file; every episode result adds a trial record.

    Args:
        path: Output file.
        lookup: Channel description of a topic.
        chunk_size, compression: Writer options.
    """

    def __init__(self, path: str | os.PathLike[str], lookup: ChannelLookup, *,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, compression: str = "zstd",
                 notify: Notify = _quiet) -> None:
        self._bag = _Bag(Path(path), lookup, chunk_size, compression)
        self.path = self._bag.writer.path
        self.late = 0
        self._notify = notify
        notify(f"recording into {self.path}")

    def write(self, topic: str, data: bytes, log_time: int, episode_id: int | None) -> None:
        """Append one message."""
        self._bag.write(topic, data, log_time)

    def finish(self, episode_id: int, trial: Mapping[str, str], now: float) -> None:
        """Store an episode's trial record."""
        self._bag.writer.add_metadata(TRIAL_METADATA, trial)

    def poll(self, now: float) -> None:
        """Nothing to do on a timer."""

    def open_paths(self) -> list[Path]:
        """The file being written (until :meth:`close_all`)."""
        return [] if self._bag.writer.closed else [self.path]

    def close_all(self) -> None:
        """Complete the file."""
        if not self._bag.writer.closed:
            self._bag.writer.close()
            self._notify(f"closed {self.path} ({self._bag.describe()})")


class EpisodeBags:
    """One bag per episode id (see the module docstring).

    Args:
        output_dir: Directory of the bags (created).
        lookup: Channel description of a topic.
        chunk_size, compression: Writer options.
        close_delay: Seconds between an episode's result and closing its bag.
        results_open_bags: Whether a result of an episode never seen opens a bag
            (only when no other episode topic is recorded); otherwise such a
            result -- e.g. an old one replayed by transient-local durability --
            is ignored.
        pending_limit: Messages without episode id kept while no bag is open.
        idle_close: Close a bag after this many seconds without messages (0: never).
        notify: Called with a line of text when a bag opens or closes.
    """

    def __init__(self, output_dir: str | os.PathLike[str], lookup: ChannelLookup, *,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, compression: str = "zstd", close_delay: float = 1.0,
                 results_open_bags: bool = False, pending_limit: int = 1000, idle_close: float = 30.0,
                 notify: Notify = _quiet) -> None:
        self.output_dir = Path(output_dir)
        self._lookup = lookup
        self._chunk_size = chunk_size
        self._compression = compression
        self.close_delay = float(close_delay)
        self.idle_close = float(idle_close)
        self._results_open = results_open_bags
        self._bags: dict[int, _Bag] = {}
        self._order: list[int] = []
        self._done: set[int] = set()
        self._pending: collections.deque[tuple[str, bytes, int]] = collections.deque(maxlen=pending_limit)
        self._notify = notify
        self.late = 0
        self.closed_paths: list[Path] = []

    def _open(self, episode_id: int) -> _Bag:
        path = episode_bag_path(self.output_dir, episode_id)
        bag = _Bag(path, self._lookup, self._chunk_size, self._compression)
        self._bags[episode_id] = bag
        self._order.append(episode_id)
        self._notify(f"episode {episode_id}: recording into {path}")
        while self._pending:
            bag.write(*self._pending.popleft())
        return bag

    def _newest(self) -> _Bag | None:
        for eid in reversed(self._order):
            bag = self._bags[eid]
            if bag.close_at is None:
                return bag
        return self._bags[self._order[-1]] if self._order else None

    def write(self, topic: str, data: bytes, log_time: int, episode_id: int | None) -> None:
        """Route one message to its episode's bag (opening it if new)."""
        if episode_id is None:
            bag = self._newest()
            if bag is None:
                self._pending.append((topic, data, log_time))
                return
        else:
            bag = self._bags.get(episode_id)
            if bag is None:
                if episode_id in self._done:
                    self.late += 1
                    return
                bag = self._open(episode_id)
        bag.write(topic, data, log_time)

    def wants_result(self, episode_id: int) -> bool:
        """Whether a result of ``episode_id`` belongs in a bag (False: stale, ignore it)."""
        return episode_id in self._bags or (self._results_open and episode_id not in self._done)

    def finish(self, episode_id: int, trial: Mapping[str, str], now: float) -> None:
        """Store the trial record of ``episode_id`` and schedule its bag's close."""
        bag = self._bags.get(episode_id)
        if bag is None:
            return
        bag.writer.add_metadata(TRIAL_METADATA, trial)
        if bag.close_at is None:
            bag.close_at = now + self.close_delay

    def poll(self, now: float) -> None:
        """Close the bags whose close time has come, and those idle for ``idle_close`` s.

        Args:
            now: ``time.monotonic()``.
        """
        for eid in [e for e, b in self._bags.items() if self._due(b, now)]:
            self._close(eid)

    def due(self, now: float) -> bool:
        """Whether :meth:`poll` at ``now`` would close a bag."""
        return any(self._due(b, now) for b in self._bags.values())

    def _due(self, bag: _Bag, now: float) -> bool:
        if bag.close_at is not None:
            # and nothing for it for close_delay: a recorder behind under load is still receiving the episode
            return bag.close_at <= now and now - bag.last_wall >= self.close_delay
        return self.idle_close > 0 and bag.last_wall > 0 and now - bag.last_wall > self.idle_close

    def _close(self, episode_id: int) -> None:
        bag = self._bags.pop(episode_id)
        self._order.remove(episode_id)
        self._done.add(episode_id)
        bag.writer.close()
        self.closed_paths.append(bag.writer.path)
        self._notify(f"episode {episode_id}: closed {bag.writer.path} ({bag.describe()})")

    def open_paths(self) -> list[Path]:
        """Bags being written."""
        return [self._bags[e].writer.path for e in self._order]

    def close_all(self) -> None:
        """Complete every open bag (shutdown)."""
        errors = []
        for eid in list(self._order):
            try:
                self._close(eid)
            except Exception as exc:  # noqa: BLE001 - close the others, then report
                errors.append(exc)
        if errors:
            raise errors[0]
