"""MCAP bag writer in rosbag2's layout (profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages).

One :class:`BagWriter` writes one ``.mcap`` file with the ``mcap`` library:

* header profile ``ros2``; one schema per message type (encoding
  ``ros2msg``, full definition text with every nested type, see
  :mod:`.definitions`); one channel per topic, message encoding ``cdr``, with
  the channel metadata rosbag2 writes: ``offered_qos_profiles`` (YAML) and
  ``topic_type_hash`` (RIHS01);
* messages are the serialized CDR bytes exactly as given;
* chunked (default 768 KiB, rosbag2's chunk size) and zstd-compressed, with
  message indexes after every chunk and a summary (schemas, channels,
  statistics, chunk and metadata indexes) at :meth:`BagWriter.close`;
* a ``rosbag2`` metadata record (``serialized_metadata``: the bag's
  ``metadata.yaml`` content) at close, as rosbag2's MCAP storage writes.

Crash safety: the file is written without user-space buffering, one chunk
at a time, so every chunk completed before a SIGKILL is on disk and
:func:`susp_ros.bag.recover.recover` gets it back; only the chunk being
filled is lost.
"""
from __future__ import annotations

import io
import os
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer

from .. import __version__
from ..errors import BagError
from .definitions import MessageDefinition, message_definition, normalize_type_name, type_hash

__all__ = ["BagWriter", "DEFAULT_CHUNK_SIZE", "LIBRARY", "PROFILE", "COMPRESSIONS"]

#: rosbag2's default MCAP chunk size (McapWriterOptions::chunkSize)
DEFAULT_CHUNK_SIZE = 768 * 1024
PROFILE = "ros2"
LIBRARY = f"susp_ros.bag/{__version__}"
COMPRESSIONS: dict[str, CompressionType] = {
    "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class _UnbufferedFile:
    """Write-only file without user-space buffering: whatever ``write`` returns from is in the OS.

    Deliberately not an ``io.RawIOBase`` (``mcap.writer.Writer`` would wrap one
    in a ``BufferedWriter``, which keeps finished chunks in memory).
    """

    def __init__(self, path: Path) -> None:
        self._f = io.FileIO(path, "wb")
        self._pos = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            n = self._f.write(view)
            if n is None:  # pragma: no cover - blocking file, never None
                continue
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here."""

    def fsync(self) -> None:
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()


class _Topic:
    __slots__ = ("name", "type_name", "channel_id", "count", "qos_yaml", "type_hash")

    def __init__(self, name: str, type_name: str, channel_id: int, qos_yaml: str, hash_: str) -> None:
        self.name = name
        self.type_name = type_name
        self.channel_id = channel_id
        self.count = 0
        self.qos_yaml = qos_yaml
        self.type_hash = hash_


class BagWriter:
    """Write one MCAP bag file the way rosbag2's MCAP storage does.

    Args:
        path: Output file (``.mcap``); parent directories are created.
        chunk_size: Chunk size in bytes before compression.
        compression: ``zstd`` (default), ``lz4`` or ``none``.
        overwrite: Replace an existing file (default: refuse).

    Raises:
        BagError: The file exists (and ``overwrite`` is false), cannot be
            created, or an option is invalid.
    """

    def __init__(self, path: str | os.PathLike[str], *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "zstd", overwrite: bool = False) -> None:
        self.path = Path(path)
        if compression not in COMPRESSIONS:
            raise BagError(f"bag {self.path}: compression must be one of {sorted(COMPRESSIONS)}, "
                           f"got {compression!r}")
        if chunk_size < 1:
            raise BagError(f"bag {self.path}: chunk_size must be positive, got {chunk_size!r}")
        if self.path.exists() and not overwrite:
            raise BagError(f"bag {self.path} already exists; not overwriting it")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = _UnbufferedFile(self.path)
        except OSError as exc:
            raise BagError(f"cannot create bag {self.path}: {exc.strerror or exc}") from None
        self._writer = Writer(self._file,  # type: ignore[arg-type]  # duck-typed write/tell/flush stream
                              chunk_size=chunk_size, compression=COMPRESSIONS[compression])
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._custom: dict[str, str] = {}
        self._first = 0
        self._last = 0
        self._count = 0
        self._closed = False
        self._compression = compression

    # -- context manager -------------------------------------------------
    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # -- topics ----------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._count

    def has_topic(self, topic: str) -> bool:
        """True if ``topic`` has a channel in this bag."""
        return topic in self._topics

    def topic_counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {t.name: t.count for t in self._topics.values()}

    def _schema_id(self, type_name: str, definition: MessageDefinition | None) -> int:
        sid = self._schemas.get(type_name)
        if sid is None:
            d = definition or message_definition(type_name)
            sid = self._writer.register_schema(name=type_name, encoding=d.encoding,
                                               data=d.data if d.encoding else b"")
            self._schemas[type_name] = sid
        return sid

    def add_topic(self, topic: str, type_name: str, *, qos_yaml: str = "",
                  topic_type_hash: str | None = None, definition: MessageDefinition | None = None) -> None:
        """Create the channel of ``topic`` (and the schema of its type, once per type).

        Args:
            topic: Topic name, e.g. ``/vehicle_state``.
            type_name: Message type, ``pkg/msg/Type``.
            qos_yaml: ``offered_qos_profiles`` metadata (see :func:`.typesupport.qos_to_yaml`).
            topic_type_hash: RIHS01 hash; default: from the installed type description.
            definition: Schema text; default: looked up like rosbag2 does.

        Raises:
            BagError: The bag is closed, or the topic exists with another type.
        """
        self._check_open()
        try:
            full = normalize_type_name(type_name)
        except ValueError as exc:
            raise BagError(f"bag {self.path}: topic {topic}: {exc}") from None
        old = self._topics.get(topic)
        if old is not None:
            if old.type_name != full:
                raise BagError(f"bag {self.path}: topic {topic} already has type {old.type_name}, not {full}")
            return
        h = type_hash(full) if topic_type_hash is None else topic_type_hash
        sid = self._schema_id(full, definition)
        cid = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=sid,
                                            metadata={"offered_qos_profiles": qos_yaml, "topic_type_hash": h})
        self._topics[topic] = _Topic(topic, full, cid, qos_yaml, h)

    # -- messages and metadata ---------------------------------------------
    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None) -> None:
        """Append one serialized message (CDR bytes, written as given).

        Args:
            topic: A topic added with :meth:`add_topic`.
            data: Serialized message.
            log_time: Log time in ns (here: the message's sim-time stamp).
            publish_time: Publish time in ns (default: ``log_time``).

        Raises:
            BagError: Unknown topic or closed bag.
        """
        self._check_open()
        t = self._topics.get(topic)
        if t is None:
            raise BagError(f"bag {self.path}: topic {topic} was not added")
        log_time = max(0, int(log_time))
        pub = log_time if publish_time is None else max(0, int(publish_time))
        self._writer.add_message(channel_id=t.channel_id, log_time=log_time, data=bytes(data),
                                 publish_time=pub, sequence=t.count)
        t.count += 1
        if self._count == 0:
            self._first = self._last = log_time
        else:
            self._first = min(self._first, log_time)
            self._last = max(self._last, log_time)
        self._count += 1

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record (string keys and values).

        Raises:
            BagError: Closed bag or non-string values.
        """
        self._check_open()
        bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise BagError(f"bag {self.path}: metadata {name!r} key {bad[0]!r}: keys and values must be strings")
        self._writer.add_metadata(name, dict(data))

    def set_custom_data(self, key: str, value: str) -> None:
        """An entry of the rosbag2 metadata's ``custom_data`` map (written at close)."""
        self._custom[str(key)] = str(value)

    def flush(self) -> None:
        """Finish the chunk being filled and write it (smaller chunks: worse compression)."""
        self._check_open()
        self._writer.flush()

    # -- close ---------------------------------------------------------------
    def _rosbag2_metadata(self) -> str:
        topics = []
        for t in self._topics.values():
            qos = yaml.safe_load(t.qos_yaml) if t.qos_yaml else []
            topics.append({"topic_metadata": {"name": t.name, "type": t.type_name, "serialization_format": "cdr",
                                              "offered_qos_profiles": qos or [],
                                              "type_description_hash": t.type_hash},
                           "message_count": t.count})
        duration = self._last - self._first if self._count else 0
        start = self._first if self._count else 0
        info: dict[str, Any] = {
            "version": 9,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self._count,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.path.name],
            "files": [{"path": self.path.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": self._count}],
            "custom_data": dict(self._custom),
            "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
        }
        return yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False)

    def metadata_yaml(self) -> str:
        """The bag's rosbag2 ``metadata.yaml`` content as it stands now."""
        return self._rosbag2_metadata()

    def close(self, *, fsync: bool = True) -> None:
        """Write the summary and footer and close the file (idempotent).

        Raises:
            BagError: The file could not be completed.
        """
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.add_metadata("rosbag2", {"serialized_metadata": self._rosbag2_metadata()})
            self._writer.finish()
            if fsync:
                self._file.fsync()
        except OSError as exc:
            raise BagError(f"cannot complete bag {self.path}: {exc.strerror or exc}") from None
        finally:
            self._file.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self.path} is closed")
