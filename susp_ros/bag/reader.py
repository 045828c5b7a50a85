"""Read MCAP bags (ours and rosbag2's): topics, counts, messages in time order, metadata.

:class:`BagReader` wraps ``mcap.reader.SeekingReader`` and turns every
low-level failure into one :class:`~susp_ros.errors.BagError` whose
message names the file: a missing file, a file that is not MCAP, a
truncated file (no footer or summary: the recorder was killed; see
:func:`susp_ros.bag.recover.recover`), or a corrupt chunk.

A rosbag2 bag *directory* (``metadata.yaml`` plus one ``.mcap`` file) may be
given instead of the file.

The trial metadata (:data:`TRIAL_METADATA`, written by the recorder when an
episode's result arrives) is returned parsed by :meth:`BagReader.trials`
and :func:`read_trial`.
"""
from __future__ import annotations

import json
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import zstandard
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Schema, Statistics
from mcap.summary import Summary

from ..errors import BagError

__all__ = [
    "BagReader",
    "BagMessage",
    "TopicInfo",
    "TRIAL_METADATA",
    "read_trial",
    "resolve_bag_path",
    "parse_trial",
    "MCAP_MAGIC",
]

#: name of the MCAP metadata record holding a trial's design, metrics and objective
TRIAL_METADATA = "susp_trial"

#: what the mcap library raises on damaged input, and only that (a bug elsewhere is not a damaged bag):
#: its own McapError (bad magic, unexpected record, end of file, record over the size limit); struct.error
#: for a record cut short; ValueError for a CRC mismatch (CRCValidationError), an unknown opcode or text that
#: does not decode; KeyError for a message whose channel or schema id the summary lacks; zstandard.ZstdError
#: for a garbled zstd chunk, RuntimeError for a garbled lz4 chunk (lz4.frame raises nothing more specific);
#: OverflowError for a garbled record length too large to read; OSError for a seek outside the file.
_DAMAGED = (McapError, struct.error, ValueError, KeyError, zstandard.ZstdError, RuntimeError, OverflowError,
            OSError)
#: MCAP's leading and trailing magic bytes (format version 0)
MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class TopicInfo:
    """One topic (MCAP channel) of a bag.

    Attributes:
        name: Topic name.
        type_name: Message type (schema name), e.g. ``susp_interfaces/msg/VehicleState``.
        message_count: Messages on the topic.
        encoding: Message encoding (``cdr`` for ROS 2).
        schema_encoding: ``ros2msg``, ``ros2idl`` or ``""``.
        definition: Schema text.
        qos_yaml: ``offered_qos_profiles`` channel metadata (rosbag2 YAML).
        type_hash: ``topic_type_hash`` channel metadata (RIHS01) or ``""``.
    """

    name: str
    type_name: str
    message_count: int
    encoding: str
    schema_encoding: str
    definition: str
    qos_yaml: str
    type_hash: str


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: serialized bytes plus times in ns."""

    topic: str
    type_name: str
    log_time: int
    publish_time: int
    data: bytes = field(repr=False)


def resolve_bag_path(path: str | os.PathLike[str]) -> Path:
    """The ``.mcap`` file of ``path`` (itself, or the one file in a rosbag2 bag directory).

    Raises:
        BagError: Nothing there, or a directory without exactly one ``.mcap`` file.
    """
    p = Path(path)
    if p.is_dir():
        files = sorted(p.glob("*.mcap"))
        if len(files) != 1:
            raise BagError(f"bag directory {p} holds {len(files)} .mcap files; give one file")
        return files[0]
    if not p.exists():
        raise BagError(f"bag {p} does not exist")
    return p


_PLAIN_TRIAL_KEYS = frozenset({"format", "mode", "message"})


def parse_trial(data: dict[str, str]) -> dict[str, Any]:
    """Decode one ``susp_trial`` metadata record (see :mod:`susp_ros.bag.trial`)."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        if k in _PLAIN_TRIAL_KEYS:
            out[k] = v
            continue
        try:
            out[k] = json.loads(v)
        except ValueError:
            out[k] = v
    return out


class BagReader:
    """An open MCAP bag.

    Args:
        path: ``.mcap`` file or rosbag2 bag directory.

    Raises:
        BagError: Missing, not MCAP, truncated (no summary) or corrupt; the
            message names the file.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = resolve_bag_path(path)
        try:
            self._f: IO[bytes] = open(self.path, "rb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagError(f"cannot open bag {self.path}: {exc.strerror or exc}") from None
        try:
            self._open()
        except BaseException:
            self._f.close()
            raise

    def _fail(self, what: str, exc: BaseException | None = None) -> BagError:
        detail = f" ({exc})" if exc is not None and str(exc) else ""
        return BagError(f"bag {self.path}: {what}{detail}")

    def _open(self) -> None:
        head = self._f.read(len(MCAP_MAGIC))
        if not head:
            raise BagError(f"bag {self.path} is empty (0 bytes), not an MCAP file")
        if head != MCAP_MAGIC:
            raise BagError(f"{self.path} is not an MCAP file: it starts with {head!r}, "
                           f"not the MCAP magic {MCAP_MAGIC!r}")
        self._f.seek(-len(MCAP_MAGIC), os.SEEK_END)
        if self._f.tell() < len(MCAP_MAGIC) or self._f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"bag {self.path} is truncated or was not closed (no closing MCAP magic, so no "
                           f"summary); recover its complete chunks with: susp bag recover {self.path}")
        self._f.seek(0)
        try:
            self._reader = SeekingReader(self._f, validate_crcs=True)  # a garbled chunk is an error, not lost data
            header = self._reader.get_header()
        except _DAMAGED as exc:
            raise self._fail("is corrupt: its MCAP header record cannot be read", exc) from None
        try:
            summary = self._reader.get_summary()
        except _DAMAGED as exc:
            raise self._fail("is corrupt: its footer or summary section cannot be read", exc) from None
        if summary is None:
            raise BagError(f"bag {self.path} has no MCAP summary section (written without one); "
                           f"rebuild it with: susp bag recover {self.path}")
        self.profile: str = header.profile
        self.library: str = header.library
        self._summary: Summary = summary
        self._stats: Statistics | None = summary.statistics
        self.topics: dict[str, TopicInfo] = self._topic_infos()

    def _topic_infos(self) -> dict[str, TopicInfo]:
        counts = dict(self._stats.channel_message_counts) if self._stats else self._count_messages()
        out: dict[str, TopicInfo] = {}
        for cid, ch in sorted(self._summary.channels.items()):
            schema: Schema | None = self._summary.schemas.get(ch.schema_id)
            out[ch.topic] = TopicInfo(
                name=ch.topic,
                type_name=schema.name if schema else "",
                message_count=int(counts.get(cid, 0)) + (out[ch.topic].message_count if ch.topic in out else 0),
                encoding=ch.message_encoding,
                schema_encoding=schema.encoding if schema else "",
                definition=schema.data.decode("utf-8", "replace") if schema else "",
                qos_yaml=ch.metadata.get("offered_qos_profiles", ""),
                type_hash=ch.metadata.get("topic_type_hash", ""),
            )
        return out

    def _count_messages(self) -> dict[int, int]:
        counts: dict[int, int] = {}
        for _, ch, _msg in self._iter_raw(None, None, None):
            counts[ch.id] = counts.get(ch.id, 0) + 1
        return counts

    # -- context manager -------------------------------------------------
    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Close the file."""
        self._f.close()

    # -- summary ---------------------------------------------------------
    @property
    def message_count(self) -> int:
        """Messages in the bag."""
        return sum(t.message_count for t in self.topics.values())

    @property
    def start_time(self) -> int:
        """Log time of the first message (ns); 0 for an empty bag."""
        if self._stats is not None:
            return int(self._stats.message_start_time)
        return min((c.message_start_time for c in self._summary.chunk_indexes), default=0)

    @property
    def end_time(self) -> int:
        """Log time of the last message (ns); 0 for an empty bag."""
        if self._stats is not None:
            return int(self._stats.message_end_time)
        return max((c.message_end_time for c in self._summary.chunk_indexes), default=0)

    @property
    def duration(self) -> int:
        """``end_time - start_time`` in ns."""
        return self.end_time - self.start_time if self.message_count else 0

    @property
    def chunk_count(self) -> int:
        """Chunks in the bag."""
        return len(self._summary.chunk_indexes)

    # -- messages ----------------------------------------------------------
    def _iter_raw(self, topics: Iterable[str] | None, start: int | None,
                  end: int | None) -> Iterator[Any]:
        try:
            yield from self._reader.iter_messages(topics=list(topics) if topics is not None else None,
                                                  starting_at=start, ending_before=end,
                                                  log_time_order=True)
        except _DAMAGED as exc:
            raise self._fail("is corrupt: cannot read its messages", exc) from None

    def messages(self, topics: Iterable[str] | None = None, *, start: int | None = None,
                 end: int | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order (file order among equal times).

        Args:
            topics: Only these topics (default: all).
            start: Only log times >= ``start`` (ns).
            end: Only log times < ``end`` (ns).

        Raises:
            BagError: A chunk cannot be read.
        """
        for schema, channel, msg in self._iter_raw(topics, start, end):
            yield BagMessage(topic=channel.topic, type_name=schema.name if schema else "",
                             log_time=msg.log_time, publish_time=msg.publish_time, data=msg.data)

    # -- metadata ----------------------------------------------------------
    def metadata(self, name: str | None = None) -> list[tuple[str, dict[str, str]]]:
        """Metadata records ``(name, mapping)`` in file order, optionally only those named ``name``.

        Raises:
            BagError: A record cannot be read.
        """
        try:
            return [(m.name, dict(m.metadata)) for m in self._reader.iter_metadata()
                    if name is None or m.name == name]
        except _DAMAGED as exc:
            raise self._fail("is corrupt: cannot read its metadata", exc) from None

    def trials(self) -> list[dict[str, Any]]:
        """Every ``susp_trial`` record, decoded (one per episode result recorded)."""
        return [parse_trial(d) for _, d in self.metadata(TRIAL_METADATA)]


def read_trial(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The (last) trial record of a bag: ``design``, ``metrics``, ``objective``, ``mode``, ...; None if absent.

    Raises:
        BagError: The bag cannot be read.
    """
    with BagReader(path) as r:
        trials = r.trials()
    return trials[-1] if trials else None
