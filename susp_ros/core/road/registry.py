"""The one registry of road types: ``make_road``, the ``road.<type>.<key>`` parameters and their check.

:data:`ROAD_TYPES` names every road type of the configuration with its keys; the command
line (:func:`road_from_flat`, :func:`make_road`), the nodes' parameter schema
(:func:`road_parameters`) and the validator of both (:func:`road_key_reason`) read it.
"""
from __future__ import annotations

import inspect
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ...errors import ConfigError
from ..rules import reason
from .base import DEFAULT_A, DEFAULT_B, Road
from .events import Bump, PaperDoubleDepression, Pothole, Step
from .iso8608 import ISO8608Road
from .measured import MeasuredRoad

__all__ = ["RoadType", "ROAD_TYPES", "RoadParameter", "CSV_KEYS", "make_road", "road_keys", "road_key_reason",
           "parameter_reason",
           "road_parameters", "road_from_flat"]

#: values of the required keys while another key of the same road is checked alone (and node defaults)
_PLACEHOLDER: Mapping[str, Any] = MappingProxyType({"height": 0.05, "length": 5.0, "depth": 0.05, "path": ""})


def _csv_factory(*, path: str | os.PathLike[str], speed: float = 20.0, a: float = DEFAULT_A,
                 b: float = DEFAULT_B, method: str = "cubic", outside: str = "zero",
                 start_time: float = 0.0) -> MeasuredRoad:
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(f"csv road: 'path' must be a file path, got {path!r}")
    return MeasuredRoad.from_csv(path, speed, a, b, method=method, outside=outside,
                                 start_time=start_time)


@dataclass(frozen=True)
class RoadType:
    """A road type of the configuration: ``{"type": name, key: value ...}`` or ``road.<name>.<key>``.

    ``keys`` are the parameters of :attr:`factory` except the axle distances ``a``, ``b`` (they
    come from the vehicle), in its order (checked when the entry is made); their defaults, and
    which are required, are the factory's.  ``descriptions`` and ``units`` override the node
    parameter text ``"<Class> <key> [<unit of the key's rule>]"``.
    """

    name: str
    cls: type[Road]
    keys: tuple[str, ...]
    build: Callable[..., Road] | None = None
    descriptions: Mapping[str, str] = field(default_factory=dict)
    choices: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    defaults: Mapping[str, Any] = field(init=False)
    required: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        params = inspect.signature(self.factory).parameters
        if tuple(k for k in params if k not in ("a", "b")) != self.keys:
            raise TypeError(f"road type {self.name!r}: keys {self.keys} are not the parameters of {self.factory}")
        empty = inspect.Parameter.empty
        object.__setattr__(self, "required", tuple(k for k in self.keys if params[k].default is empty))
        object.__setattr__(self, "defaults", MappingProxyType(
            {k: params[k].default for k in self.keys if params[k].default is not empty}))

    @property
    def factory(self) -> Callable[..., Road]:
        """What builds the road from its keys and ``a``, ``b``: ``build``, else the class itself."""
        return self.build or self.cls

    def describe(self, key: str) -> str:
        """Text of the node parameter ``road.<name>.<key>``, with its unit in brackets."""
        if key in self.descriptions:
            return self.descriptions[key]
        r = self.cls.FLOAT_RULES.get(key)
        unit = self.units.get(key) or (r.unit if r is not None and r.unit else "-")
        return f"{self.cls.__name__} {key} [{unit}]"

    def probe(self, key: str, value: Any) -> None:
        """Build this road with ``key = value`` and every other key at its default (raises if refused)."""
        if self.cls is MeasuredRoad:
            MeasuredRoad(x=np.array([0.0, 1.0]), left=np.zeros(2), right=np.zeros(2), **{key: value})
            return
        self.factory(**{k: _PLACEHOLDER[k] for k in self.required if k != key}, **{key: value})


_EVENT_KEYS = ("speed", "start_time", "right_delay")
ROAD_TYPES: Mapping[str, RoadType] = MappingProxyType({t.name: t for t in (
    RoadType("paper", PaperDoubleDepression, ("h", "wavelength", "speed", "right_delay", "start_time", "sign")),
    RoadType("bump", Bump, ("height", "length", *_EVENT_KEYS)),
    RoadType("pothole", Pothole, ("depth", "length", *_EVENT_KEYS)),
    RoadType("step", Step, ("height", "speed", "start_time", "rise_length", "right_delay")),
    RoadType("iso8608", ISO8608Road, ("road_class", "speed", "length", "seed", "n_min", "n_max", "n_components",
                                      "spacing", "waviness", "fade_in"), units={"road_class": "A..H"}),
    RoadType("csv", MeasuredRoad, ("path", "speed", "method", "outside", "start_time"), build=_csv_factory,
             descriptions={
                 "path": "measured profile CSV with columns x (m), left, right (m) or z",
                 "speed": "vehicle speed over the measured profile [m/s]",
                 "method": "interpolation of the measured profile: cubic or linear",
                 "outside": "elevation outside the record: zero or hold",
                 "start_time": "time the front axle reaches the record's first x (>= 0) [s]"},
             choices={"method": MeasuredRoad.METHODS, "outside": MeasuredRoad.OUTSIDE}),
)})
"""Every road type, in the order the messages list them."""

#: keys of ``road.csv.*`` (the measured road read from a file)
CSV_KEYS: tuple[str, ...] = ROAD_TYPES["csv"].keys


def road_keys(kind: str) -> list[str]:
    """Valid ``road.<kind>.<key>`` keys of a road type (``a``, ``b`` come from the vehicle)."""
    return list(ROAD_TYPES[kind].keys)


def make_road(spec: Mapping[str, Any], *, a: float = DEFAULT_A, b: float = DEFAULT_B) -> Road:
    """Build a road from a configuration mapping.

    Parameters
    ----------
    spec : Mapping[str, Any]
        ``{"type": <kind>, <parameter>: <value>, ...}`` with ``<kind>`` one of
        ``"paper"`` (:class:`PaperDoubleDepression`), ``"bump"``
        (:class:`Bump`), ``"pothole"`` (:class:`Pothole`), ``"step"``
        (:class:`Step`), ``"iso8608"`` (:class:`ISO8608Road`) or ``"csv"``
        (:meth:`MeasuredRoad.from_csv`, key ``path`` required).  The other
        keys are the constructor's parameters, except ``a`` and ``b``.
    a, b : float
        CG to front / rear axle distances of the vehicle, m.  They come from
        the vehicle parameters, so ``a`` and ``b`` are not accepted in
        ``spec``.

    Returns
    -------
    Road

    Raises
    ------
    ConfigError
        Unknown or missing ``type``, unknown or missing keys (the message
        names the key and lists the valid ones), or a non-finite /
        non-physical value (the message names the parameter and value).
    RoadFileError
        For ``"csv"``, if the file is malformed.
    """
    if not isinstance(spec, Mapping):
        raise ConfigError(f"road spec must be a mapping, got {type(spec).__name__}")
    valid_types = ", ".join(sorted(ROAD_TYPES))
    if "type" not in spec:
        raise ConfigError(f"road spec has no 'type' key; valid types: {valid_types}")
    kind = spec["type"]
    if not isinstance(kind, str) or kind not in ROAD_TYPES:
        raise ConfigError(f"unknown road type {kind!r}; valid types: {valid_types}")
    entry = ROAD_TYPES[kind]
    names = ", ".join(entry.keys)
    params = {k: v for k, v in spec.items() if k != "type"}
    for key in params:
        if key in ("a", "b"):
            raise ConfigError(
                f"road spec key {key!r} is not allowed: the axle distances a and b come from "
                f"the vehicle (make_road(spec, a=..., b=...)); valid keys for type "
                f"{kind!r}: type, {names}"
            )
        if key not in entry.keys:
            raise ConfigError(f"unknown key {key!r} for road type {kind!r}; valid keys: type, {names}")
    missing = [k for k in entry.required if k not in params]
    if missing:
        raise ConfigError(
            f"road type {kind!r} requires key(s) {', '.join(map(repr, missing))}; valid keys: type, {names}"
        )
    return entry.factory(**params, a=a, b=b)


def parameter_reason(name: str, value: Any) -> str | None:
    """Why ``value`` is not acceptable for parameter ``name``, or None: :func:`road_key_reason` for
    ``road.*`` names, :func:`susp_ros.core.rules.reason` for every other (the nodes ask this one)."""
    if name.startswith("road."):
        return road_key_reason(name, value)
    return reason(name, value)


def road_key_reason(name: str, value: Any) -> str | None:
    """Why ``value`` is not acceptable for the flat road parameter ``name``, or None.

    ``name`` is ``road.type`` or ``road.<type>.<key>``; an unknown or misplaced key
    (``road.right_delay`` for ``road.paper.right_delay``, ``road.csv.foo``) is refused,
    naming the valid keys.  A real value is checked against the road class's rule
    (:attr:`Road.FLOAT_RULES`, in the words of :func:`susp_ros.core.rules.reason`), then by
    the class itself (its other parameters at their defaults), so other faults are in the
    class's words.  The nodes (``road_profile``) and the command line use this one function.
    """
    types = ", ".join(ROAD_TYPES)
    parts = name.split(".")
    if name == "road.type":
        if not isinstance(value, str) or value not in ROAD_TYPES:
            return f"road.type = {value!r} must be one of {types}"
        return None
    if len(parts) != 3 or parts[0] != "road" or parts[1] not in ROAD_TYPES:
        hint = ""
        if len(parts) == 2:
            owners = [k for k, t in ROAD_TYPES.items() if parts[1] in t.keys]
            if owners:
                hint = f" (did you mean {', '.join(f'road.{k}.{parts[1]}' for k in owners)}?)"
        return (f"unknown parameter {name!r}: road keys are road.type and road.<type>.<key> with <type> one "
                f"of {types}{hint}")
    kind, key = parts[1], parts[2]
    entry = ROAD_TYPES[kind]
    if key not in entry.keys:
        return f"unknown parameter {name!r}; valid keys for road type {kind!r}: " + \
            ", ".join(f"road.{kind}.{k}" for k in entry.keys)
    if kind == "csv" and key == "path":
        return None if isinstance(value, str) else f"{name} = {value!r} must be a file path (a string)"
    r = entry.cls.FLOAT_RULES.get(key)
    if r is not None and (why := r.reason(name, value)):
        return why
    try:
        entry.probe(key, value)
    except ConfigError as exc:
        return f"{name} = {value!r}: {exc}"
    except TypeError as exc:  # a value of a type the class cannot take at all
        return f"{name} = {value!r} has the wrong type ({exc})"
    return None


@dataclass(frozen=True)
class RoadParameter:
    """One flat road parameter of the nodes' schema: name, default, description (unit in brackets), choices."""

    name: str
    default: Any
    description: str
    choices: tuple[str, ...] | None = None


def road_parameters() -> list[RoadParameter]:
    """``road.type`` and every ``road.<type>.<key>`` with its default (a placeholder for a required key)."""
    out = [RoadParameter("road.type", "paper", f"road profile kind: {', '.join(ROAD_TYPES)}", tuple(ROAD_TYPES))]
    for t in sorted(ROAD_TYPES.values(), key=lambda t: t.name != "csv"):  # csv first, then the registry's order
        out += [RoadParameter(f"road.{t.name}.{k}", t.defaults.get(k, _PLACEHOLDER.get(k, 0.0)), t.describe(k),
                              t.choices.get(k)) for k in t.keys]
    return out


def road_from_flat(flat: Mapping[str, Any], a: float, b: float) -> Road:
    """Road from flattened parameters ``road.type`` and ``road.<type>.<key>`` (the node's schema).

    ``road.type: csv`` reads ``road.csv.path`` at ``road.csv.speed`` (and ``method``, ``outside``,
    ``start_time``).  Keys of other types than ``road.type`` are checked but not used, so one
    file can hold several set-ups; an unknown or misplaced key (``road.right_delay``,
    ``road.csv.foo``) or a bad value is refused with the words of :func:`road_key_reason`,
    the validator of the ``road_profile`` node.
    """
    for k, v in flat.items():
        if k.startswith("road.") and (why := road_key_reason(k, v)):
            raise ConfigError(why)
    kind = flat.get("road.type", "paper")
    prefix = f"road.{kind}."
    spec: dict[str, Any] = {"type": kind}
    spec.update({k[len(prefix):]: v for k, v in flat.items() if k.startswith(prefix)})
    if kind == "csv" and not spec.get("path"):
        raise ConfigError("road.type is 'csv' but road.csv.path is not set")
    return make_road(spec, a=a, b=b)
