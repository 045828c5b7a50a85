"""The lockstep messages as their CDR bytes: written and read without building a Python message.

rclpy converts a message to its C struct and serialises it on every publish (~20 us for a
``VehicleState`` here), and builds a new Python message on every take (~50 us): together about a
third of a lockstep round trip (``bench/bench_step_budget.py``).  A publisher also takes the
serialised bytes, and a subscription created with ``raw=True`` hands them over as they came.  So
the plant, the controller and iso_metrics exchange ``/vehicle_state`` and ``/actuator_command`` as
bytes laid out here; what goes on the wire is the same message (``ros2 topic echo``, the recorder,
car_view and any other reader see no difference).

:class:`Layout` derives the layout of a fixed-size message from the type's own field list
(``get_fields_and_field_types``, i.e. the ``.msg`` definition): rmw's CDR (XCDR1, little endian,
encapsulation ``00 01 00 00``), every field aligned to its size from the start of the data, the
header's ``frame_id`` of a given length.  Padding is written as zeros (rmw leaves it unspecified).
Bytes in another layout (a big-endian writer, another ``frame_id``, a hand-published command) are
read through rclpy's ``deserialize_message`` instead, into the same record.  A test compares both
directions with rclpy's own serialisation.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from susp_interfaces.msg import ActuatorCommand, RoadInput, VehicleState

from ..core.model import OUT
from ..topics import CAR_FRAME, ROAD_FRAME
from .convert import STATE_OUTPUT_FIELDS

__all__ = ["Layout", "StateWriter", "CommandWriter", "command", "road_sample", "STATE", "COMMAND", "ROAD"]


#: CDR little-endian encapsulation header
_ENCAP = b"\x00\x01\x00\x00"

#: numpy formats of the IDL primitive types a fixed-size message may hold
_PRIMITIVES = {"boolean": "?", "octet": "u1", "uint8": "u1", "int8": "i1", "char": "u1", "uint16": "<u2",
               "int16": "<i2", "uint32": "<u4", "int32": "<i4", "uint64": "<u8", "int64": "<i8", "float": "<f4",
               "double": "<f8"}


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

    def read(self, data: bytes) -> Any:
        """The record (numpy structured scalar) of the serialised message ``data``; fields by name."""
        if len(data) == self.size and data[:2] == _ENCAP[:2] and data[12:12 + len(self._prefix)] == self._prefix:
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
        self._rec = np.ndarray((), STATE.dtype, buffer=self._buf)
        run = [f for f, _, _ in STATE_OUTPUT_FIELDS] + ["element_force", "x"]
        start = pos = STATE.offset(run[0])
        for f in run:
            if STATE.offset(f) != pos or STATE.dtype[f].base != np.dtype("<f8"):
                raise TypeError("VehicleState's outputs, element_force and x are not one run of doubles")
            pos += STATE.dtype[f].itemsize
        self._doubles = np.ndarray((STATE.size - start) // 8, "<f8", buffer=self._buf, offset=start)
        self._yidx = np.concatenate([np.arange(OUT[first], OUT[first] + n) for _, first, n in STATE_OUTPUT_FIELDS])
        self._ny = len(self._yidx)

    def __call__(self, episode_id: int, step: int, t: float, y: np.ndarray, x: np.ndarray,
                 element_force: np.ndarray | None = None) -> bytes:
        """The state of step ``step`` at sim time ``t`` [s]: outputs ``y``, state ``x``, elements' forces (N)."""
        ns = int(round(t * 1e9))
        r = self._rec
        r["sec"], r["nanosec"], r["episode_id"], r["step"] = ns // 1_000_000_000, ns % 1_000_000_000, episode_id, step
        d, ny = self._doubles, self._ny
        np.take(y, self._yidx, out=d[:ny])
        d[ny:ny + 4] = 0.0 if element_force is None else element_force
        d[ny + 4:] = x
        return bytes(self._buf)


class CommandWriter:
    """The controller's ``ActuatorCommand`` bytes answering one state (its stamp, episode and step)."""

    def __init__(self) -> None:
        self._buf = bytearray(COMMAND.template)
        self._rec = np.ndarray((), COMMAND.dtype, buffer=self._buf)

    def __call__(self, state: Any, force: np.ndarray, saturated: bool) -> bytes:
        r = self._rec
        r["sec"], r["nanosec"], r["episode_id"], r["step"] = state["sec"], state["nanosec"], state["episode_id"], \
            state["step"]
        r["force"], r["saturated"] = force, saturated
        return bytes(self._buf)


def command(data: bytes) -> tuple[int, int, np.ndarray]:
    """The plant's view of an ``ActuatorCommand``'s bytes: episode id, step answered, forces (4,) (N)."""
    c = COMMAND.read(data)
    return int(c["episode_id"]), int(c["step"]), np.array(c["force"], dtype=float)


def road_sample(data: bytes) -> tuple[int, int, np.ndarray]:
    """The plant's view of a ``RoadInput``'s bytes: episode id, step, elevations (4,) (m)."""
    r = ROAD.read(data)
    return int(r["episode_id"]), int(r["step"]), np.array(r["elevation"], dtype=float)
