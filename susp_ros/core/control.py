"""Control laws of the active and semi-active suspension: the one place they are written.

The batch evaluator (:mod:`susp_ros.core.evaluate`) and the ``controller`` node
both build a :class:`ControlLaw` with :func:`make_law` and ask it for forces,
so the two paths cannot differ.  Forces act between the sprung mass and wheel
i, positive pushing the body up (the model's convention, :mod:`.model`).

Notation, per corner i (corner order FL, RL, FR, RR):

* ``zb_i'`` vertical velocity of the body at corner i (from bounce, roll and
  pitch: ``Z' - x_i theta' + y_i phi'``), ``zw_i'`` that of wheel i, both
  positive up; ``v_i = zb_i' - zw_i'`` the suspension's extension rate.
  Both are linear in the state: ``zb' = Vb x``, ``zw' = Vw x``
  (:func:`corner_velocity_rows`).

Laws
----
``lqr``
    ``F = -K x`` with the LQR gain of :mod:`.lqr` (python-control).
``skyhook`` (ideal, active)
    ``F_i = -c_sky zb_i'``: ``K = c_sky Vb``.
``groundhook`` (ideal, active)
    force on wheel i ``-c_gnd zw_i'``, so on the body ``F_i = +c_gnd zw_i'``:
    ``K = -c_gnd Vw``.
``hybrid``
    ``F = alpha F_skyhook + (1 - alpha) F_groundhook``: ``K = alpha c_sky Vb - (1 - alpha) c_gnd Vw``.
``semi_skyhook`` (Karnopp's clipped skyhook damper)
    A controllable damper replaces the passive damper of each corner (the seat
    damper and every spring stay).  Its force is ``-c v_i`` with ``c`` in
    ``[c_min, c_max]``; the law asks for the skyhook force ``-c_sky zb_i'`` and
    gets the nearest force the damper can give, ``-clip(c_sky zb_i' / v_i,
    c_min, c_max) v_i`` (where the demand has the wrong sign this is
    ``-c_min v_i``; where ``v_i = 0`` the damper gives 0).  How it replaces the
    passive damper: the plant's car gets ``cf = cr = c_min``
    (:meth:`ControlLaw.plant_designs`), which acts continuously like any
    passive damper, and the actuator adds the controllable remainder
    ``F_i = -(c - c_min) v_i`` (sampled and held like every law), which is
    always dissipative: ``F_i v_i <= 0`` at the sample where it is computed.
    With ``c_min = c_max = c`` the remainder is exactly 0 and the episode is
    the passive car with damper ``c`` (bit for bit).

Every law runs at the controller's fixed rate (``every`` plant steps, the
force held in between: zero-order hold) and the optional force limit clips
each corner to +-limit, exactly as LQR (:func:`clip_forces`, used by
:class:`~.simulate.Controller` and the ``controller`` node alike; ``None`` is
"no limit", the node's parameter value 0 is converted by :func:`force_limit`).
The four linear laws are linear time-invariant at the plant rate without a
limit, so the evaluator runs them through the fast modal path with their gain.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypedDict

import numpy as np

from ..errors import ParameterError
from .model import N_STATE, corner_positions
from .params import DESIGN_BOUNDS, DESIGN_NAMES, Vehicle

__all__ = ["LAWS", "LawParam", "LAW_PARAMS", "ControlLaw", "make_law", "corner_velocity_rows",
           "law_params", "OPT_BOUNDS", "plant_designs", "LawDescription", "state_feedback", "clip_forces",
           "force_limit"]

#: every law by name
LAWS: tuple[str, ...] = ("lqr", "skyhook", "groundhook", "hybrid", "semi_skyhook")


class LawDescription(TypedDict):
    """A law and its parameter values, as results report it (JSON-ready)."""

    name: str
    params: dict[str, float]


@dataclass(frozen=True)
class LawParam:
    """One parameter of a law: default, unit, accepted range (inclusive), description."""

    name: str
    default: float
    unit: str
    lo: float
    hi: float
    description: str


_C_SKY = LawParam("c_sky", 4000.0, "N s/m", 0.0, 1.0e5, "skyhook damping coefficient (body to an inertial sky)")
_C_GND = LawParam("c_gnd", 1000.0, "N s/m", 0.0, 1.0e5, "groundhook damping coefficient (wheel to the ground)")
_ALPHA = LawParam("alpha", 0.5, "-", 0.0, 1.0, "hybrid share of skyhook (1 = skyhook, 0 = groundhook)")
#: c_min becomes the plant's cf = cr, so it lies within their Table 2 bounds (the plant's parameter ranges)
_C_MIN = LawParam("c_min", 875.0, "N s/m", DESIGN_BOUNDS["cf"][0], DESIGN_BOUNDS["cf"][1],
                  "least damping of the controllable damper (becomes the plant's cf = cr)")
_C_MAX = LawParam("c_max", 4000.0, "N s/m", DESIGN_BOUNDS["cf"][0], 1.0e5,
                  "largest damping of the controllable damper (>= c_min)")

#: parameters of each law (LQR's are its weights, see :mod:`.lqr`)
LAW_PARAMS: dict[str, tuple[LawParam, ...]] = {
    "lqr": (),
    "skyhook": (_C_SKY,),
    "groundhook": (_C_GND,),
    "hybrid": (_C_SKY, _C_GND, _ALPHA),
    "semi_skyhook": (_C_MIN, _C_MAX, _C_SKY),
}

#: search bounds of each law parameter for ``susp optimize --controller`` (documented in docs/core.md)
OPT_BOUNDS: dict[str, dict[str, tuple[float, float]]] = {
    "skyhook": {"c_sky": (0.0, 10000.0)},
    "groundhook": {"c_gnd": (0.0, 5000.0)},
    "hybrid": {"c_sky": (0.0, 10000.0), "c_gnd": (0.0, 5000.0), "alpha": (0.0, 1.0)},
    "semi_skyhook": {"c_min": (875.0, 1500.0), "c_max": (1500.0, 8000.0), "c_sky": (0.0, 10000.0)},
}


def law_params(name: str, given: Mapping[str, Any] | None = None) -> dict[str, float]:
    """Validated parameters of law ``name``: the defaults with ``given`` applied.

    Raises
    ------
    ParameterError
        Unknown law or parameter, a value that is not a finite number in its
        range, or (semi_skyhook) ``c_max < c_min``.
    """
    if name not in LAWS:
        raise ParameterError(f"unknown controller law {name!r}; valid: {', '.join(LAWS)}")
    specs = {p.name: p for p in LAW_PARAMS[name]}
    out = {p.name: p.default for p in LAW_PARAMS[name]}
    for k, v in (given or {}).items():
        if k not in specs:
            valid = ", ".join(specs) or "none"
            raise ParameterError(f"law {name!r} has no parameter {k!r}; valid: {valid}")
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ParameterError(f"controller parameter {k!r} must be a number, got {v!r}") from None
        s = specs[k]
        if not (math.isfinite(f) and s.lo <= f <= s.hi):
            raise ParameterError(f"controller parameter {k!r} must be finite within [{s.lo:g}, {s.hi:g}] {s.unit}, "
                                 f"got {v!r}")
        out[k] = f
    if name == "semi_skyhook" and out["c_max"] < out["c_min"]:
        raise ParameterError(f"semi_skyhook needs c_max >= c_min, got c_min = {out['c_min']:g}, "
                             f"c_max = {out['c_max']:g} N s/m")
    return out


def state_feedback(K: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Full-state feedback ``F = -K x``: forces (P, 4) in N of gains K (P, 4, 16) and states x (P, 16)."""
    return -np.einsum("pij,pj->pi", K, x)


def clip_forces(f: np.ndarray, limit: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Forces (P, 4) clipped to +-``limit`` (N) per actuator, and whether each design saturated (P,).

    ``limit`` None means no limit (the forces are returned as they are); a design
    saturates when one of its forces exceeds the limit in magnitude.
    """
    if limit is None:
        return f, np.zeros(f.shape[0], dtype=bool)
    sat = np.logical_or.reduce(np.abs(f) > limit, axis=1)  # np.any and np.clip, without their wrappers' cost
    return np.minimum(np.maximum(f, -limit), limit), sat


def force_limit(value: float) -> float | None:
    """The force limit (N) of a ROS parameter whose 0 means "no limit": None for 0, else the value."""
    v = float(value)
    return v if v > 0.0 else None


def corner_velocity_rows(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``Vb``, ``Vw`` (4, 16) with ``Vb x`` = body velocity at each corner, ``Vw x`` = wheel velocity (m/s).

    From the model's kinematics (docstring of :mod:`.model`): a body point at
    (x, y) moves by ``Z - x theta + y phi``; states ``Z'``, ``phi'``, ``theta'``
    are at 3, 5, 7 and wheel i's velocity at ``9 + 2 i``.
    """
    Vb = np.zeros((4, N_STATE))
    Vw = np.zeros((4, N_STATE))
    for i, (x, y) in enumerate(corner_positions(vehicle)):
        Vb[i, 3] = 1.0
        Vb[i, 5] = y
        Vb[i, 7] = -x
        Vw[i, 9 + 2 * i] = 1.0
    return Vb, Vw


def _column(v: Any, P: int, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.size == 1:
        a = np.full(P, float(a[0]))
    if a.shape != (P,):
        raise ParameterError(f"law parameter {name!r} must be one value or one per design ({P}), got {a.size}")
    return a


@dataclass(frozen=True)
class ControlLaw:
    """A control law for a population of P designs (one value or one per design of every parameter).

    Attributes
    ----------
    name : one of :data:`LAWS`
    params : name -> (P,) values (N s/m or -)
    Vb, Vw : (4, 16) corner velocity rows of the vehicle
    K : (P, 4, 16) gain of a linear law (``F = -K x``), None for ``semi_skyhook``;
        for ``lqr`` it is given by the caller (designed from the model)
    """

    name: str
    params: dict[str, np.ndarray]
    Vb: np.ndarray = field(repr=False)
    Vw: np.ndarray = field(repr=False)
    K: np.ndarray | None = field(default=None, repr=False)

    @property
    def linear(self) -> bool:
        """True for the laws that are full-state feedback ``F = -K x``."""
        return self.name != "semi_skyhook"

    @property
    def size(self) -> int:
        return 0 if not self.params else int(next(iter(self.params.values())).shape[0])

    def plant_designs(self, designs: np.ndarray) -> np.ndarray:
        """The designs (P, 6) the plant simulates under this law.

        ``semi_skyhook``: the passive suspension dampers are replaced by the
        controllable damper, whose least damping ``c_min`` acts as the plant's
        ``cf`` and ``cr``; every other law leaves the design unchanged.
        """
        x = np.array(designs, dtype=float, copy=True)
        if self.name == "semi_skyhook":
            c = self.params["c_min"]
            x[:, DESIGN_NAMES.index("cf")] = c
            x[:, DESIGN_NAMES.index("cr")] = c
        return x

    def force(self, x: np.ndarray) -> np.ndarray:
        """Unclipped actuator forces (P, 4) in N for states ``x`` (P, 16)."""
        if self.K is not None:
            return state_feedback(self.K, x)
        vb = x @ self.Vb.T
        v = vb - x @ self.Vw.T
        p = self.params
        cmin, cmax = p["c_min"][:, None], p["c_max"][:, None]
        demand = -p["c_sky"][:, None] * vb
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(v != 0.0, demand / -v, cmin)
        c = np.clip(c, cmin, cmax)
        return -(c - cmin) * v

    def describe(self, p: int = 0) -> LawDescription:
        """JSON-ready ``{"name": ..., "params": {...}}`` of design p."""
        return {"name": self.name, "params": {k: float(v[p]) for k, v in self.params.items()}}


def plant_designs(name: str, designs: np.ndarray, params: Mapping[str, Any] | None = None) -> np.ndarray:
    """The designs (P, 6) the plant simulates under law ``name`` (see :meth:`ControlLaw.plant_designs`)."""
    x = np.atleast_2d(np.asarray(designs, dtype=float))
    return make_law(name, Vehicle(), x.shape[0], params,
                    lqr_gain=np.zeros((x.shape[0], 4, N_STATE)) if name == "lqr" else None).plant_designs(x)


def make_law(name: str, vehicle: Vehicle, P: int = 1, params: Mapping[str, Any] | None = None,
             lqr_gain: np.ndarray | None = None) -> ControlLaw:
    """Build law ``name`` for P designs.

    Parameters
    ----------
    name : one of :data:`LAWS`
    vehicle : the car (corner geometry)
    P : population size
    params : name -> value or (P,) values; missing ones take their defaults.
        Every value is checked against its range (:func:`law_params`).
    lqr_gain : (P, 4, 16) the LQR gains (``lqr`` only)
    """
    given = dict(params or {})
    scal = {k: v for k, v in given.items() if np.ndim(v) == 0}
    base = law_params(name, scal)  # validates names and scalar values, fills defaults
    cols = {k: _column(given.get(k, base[k]), P, k) for k in base}
    for k, a in cols.items():  # per-design values checked as the scalars are
        if np.ndim(given.get(k, 0.0)) > 0:
            for val in np.unique(a):
                law_params(name, {k: val})
    if name == "semi_skyhook" and np.any(cols["c_max"] < cols["c_min"]):
        raise ParameterError("semi_skyhook needs c_max >= c_min for every design")
    Vb, Vw = corner_velocity_rows(vehicle)
    K: np.ndarray | None
    if name == "lqr":
        if lqr_gain is None:
            raise ParameterError("the lqr law needs its gain (designed from the model, see core.lqr)")
        K = np.asarray(lqr_gain, dtype=float).reshape(P, 4, N_STATE)
    elif name == "skyhook":
        K = cols["c_sky"][:, None, None] * Vb
    elif name == "groundhook":
        K = -cols["c_gnd"][:, None, None] * Vw
    elif name == "hybrid":
        a = cols["alpha"][:, None, None]
        K = a * cols["c_sky"][:, None, None] * Vb - (1.0 - a) * cols["c_gnd"][:, None, None] * Vw
    else:
        K = None
    return ControlLaw(name=name, params=cols, Vb=Vb, Vw=Vw, K=K)
