"""The trial record stored in a bag: design, metrics and objective of one episode.

The recorder writes it as MCAP metadata named ``susp_trial`` when the
episode's ``EpisodeResult`` arrives (the result message itself is recorded
on ``/episode_result`` as well).  MCAP metadata maps strings to strings; the
values are JSON:

``format``      ``"susp_trial/1"``
``episode_id``  integer
``mode``        ``"passive"`` / ``"active"`` (plain string)
``success``     bool;  ``message``: why it failed (plain string)
``duration``    simulated seconds;  ``steps``: plant steps
``design``      ``{"kp": .., "cp": .., "kf": .., "cf": .., "kr": .., "cr": ..}``
``metrics``     every metric of the result under the ``susp eval --json`` keys
``objective``   penalised objective;  ``feasible``: bool
``car``         the nonlinear car's elements the episode simulated, the result's ``car`` (a
                ``susp_interfaces/msg/CarOptions`` as a mapping, a curve with its points; every
                element off: the linear car); absent in bags recorded before results carried it
``params``      optional: flat ``vehicle.* road.* lqr.*`` parameters of the episode
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["TRIAL_FORMAT", "message_to_dict", "trial_from_result"]

TRIAL_FORMAT = "susp_trial/1"
_NOT_METRICS = ("header", "episode_id", "success", "message", "duration", "steps", "car")


def _value(v: Any) -> Any:
    if hasattr(v, "get_fields_and_field_types"):
        return message_to_dict(v)
    if isinstance(v, bool | int | str) or v is None:
        return v
    if isinstance(v, float):
        return v
    if isinstance(v, bytes):
        return list(v)
    try:
        return [_value(x) for x in v]
    except TypeError:
        return float(v) if hasattr(v, "__float__") else str(v)


def message_to_dict(msg: Any) -> dict[str, Any]:
    """Plain dict (JSON-ready) of a ROS message, recursively."""
    out: dict[str, Any] = {}
    for name in msg.get_fields_and_field_types():
        v = _value(getattr(msg, name))
        if hasattr(v, "item"):  # numpy scalar
            v = v.item()
        out[name] = v
    return out


def _json(v: Any) -> str:
    return json.dumps(v, allow_nan=True)


def _stamp(d: Mapping[str, Any]) -> float:
    s = d.get("header", {}).get("stamp", {})
    return float(s.get("sec", 0)) + float(s.get("nanosec", 0)) * 1e-9


def trial_from_result(result: Any, params: Mapping[str, Any] | None = None) -> dict[str, str]:
    """The ``susp_trial`` metadata of an ``EpisodeResult`` message.

    Args:
        result: ``susp_interfaces/msg/EpisodeResult``.
        params: Optional flat episode parameters stored as ``params``.
    """
    d = message_to_dict(result)
    metrics = {k: v for k, v in d.items() if k not in _NOT_METRICS}
    metrics["error"] = None if d.get("success", True) else (d.get("message") or "episode failed")
    objective = d.get("objective", math.nan)
    rec = {
        "format": TRIAL_FORMAT,
        "episode_id": _json(int(d.get("episode_id", 0))),
        "mode": str(d.get("mode", "")),
        "success": _json(bool(d.get("success", True))),
        "message": str(d.get("message", "")),
        "duration": _json(float(d.get("duration", 0.0))),
        "steps": _json(int(d.get("steps", 0))),
        "stamp": _json(_stamp(d)),
        "design": _json(d.get("design", {})),
        "metrics": _json(metrics),
        "objective": _json(objective),
        "feasible": _json(bool(d.get("feasible", False))),
    }
    if isinstance(d.get("car"), dict):
        rec["car"] = _json(d["car"])
    if params:
        rec["params"] = _json(dict(params))
    return rec
