"""The lockstep messages as their CDR bytes: written and read without building a Python message.

rclpy converts a message to its C struct and serialises it on every publish (~20 us for a
``VehicleState`` here), and builds a new Python message on every take (~50 us): together about a
third of a lockstep round trip (``bench/bench_step_budget.py``).  A publisher also takes the
serialised bytes, and a subscription created with ``raw=True`` hands them over as they came.  So
the plant, the controller and iso_metrics exchange ``/vehicle_state`` and ``/actuator_command``, and the
road node publishes ``/road_input``, as bytes laid out here; what goes on the wire is the same message
(``ros2 topic echo``, the recorder, car_view and any other reader see no difference).

:class:`Layout` derives the layout of a fixed-size message from the type's own field list
(``get_fields_and_field_types``, i.e. the ``.msg`` definition): rmw's CDR (XCDR1, little endian,
encapsulation ``00 01 00 00``), every field aligned to its size from the start of the data, the
header's ``frame_id`` of a given length.  Padding is written as zeros (rmw leaves it unspecified).
Bytes in another layout (a big-endian writer, another ``frame_id``, a hand-published command) are
read through rclpy's ``deserialize_message`` instead, into the same record.  A test compares both
directions with rclpy's own serialisation.
"""
from __future__ import annotations

import struct
from typing import Any

import numpy as np
from susp_interfaces.msg import ActuatorCommand, RoadInput, VehicleState

from ..core.model import OUT
from ..topics import CAR_FRAME, ROAD_FRAME
from .convert import STATE_OUTPUT_FIELDS, stamp_parts

__all__ = ["Layout", "StateWriter", "CommandWriter", "RoadWriter", "command", "control_view", "road_sample", "STATE",
           "COMMAND", "ROAD"]


#: CDR little-endian encapsulation header
_ENCAP = b"\x00\x01\x00\x00"

#: numpy formats of the IDL primitive types a fixed-size message may hold
_PRIMITIVES = {"boolean": "?", "octet": "u1", "uint8": "u1", "int8": "i1", "char": "u1", "uint16": "<u2",
               "int16": "<i2", "uint32": "<u4", "int32": "<i4", "uint64": "<u8", "int64": "<i8", "float": "<f4",
               "double": "<f8"}

#: ``struct`` codes of those numpy formats, by (kind, size)
_STRUCT = {("b", 1): "?", ("u", 1): "B", ("i", 1): "b", ("u", 2): "H", ("i", 2): "h", ("u", 4): "I", ("i", 4): "i",
           ("u", 8): "Q", ("i", 8): "q", ("f", 4): "f", ("f", 8): "d"}


class Layout:
    """The CDR layout of ``msg_type`` (a ``std_msgs/Header`` first, then fixed-size fields) with ``frame_id``.

    ``dtype`` is a numpy structured type over the whole serialised message: ``sec``, ``nanosec`` (the
    header's stamp) and every field after the header by its name.  :meth:`read` gives a record of it.
    """

    def __init__(self, msg_type: Any, frame_id: str = CAR_FRAME) -> None:
        fields = msg_type.get_fields_and_field_types()
        if next(iter(fields.items()), None) != ("header", "std_msgs/Header"):
            raise TypeError(f"{msg_type.__name__} does not start with a std_msgs/Header")
        self.msg_type = msg_type
        self.frame_id = frame_id
        frame = frame_id.encode() + b"\0"
        names, offsets = ["sec", "nanosec", "frame_len"], [4, 8, 12]
        formats: list[Any] = ["<i4", "<u4", "<u4"]
        pos = 12 + len(frame)  # from the start of the data (after the encapsulation)
        self.fields: list[str] = []
        for name, typ in list(fields.items())[1:]:
            base, _, count = typ.partition("[")
            if base not in _PRIMITIVES or (count and not count.rstrip("]").isdigit()):
                raise TypeError(f"{msg_type.__name__}.{name} ({typ}) is not a fixed-size primitive field")
            n = int(count.rstrip("]")) if count else 1
            fmt = np.dtype(_PRIMITIVES[base])
            pos = -(-pos // fmt.itemsize) * fmt.itemsize
            names.append(name)
            formats.append(fmt if not count else np.dtype((fmt, (n,))))
            offsets.append(4 + pos)
            self.fields.append(name)
            pos += fmt.itemsize * n
        self.size = 4 + pos
        self._padded = -(-self.size // 4) * 4  # as taken from another process
        self.dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": self.size})
        template = bytearray(self.size)
        template[:4] = _ENCAP
        template[12:16] = len(frame).to_bytes(4, "little")
        template[16:16 + len(frame)] = frame
        self.template = bytes(template)
        self._prefix = self.template[12:16 + len(frame)]  # the frame id's length and bytes

    def offset(self, name: str) -> int:
        """Byte offset of field ``name`` in the serialised message."""
        fields = self.dtype.fields
        assert fields is not None
        return int(fields[name][1])

    def fits(self, data: bytes) -> bool:
        """True if ``data`` is in this layout (little endian, this ``frame_id``); others need :meth:`read`.

        A message from another process comes padded to a multiple of 4 bytes (Fast DDS pads the
        serialised payload; rclpy's own ``serialize_message`` does not): an ``ActuatorCommand``, which
        ends with a bool, is 77 bytes written and 80 taken.  Both fit.
        """
        return (len(data) == self.size or len(data) == self._padded) and data[:2] == _ENCAP[:2] \
            and data[12:12 + len(self._prefix)] == self._prefix

    def packing(self, *names: str) -> tuple[struct.Struct, int]:
        """A ``struct`` of the fields ``names`` (in the layout's order; the padding between them skipped) and the
        byte offset of the first: ``unpack_from(data, offset)`` gives their values in order, an array field's
        one by one, and ``pack_into`` writes them.  The per-step readers and writers use it (no numpy call)."""
        fields = self.dtype.fields
        assert fields is not None
        offsets = [int(fields[n][1]) for n in names]
        if offsets != sorted(offsets):
            raise ValueError(f"fields {names} are not in the layout's order")
        fmt, pos = "<", offsets[0]
        for name, off in zip(names, offsets, strict=True):
            dt = fields[name][0]
            fmt += "x" * (off - pos) + f"{dt.shape[0] if dt.shape else ''}{_STRUCT[dt.base.kind, dt.base.itemsize]}"
            pos = off + dt.itemsize
        return struct.Struct(fmt), offsets[0]

    def read(self, data: bytes) -> Any:
        """The record (numpy structured scalar) of the serialised message ``data``; fields by name."""
        if self.fits(data):
            return np.frombuffer(data, self.dtype, 1)[0]
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(data, self.msg_type)
        rec = np.zeros((), self.dtype)
        rec["sec"], rec["nanosec"] = msg.header.stamp.sec, msg.header.stamp.nanosec
        for name in self.fields:
            rec[name] = getattr(msg, name)
        return rec[()]


#: the layouts of the graph's lockstep messages
STATE = Layout(VehicleState)
COMMAND = Layout(ActuatorCommand)
ROAD = Layout(RoadInput, ROAD_FRAME)


class StateWriter:
    """The plant's ``VehicleState`` bytes of one state: :func:`~.convert.fill_state`'s fields, into one buffer."""

    def __init__(self) -> None:
        self._buf = bytearray(STATE.template)
        run = [f for f, _, _ in STATE_OUTPUT_FIELDS] + ["element_force", "x"]
        start = pos = STATE.offset(run[0])
        for f in run:
            if STATE.offset(f) != pos or STATE.dtype[f].base != np.dtype("<f8"):
                raise TypeError("VehicleState's outputs, element_force and x are not one run of doubles")
            pos += STATE.dtype[f].itemsize
        self._doubles = np.ndarray((STATE.size - start) // 8, "<f8", buffer=self._buf, offset=start)
        self._yidx = np.concatenate([np.arange(OUT[first], OUT[first] + n) for _, first, n in STATE_OUTPUT_FIELDS])
        self._ny = len(self._yidx)
        self._stamp = STATE.packing("sec", "nanosec")
        self._ids = STATE.packing("episode_id", "step")

    def __call__(self, episode_id: int, step: int, t: float, y: np.ndarray, x: np.ndarray,
                 element_force: np.ndarray | None = None) -> bytes:
        """The state of step ``step`` at sim time ``t`` [s]: outputs ``y``, state ``x``, elements' forces (N)."""
        (stamp, at), (ids, at_ids) = self._stamp, self._ids
        stamp.pack_into(self._buf, at, *stamp_parts(t))
        ids.pack_into(self._buf, at_ids, episode_id, step)
        d, ny = self._doubles, self._ny
        np.take(y, self._yidx, out=d[:ny])
        d[ny:ny + 4] = 0.0 if element_force is None else element_force
        d[ny + 4:] = x
        return bytes(self._buf)


class CommandWriter:
    """The controller's ``ActuatorCommand`` bytes answering one state (its stamp, episode and step)."""

    def __init__(self) -> None:
        self._buf = bytearray(COMMAND.template)
        self._stamp = COMMAND.packing("sec", "nanosec")
        self._rest = COMMAND.packing("episode_id", "step", "force", "saturated")

    def __call__(self, state: Any, force: np.ndarray, saturated: bool) -> bytes:
        """The command answering ``state`` (a record of :data:`STATE`, or any mapping of its header fields)."""
        return self.answer((state["sec"], state["nanosec"], state["episode_id"], state["step"]), force, saturated)

    def answer(self, head: tuple[int, int, int, int], force: np.ndarray, saturated: bool) -> bytes:
        """The command of forces ``force`` (4,) (N) answering the state whose ``head`` is (sec, nanosec,
        episode_id, step), as :func:`control_view` gives it."""
        (stamp, at), (rest, at_rest) = self._stamp, self._rest
        stamp.pack_into(self._buf, at, int(head[0]), int(head[1]))
        rest.pack_into(self._buf, at_rest, int(head[2]), int(head[3]), *np.asarray(force, dtype=float).tolist(),
                       bool(saturated))
        return bytes(self._buf)


class RoadWriter:
    """The road node's ``RoadInput`` bytes of one sample."""

    def __init__(self) -> None:
        self._buf = bytearray(ROAD.template)
        self._stamp = ROAD.packing("sec", "nanosec")
        self._rest = ROAD.packing("episode_id", "step", "elevation", "rate")

    def __call__(self, episode_id: int, step: int, t: float, elevation: np.ndarray, rate: np.ndarray) -> bytes:
        """Sample ``step`` at sim time ``t`` [s]: elevations (4,) (m) and their rates (4,) (m/s)."""
        (stamp, at), (rest, at_rest) = self._stamp, self._rest
        stamp.pack_into(self._buf, at, *stamp_parts(t))
        rest.pack_into(self._buf, at_rest, episode_id, step, *np.asarray(elevation, dtype=float).tolist(),
                       *np.asarray(rate, dtype=float).tolist())
        return bytes(self._buf)


_COMMAND_IN = COMMAND.packing("episode_id", "step", "force")
_ROAD_IN = ROAD.packing("episode_id", "step", "elevation")
_STATE_HEAD = STATE.packing("sec", "nanosec"), STATE.packing("episode_id", "step")
_STATE_X, _STATE_F = STATE.offset("x"), STATE.offset("actuator_force")


def command(data: bytes) -> tuple[int, int, np.ndarray]:
    """The plant's view of an ``ActuatorCommand``'s bytes: episode id, step answered, forces (4,) (N)."""
    if COMMAND.fits(data):
        v = _COMMAND_IN[0].unpack_from(data, _COMMAND_IN[1])
        return v[0], v[1], np.array(v[2:])
    c = COMMAND.read(data)
    return int(c["episode_id"]), int(c["step"]), np.array(c["force"], dtype=float)


def road_sample(data: bytes) -> tuple[int, int, np.ndarray]:
    """The plant's view of a ``RoadInput``'s bytes: episode id, step, elevations (4,) (m)."""
    if ROAD.fits(data):
        v = _ROAD_IN[0].unpack_from(data, _ROAD_IN[1])
        return v[0], v[1], np.array(v[2:])
    r = ROAD.read(data)
    return int(r["episode_id"]), int(r["step"]), np.array(r["elevation"], dtype=float)


def control_view(data: bytes) -> tuple[tuple[int, int, int, int], np.ndarray, np.ndarray]:
    """The controller's view of a ``VehicleState``'s bytes: its head (sec, nanosec, episode_id, step), the
    state x (16,) and the actuator force (4,) (N) that acted over the step (read-only arrays)."""
    if STATE.fits(data):
        (stamp, at), (ids, at_ids) = _STATE_HEAD
        return (*stamp.unpack_from(data, at), *ids.unpack_from(data, at_ids)), \
            np.frombuffer(data, "<f8", 16, _STATE_X), np.frombuffer(data, "<f8", 4, _STATE_F)
    r = STATE.read(data)
    return (int(r["sec"]), int(r["nanosec"]), int(r["episode_id"]), int(r["step"])), \
        np.array(r["x"], dtype=float), np.array(r["actuator_force"], dtype=float)
