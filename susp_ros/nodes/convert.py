"""Conversions between susp_interfaces messages and core arrays / result dicts."""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from susp_interfaces.msg import CarOptions as CarOptionsMsg
from susp_interfaces.msg import Curve as CurveMsg
from susp_interfaces.msg import Design as DesignMsg
from susp_interfaces.msg import EpisodeResult, VehicleState
from susp_interfaces.msg import Vehicle as VehicleMsg

from ..core.evaluate import CONTACT_RESULT_KEYS
from ..core.metrics import CORNER_KEYS, G_COUNT, METRIC_KEYS
from ..core.model import OUT
from ..core.nonlinear import CarOptions, car_options_from_record
from ..core.params import DESIGN_NAMES, Design, Vehicle, out_of_bounds
from ..topics import CAR_FRAME

__all__ = ["design_to_msg", "design_from_msg", "vehicle_to_msg", "vehicle_from_msg", "options_to_msg",
           "options_from_msg", "result_to_msg", "result_from_msg", "stamp", "stamp_to_sec", "fill_state",
           "state_msg", "failed_result", "progress_to_msg", "STATE_OUTPUT_FIELDS"]


def stamp_parts(t: float) -> tuple[int, int]:
    """(sec, nanosec) of a sim time in seconds, rounded to the nanosecond: the one rule of every stamp."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def stamp(t: float) -> Time:
    """builtin_interfaces/Time of a sim time in seconds (rounded to the nanosecond)."""
    sec, nanosec = stamp_parts(t)
    return Time(sec=sec, nanosec=nanosec)


def stamp_to_sec(s: Time) -> float:
    return s.sec + s.nanosec * 1e-9


def design_to_msg(d: Design) -> DesignMsg:
    return DesignMsg(**d.as_dict())


def design_from_msg(m: DesignMsg) -> Design:
    return Design(**{n: getattr(m, n) for n in DESIGN_NAMES})


def vehicle_to_msg(v: Vehicle) -> VehicleMsg:
    return VehicleMsg(**{f.name: float(getattr(v, f.name)) for f in dataclasses.fields(Vehicle)})


def vehicle_from_msg(m: VehicleMsg) -> Vehicle:
    """The vehicle of a reset request (raises ConfigError naming a bad value)."""
    return Vehicle(**{f.name: float(getattr(m, f.name)) for f in dataclasses.fields(Vehicle)})


def options_to_msg(o: CarOptions) -> CarOptionsMsg:
    """The nonlinear car's elements as a message (a curve with its points: every node computes with exactly these)."""
    m = CarOptionsMsg()
    for f in dataclasses.fields(CarOptions):
        v = getattr(o, f.name)
        if f.name.endswith(("_curve_front", "_curve_rear")):
            setattr(m, f.name, CurveMsg() if v is None else CurveMsg(source=v.source, x=list(v.x), y=list(v.y)))
        else:
            setattr(m, f.name, bool(v) if f.name == "tyre_liftoff" else float(v))
    return m


def options_from_msg(m: CarOptionsMsg) -> CarOptions:
    """The elements of a reset request (raises ParameterError or ConfigError naming a bad value)."""
    return car_options_from_record({f.name: getattr(m, f.name) for f in dataclasses.fields(CarOptions)})


def result_to_msg(r: Mapping[str, Any], episode_id: int, t_end: float, duration: float, steps: int) -> EpisodeResult:
    """EpisodeResult from a result dict (``BatchResult.one`` keys)."""
    m = EpisodeResult()
    m.header.stamp = stamp(t_end)
    m.header.frame_id = CAR_FRAME
    m.episode_id = int(episode_id)
    m.success = r.get("error") is None
    m.message = r.get("error") or ""
    m.mode = r["mode"]
    m.duration = float(duration)
    m.steps = int(steps)
    m.design = DesignMsg(**{n: float(r["design"][n]) for n in DESIGN_NAMES})
    for k in METRIC_KEYS:
        v = float(r[k])
        setattr(m, k, v)
    for k in CORNER_KEYS:
        setattr(m, k, [float(v) for v in r[k]])
    m.g = [float(v) for v in r["g"]]
    m.objective = float(r["objective"])
    m.feasible = bool(r["feasible"])
    if "validity" in r:  # a simulated episode's contact and validity
        for k in CONTACT_RESULT_KEYS:
            vals = [math.nan if v is None else float(v) for v in r[k]]
            setattr(m, k, [int(v) for v in vals] if k == "liftoffs" else vals)
        m.travel_beyond_stops = [float(v) for v in r["travel_beyond_stops"]]
        m.validity = [str(line) for line in r["validity"]]
    return m


def result_from_msg(m: EpisodeResult) -> dict[str, Any]:
    """Result dict with the ``susp eval --json`` keys from an EpisodeResult."""
    r: dict[str, Any] = {k: float(getattr(m, k)) for k in METRIC_KEYS}
    for k in CORNER_KEYS:
        r[k] = [float(v) for v in getattr(m, k)]
    r["g"] = [float(v) for v in m.g]
    r["objective"] = float(m.objective)
    r["feasible"] = bool(m.feasible)
    for k in CONTACT_RESULT_KEYS:
        r[k] = [None if math.isnan(float(v)) else float(v) for v in getattr(m, k)]
    r["travel_beyond_stops"] = [float(v) for v in m.travel_beyond_stops]
    r["validity"] = [str(line) for line in m.validity]
    r["design"] = {n: float(getattr(m.design, n)) for n in DESIGN_NAMES}
    r["out_of_bounds"] = out_of_bounds(np.array([r["design"][n] for n in DESIGN_NAMES]))[0]  # as BatchResult.one
    r["mode"] = m.mode
    r["error"] = None if m.success else (m.message or "episode failed")
    r["episode_id"] = int(m.episode_id)
    return r


def failed_result(reason: str, mode: str, design: Design, episode_id: int, t_end: float, duration: float,
                  steps: int) -> EpisodeResult:
    """An EpisodeResult that says why the episode failed (objective large, infeasible)."""
    from ..core.metrics import FAILED_OBJECTIVE

    m = EpisodeResult()
    m.header.stamp = stamp(t_end)
    m.episode_id = int(episode_id)
    m.success = False
    m.message = reason
    m.mode = mode
    m.duration = float(duration)
    m.steps = int(steps)
    m.design = design_to_msg(design)
    m.g = [math.nan] * G_COUNT
    m.first_liftoff_t = [math.nan] * 4  # not simulated: no lift-off known
    m.objective = FAILED_OBJECTIVE
    m.feasible = False
    return m


def state_msg(episode_id: int, step: int, t: float, y: np.ndarray, x: np.ndarray,
              element_force: np.ndarray | None = None, msg: VehicleState | None = None) -> VehicleState:
    """The VehicleState of step ``step`` at sim time ``t`` [s] (frame ``CAR_FRAME``), filled by :func:`fill_state`:
    ``msg`` refilled (every field: a publisher that serialises it at once can reuse one), or a new one."""
    msg = VehicleState() if msg is None else msg
    msg.episode_id, msg.step = episode_id, step
    msg.header.stamp, msg.header.frame_id = stamp(t), CAR_FRAME
    return fill_state(msg, y, x, np.zeros(4) if element_force is None else element_force)


#: the VehicleState fields filled from the output vector ``y``: (field, its first output in
#: :data:`~susp_ros.core.model.OUT`, how many consecutive outputs), in the message's order
STATE_OUTPUT_FIELDS: tuple[tuple[str, str, int], ...] = (
    ("seat_displacement", "seat_disp", 1), ("seat_velocity", "seat_vel", 1), ("seat_acceleration", "seat_acc", 1),
    ("seat_jerk", "seat_jerk", 1), ("body_displacement", "body_disp", 1), ("body_velocity", "body_vel", 1),
    ("body_acceleration", "body_acc", 1), ("body_jerk", "body_jerk", 1), ("roll", "roll", 1),
    ("roll_rate", "roll_rate", 1), ("roll_acceleration", "roll_acc", 1), ("pitch", "pitch", 1),
    ("pitch_rate", "pitch_rate", 1), ("pitch_acceleration", "pitch_acc", 1),
    ("wheel_displacement", "wheel_disp_1", 4), ("wheel_velocity", "wheel_vel_1", 4),
    ("suspension_travel", "travel_1", 4), ("tyre_deflection", "tyre_defl_1", 4), ("road_elevation", "road_1", 4),
    ("actuator_force", "force_1", 4))


def fill_state(msg: VehicleState, y: np.ndarray, x: np.ndarray,
               element_force: np.ndarray | None = None) -> VehicleState:
    """Fill a VehicleState from the output vector ``y`` (model.OUTPUT_NAMES order, the fields of
    :data:`STATE_OUTPUT_FIELDS`), state ``x`` and the suspension elements' forces (4,) (N; default zero:
    the linear car)."""
    for field, first, n in STATE_OUTPUT_FIELDS:
        i = OUT[first]
        setattr(msg, field, float(y[i]) if n == 1 else y[i:i + n].tolist())
    msg.x = x.tolist()
    if element_force is not None:
        msg.element_force = [float(v) for v in element_force]
    return msg


def progress_to_msg(info: Any, mode: str, design: np.ndarray, t: Time) -> Any:
    """OptimizerProgress of an optimiser's :class:`~susp_ros.optim.ProgressInfo` (best ``design``, stamp ``t``)."""
    from susp_interfaces.msg import OptimizerProgress

    m = OptimizerProgress(method=info.method, mode=mode, iteration=int(info.iteration),
                          evaluations=int(info.evaluations), budget=int(info.budget),
                          best_objective=float(info.best_objective), feasible_fraction=float(info.feasible_fraction),
                          evaluations_per_second=float(info.evaluations_per_second))
    m.header.stamp = t
    m.best_design = DesignMsg(**{n: float(v) for n, v in zip(DESIGN_NAMES, design, strict=True)})
    return m
