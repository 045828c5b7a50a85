"""Message classes by name, stamps read straight from CDR bytes, QoS profiles as rosbag2 YAML.

* :func:`import_message_type` turns ``pkg/msg/Type`` into the generated
  Python class (``from pkg.msg import Type``), the way ``ros2 bag play``
  looks type support up by name.
* :func:`stamp_reader` builds, for one message class, a function that reads
  the header stamp (or a ``builtin_interfaces/Time`` first field such as
  ``rosgraph_msgs/Clock.clock``; for a sequence of stamped messages such as
  ``visualization_msgs/MarkerArray``, its first element's) and a ``uint32 episode_id`` second field
  directly from the serialized CDR bytes, without deserializing the message:
  the recorder does this for every message it writes.
* :func:`step_reader` reads ``(episode_id, step)`` of the lockstep messages
  (header, ``uint32 episode_id``, ``uint64 step``) the same way, so that the
  recorder notices a missing sample.
* :func:`qos_to_yaml` / :func:`qos_from_yaml` write and read the
  ``offered_qos_profiles`` channel metadata in rosbag2's version 9 format.
"""
from __future__ import annotations

import importlib
import struct
from collections.abc import Callable, Sequence
from typing import Any

import yaml
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from ..errors import BagError
from .definitions import split_type_name

__all__ = [
    "import_message_type",
    "type_name_of",
    "StampReader",
    "stamp_reader",
    "StepReader",
    "step_reader",
    "qos_to_yaml",
    "qos_from_yaml",
    "playback_qos",
    "INFINITE_DURATION",
]

#: (stamp in ns or None, episode id or None) of one serialized message
StampReader = Callable[[bytes], tuple[int | None, int | None]]

#: (episode id, step) of one serialized message, or None
StepReader = Callable[[bytes], tuple[int, int] | None]

#: RMW_DURATION_INFINITE as rosbag2 writes it
INFINITE_DURATION = {"sec": 9223372036, "nsec": 854775807}


def import_message_type(type_name: str) -> type:
    """The Python message class of ``pkg/msg/Type`` (or ``pkg/Type``).

    Raises:
        BagError: The name is malformed or the package or type cannot be imported.
    """
    try:
        pkg, kind, typ = split_type_name(type_name)
    except ValueError as exc:
        raise BagError(str(exc)) from None
    if kind != "msg":
        raise BagError(f"type {type_name!r} is a {kind}, not a message type")
    try:
        module = importlib.import_module(f"{pkg}.msg")
        cls = getattr(module, typ)
    except (ImportError, AttributeError):
        raise BagError(f"message type {type_name!r} is not available here "
                       f"(cannot import {typ} from {pkg}.msg)") from None
    return cls


def type_name_of(cls: type) -> str:
    """``pkg/msg/Type`` of a generated message class."""
    pkg = cls.__module__.split(".")[0]
    return f"{pkg}/msg/{cls.__name__}"


def _align(offset: int, n: int) -> int:
    return (offset + n - 1) // n * n


def _no_stamp(data: bytes) -> tuple[int | None, int | None]:
    return None, None


def stamp_reader(cls: type) -> StampReader:
    """Function reading the stamp and episode id of serialized ``cls`` messages.

    The stamp comes from a first field of type ``std_msgs/Header`` (its
    ``stamp``) or ``builtin_interfaces/Time``; the episode id from a second
    field ``uint32 episode_id`` after a header.  Types without them give None.
    Malformed bytes give ``(None, None)``, never an exception.
    """
    fields = list(cls.get_fields_and_field_types().items())  # type: ignore[attr-defined]
    if not fields:
        return _no_stamp
    first_type = fields[0][1]
    has_header = first_type in ("std_msgs/Header", "std_msgs/msg/Header")
    has_time = first_type in ("builtin_interfaces/Time", "builtin_interfaces/msg/Time")
    if not (has_header or has_time):
        return _sequence_stamp_reader(first_type)
    has_episode = has_header and len(fields) > 1 and fields[1] == ("episode_id", "uint32")

    def read(data: bytes) -> tuple[int | None, int | None]:
        try:
            endian = "<" if data[1] & 1 else ">"
            sec, nsec = struct.unpack_from(endian + "iI", data, 4)
            stamp = sec * 1_000_000_000 + nsec
            episode = None
            if has_episode:
                (n,) = struct.unpack_from(endian + "I", data, 12)
                (episode,) = struct.unpack_from(endian + "I", data, 4 + _align(12 + n, 4))
            return stamp, episode
        except (struct.error, IndexError):
            return None, None

    return read


def _sequence_stamp_reader(first_type: str) -> StampReader:
    """A first field ``sequence<pkg/Type>`` whose type starts with a header (``MarkerArray``, ``TFMessage``):
    the stamp of its first element (None when empty), no episode id."""
    if not (first_type.startswith("sequence<") and first_type.endswith(">")):
        return _no_stamp
    try:
        element = import_message_type(first_type[len("sequence<"):-1])
    except BagError:
        return _no_stamp
    inner = list(element.get_fields_and_field_types().values())  # type: ignore[attr-defined]
    if not inner or inner[0] not in ("std_msgs/Header", "std_msgs/msg/Header"):
        return _no_stamp

    def read(data: bytes) -> tuple[int | None, int | None]:
        try:
            endian = "<" if data[1] & 1 else ">"
            (count,) = struct.unpack_from(endian + "I", data, 4)
            if count == 0:
                return None, None
            sec, nsec = struct.unpack_from(endian + "iI", data, 8)  # the first element's header stamp
            return sec * 1_000_000_000 + nsec, None
        except (struct.error, IndexError):
            return None, None

    return read


def step_reader(cls: type) -> StepReader | None:
    """Function reading ``(episode_id, step)`` of serialized ``cls`` messages, or None for other types.

    Applies to types whose first three fields are ``std_msgs/Header header``,
    ``uint32 episode_id``, ``uint64 step`` (``/road_input``, ``/vehicle_state``,
    ``/actuator_command``).  CDR (XCDR1, as rmw_fastrtps writes it) aligns
    each primitive to its size, counted from the end of the 4-byte
    encapsulation header.  Malformed bytes give None.
    """
    fields = list(cls.get_fields_and_field_types().items())  # type: ignore[attr-defined]
    if len(fields) < 3 or fields[0][1] not in ("std_msgs/Header", "std_msgs/msg/Header") \
            or fields[1] != ("episode_id", "uint32") or fields[2] != ("step", "uint64"):
        return None

    def read(data: bytes) -> tuple[int, int] | None:
        try:
            endian = "<" if data[1] & 1 else ">"
            (n,) = struct.unpack_from(endian + "I", data, 12)  # frame_id length (with its NUL)
            at = _align(12 + n, 4)
            (episode,) = struct.unpack_from(endian + "I", data, 4 + at)
            (step,) = struct.unpack_from(endian + "Q", data, 4 + _align(at + 4, 8))
            return episode, step
        except (struct.error, IndexError):
            return None

    return read


def _duration_dict(d: Duration) -> dict[str, int]:
    ns = d.nanoseconds
    if ns <= 0:
        return {"sec": 0, "nsec": 0}
    if ns >= 9223372036854775807:
        return dict(INFINITE_DURATION)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _policy_name(value: Any) -> str:
    name = getattr(value, "name", str(value)).lower()
    return "unknown" if name == "unknown" else name


def _qos_dict(q: QoSProfile) -> dict[str, Any]:
    return {
        "history": _policy_name(q.history),
        "depth": int(q.depth),
        "reliability": _policy_name(q.reliability),
        "durability": _policy_name(q.durability),
        "deadline": _duration_dict(q.deadline),
        "lifespan": _duration_dict(q.lifespan),
        "liveliness": _policy_name(q.liveliness),
        "liveliness_lease_duration": _duration_dict(q.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions),
    }


def qos_to_yaml(profiles: Sequence[QoSProfile]) -> str:
    """rosbag2 (version 9) YAML of a list of offered QoS profiles."""
    if not profiles:
        return ""
    return yaml.safe_dump([_qos_dict(q) for q in profiles], sort_keys=False, default_flow_style=False)


def _enum(enum: Any, value: Any, default: Any) -> Any:
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            return enum(value)
        except ValueError:
            return default
    try:
        return enum[str(value).upper()]
    except KeyError:
        return default


def _duration(d: Any) -> Duration:
    if not isinstance(d, dict):
        return Duration()
    sec, nsec = int(d.get("sec", 0)), int(d.get("nsec", 0))
    if (sec, nsec) in ((9223372036, 854775807), (2147483647, 4294967295), (2147483647, 2147483647)):
        return Duration(nanoseconds=0)  # infinite: rclpy's default (0 means "not set")
    return Duration(seconds=sec, nanoseconds=nsec)


def qos_from_yaml(text: str) -> list[QoSProfile]:
    """Offered QoS profiles from rosbag2 YAML (version 9 names or older integers); [] if unreadable."""
    try:
        items = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    out: list[QoSProfile] = []
    for item in items if isinstance(items, list) else []:
        if not isinstance(item, dict):
            continue
        history = _enum(HistoryPolicy, item.get("history"), HistoryPolicy.KEEP_LAST)
        if history in (HistoryPolicy.UNKNOWN, HistoryPolicy.SYSTEM_DEFAULT):
            history = HistoryPolicy.KEEP_LAST
        out.append(QoSProfile(
            history=history,
            depth=max(1, int(item.get("depth") or 10)),
            reliability=_enum(ReliabilityPolicy, item.get("reliability"), ReliabilityPolicy.RELIABLE),
            durability=_enum(DurabilityPolicy, item.get("durability"), DurabilityPolicy.VOLATILE),
            deadline=_duration(item.get("deadline")),
            lifespan=_duration(item.get("lifespan")),
            liveliness=_enum(LivelinessPolicy, item.get("liveliness"), LivelinessPolicy.SYSTEM_DEFAULT),
            liveliness_lease_duration=_duration(item.get("liveliness_lease_duration")),
        ))
    return out


def playback_qos(offered: Sequence[QoSProfile], *, min_depth: int = 1000) -> QoSProfile:
    """Publisher QoS for replaying a topic, adapted from the recorded offers like ``ros2 bag play``.

    Reliability and durability are those of the recorded publishers when they
    all agree (best effort / volatile otherwise); history is keep-last with a
    depth of at least ``min_depth`` so that a 1 kHz replay never overwrites
    samples a reliable subscriber has not yet acknowledged.
    """
    rel = {q.reliability for q in offered}
    dur = {q.durability for q in offered}
    reliability = rel.pop() if len(rel) == 1 else (
        ReliabilityPolicy.BEST_EFFORT if rel else ReliabilityPolicy.RELIABLE)
    durability = dur.pop() if len(dur) == 1 else DurabilityPolicy.VOLATILE
    if reliability not in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT):
        reliability = ReliabilityPolicy.RELIABLE
    if durability not in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL):
        durability = DurabilityPolicy.VOLATILE
    depth = max([min_depth] + [q.depth for q in offered if q.history == HistoryPolicy.KEEP_LAST])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)
