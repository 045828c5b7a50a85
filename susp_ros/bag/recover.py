"""Recover the complete chunks of an MCAP bag whose writer died (SIGKILL, power loss).

A bag being recorded has a header, then records (schemas, channels, chunks
with their message indexes, metadata) appended as they complete; the summary
and footer come only at close.  :func:`recover` scans the file record by
record, keeps every complete record (a chunk is kept when it decompresses and
its CRC matches), stops at the first incomplete one (the unfinished tail)
and writes the messages, in their original order and bytes, with their
schemas, channels and metadata, to a new, complete bag with a summary.
"""
from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from ..errors import BagError
from .definitions import MessageDefinition
from .reader import MCAP_MAGIC, resolve_bag_path
from .writer import DEFAULT_CHUNK_SIZE, BagWriter

__all__ = ["recover", "RecoveryReport", "default_recovered_path"]

_RECORD_HEAD = struct.Struct("<BQ")


@dataclass
class RecoveryReport:
    """What :func:`recover` found.

    Attributes:
        source, output: Input and written file.
        complete: The input had a footer (it was closed properly).
        chunks: Complete chunks recovered.
        bad_chunks: Chunks skipped because they did not decompress or failed their CRC.
        messages: Messages written to ``output``.
        orphans: Messages dropped because their channel record was lost.
        tail_bytes: Bytes at the end of the input that did not form a complete record.
        topic_counts: Messages per topic in ``output``.
    """

    source: Path
    output: Path
    complete: bool = False
    chunks: int = 0
    bad_chunks: int = 0
    messages: int = 0
    orphans: int = 0
    tail_bytes: int = 0
    topic_counts: dict[str, int] = field(default_factory=dict)

    def summary(self) -> str:
        """One-paragraph human summary."""
        state = ("was complete" if self.complete
                 else f"was truncated ({self.tail_bytes} bytes of unfinished tail dropped)")
        extra = f", {self.bad_chunks} corrupt chunk(s) skipped" if self.bad_chunks else ""
        orphans = f", {self.orphans} message(s) without channel dropped" if self.orphans else ""
        return (f"{self.source} {state}; recovered {self.messages} messages from {self.chunks} chunk(s)"
                f"{extra}{orphans} into {self.output}")


def default_recovered_path(src: Path) -> Path:
    """``name.recovered.mcap`` next to ``name.mcap``."""
    return src.with_name(src.stem + ".recovered.mcap")


class _Scan:
    """Records of a possibly truncated file, collected in order."""

    def __init__(self, report: RecoveryReport) -> None:
        self.report = report
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.items: list[Message | Metadata | Channel] = []

    def add(self, record: object) -> bool:
        """Take one record; False when the data section has ended."""
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
            self.items.append(record)
        elif isinstance(record, Message | Metadata):
            self.items.append(record)
        elif isinstance(record, Chunk):
            self._chunk(record)
        elif isinstance(record, DataEnd | Footer):
            return False
        return True

    def _chunk(self, chunk: Chunk) -> None:
        try:
            inner = breakup_chunk(chunk, validate_crc=True)
        except Exception:  # noqa: BLE001 - any decoding failure: skip this chunk
            self.report.bad_chunks += 1
            return
        self.report.chunks += 1
        for r in inner:
            self.add(r)


def _records(f: IO[bytes], size: int, report: RecoveryReport) -> list[object]:
    """Complete records after the magic; sets ``report.complete`` or ``report.tail_bytes``."""
    out: list[object] = []
    pos = len(MCAP_MAGIC)
    while pos + _RECORD_HEAD.size <= size:
        f.seek(pos)
        head = f.read(_RECORD_HEAD.size)
        _, length = _RECORD_HEAD.unpack(head)
        end = pos + _RECORD_HEAD.size + length
        if end > size:
            break
        body = f.read(length)
        try:
            rec = next(StreamReader(io.BytesIO(head + body), skip_magic=True, emit_chunks=True).records, None)
        except Exception:  # noqa: BLE001 - a garbled record ends the usable part
            break
        if rec is not None:
            out.append(rec)
        pos = end
        if isinstance(rec, Footer):
            report.complete = True
            return out
    report.tail_bytes = size - pos
    return out


def _write(scan: _Scan, dst: Path, chunk_size: int, compression: str) -> None:
    report = scan.report
    with BagWriter(dst, chunk_size=chunk_size, compression=compression, overwrite=True) as w:
        topic_of: dict[int, str] = {}
        for item in scan.items:
            if isinstance(item, Channel):
                schema = scan.schemas.get(item.schema_id)
                type_name = schema.name if schema else ""
                definition = (MessageDefinition(type_name, schema.encoding, schema.data.decode("utf-8", "replace"))
                              if schema else MessageDefinition(type_name, "", ""))
                try:
                    w.add_topic(item.topic, type_name, qos_yaml=item.metadata.get("offered_qos_profiles", ""),
                                topic_type_hash=item.metadata.get("topic_type_hash", ""), definition=definition)
                except BagError:
                    continue
                topic_of[item.id] = item.topic
            elif isinstance(item, Message):
                topic = topic_of.get(item.channel_id)
                if topic is None:
                    report.orphans += 1
                    continue
                w.write(topic, item.data, item.log_time, item.publish_time)
                report.messages += 1
                report.topic_counts[topic] = report.topic_counts.get(topic, 0) + 1
            elif isinstance(item, Metadata) and item.name != "rosbag2":
                w.add_metadata(item.name, dict(item.metadata))


def recover(src: str | os.PathLike[str], dst: str | os.PathLike[str] | None = None, *,
            chunk_size: int = DEFAULT_CHUNK_SIZE, compression: str = "zstd") -> RecoveryReport:
    """Write every complete chunk of ``src`` into a new complete bag ``dst``.

    Args:
        src: Bag file, possibly truncated.
        dst: Output file (default ``<name>.recovered.mcap`` next to ``src``); replaced if it exists.
        chunk_size, compression: Options of the new file.

    Returns:
        What was recovered.

    Raises:
        BagError: ``src`` is missing or not MCAP, ``dst`` is ``src``, or ``dst`` cannot be written.
    """
    src_p = resolve_bag_path(src)
    dst_p = Path(dst) if dst is not None else default_recovered_path(src_p)
    if dst_p.exists() and dst_p.resolve() == src_p.resolve():
        raise BagError(f"bag {src_p}: the recovered copy must be another file")
    report = RecoveryReport(source=src_p, output=dst_p)
    try:
        with open(src_p, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            head = f.read(len(MCAP_MAGIC))
            if head != MCAP_MAGIC:
                raise BagError(f"{src_p} is not an MCAP file: it starts with {head!r}, "
                               f"not the MCAP magic {MCAP_MAGIC!r}")
            records = _records(f, size, report)
    except OSError as exc:
        raise BagError(f"cannot read bag {src_p}: {exc.strerror or exc}") from None
    scan = _Scan(report)
    for rec in records:
        if not scan.add(rec):
            break
    _write(scan, dst_p, chunk_size, compression)
    return report
