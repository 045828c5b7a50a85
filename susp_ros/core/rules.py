"""The one validator of every user-settable parameter: type, finiteness and physical range.

Both the command line (``susp eval``, ``susp optimize``, parameter files) and
the nodes (``ros2 param set``, ``--params-file``) ask :func:`reason` about a
value, so a value is refused with the same words wherever it is given::

    >>> reason("vehicle.kt", -1.0)
    "vehicle.kt = -1.0 must be in (0, 5e+06] N/m (tyre stiffness Kt)"

The ranges are *hard* limits: outside them the model is not a passenger car
any more, or the numbers stop being representable (a seat stiffness of
1e40 N/m makes the matrix exponential overflow).  They are much wider than
the paper's Table 2 design bounds (:data:`~susp_ros.core.params.DESIGN_BOUNDS`),
which are advisory: a design outside Table 2 is evaluated and flagged
(:func:`~susp_ros.core.params.out_of_bounds`).

Rules that involve two parameters (the seat must lie on the body) are checked
where both are known, in :class:`~susp_ros.core.params.Vehicle`.  Road keys
(``road.<type>.<key>``) are checked by the road classes themselves
(:func:`susp_ros.core.road.road_key_reason`), which use the rules of this module;
:func:`susp_ros.core.road.parameter_reason` answers for every name, road keys
included (this module, the lowest of the core, imports none of it).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

from ..errors import ParameterError

__all__ = ["Rule", "RULES", "LOG_WEIGHT_RULE", "reason", "require", "check_real", "MIN_EPISODE_S", "MAX_EPISODE_S",
           "WK_RATE_OK_HZ"]

#: shortest episode (s): the ISO 2631-1 running RMS (MTVV) integrates over 1 s, and the Wk filter's
#: 0.4 Hz band limit needs about as long to settle; a shorter episode has no meaningful metric
MIN_EPISODE_S = 1.0
#: longest episode (s) accepted (one hour of driving)
MAX_EPISODE_S = 3600.0
#: plant rate (Hz) from which the digital Wk filter is within 1 % of the analog weighting up to 80 Hz
WK_RATE_OK_HZ = 270.0


@dataclass(frozen=True)
class Rule:
    """A finite real number within ``(lo, hi)`` (bounds open or closed), with its unit and meaning."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    unit: str = ""
    text: str = ""
    integer: bool = False

    def describe(self) -> str:
        """``(0, 5e+06] N/m``, ``>= 0 s`` ..."""
        if self.lo is not None and self.hi is not None:
            s = f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]"
        elif self.lo is not None:
            s = f"{'>' if self.lo_open else '>='} {self.lo:g}"
        elif self.hi is not None:
            s = f"<= {self.hi:g}"
        else:
            s = "finite"
        return s + (f" {self.unit}" if self.unit and self.unit != "-" else "")

    def fault(self, value: Any) -> str | None:
        """What is wrong with ``value`` (``"must be a number"``, ``"must be > 0 m/s"`` ...), or None if it obeys
        the rule."""
        kind = "an integer" if self.integer else "a number"
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return f"must be {kind}"
        v = float(value)
        if not math.isfinite(v):
            if self.lo is None and self.hi is None:
                return "must be finite" + (f" (in {self.unit})" if self.unit and self.unit != "-" else "")
            return f"must be finite, in {self.describe()}"
        if self.integer and not v.is_integer():
            return "must be an integer"
        low = self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo)
        high = self.hi is not None and v > self.hi
        if low or high:
            return f"must be {'in ' if self.lo is not None and self.hi is not None else ''}{self.describe()}"
        return None

    def reason(self, name: str, value: Any) -> str | None:
        """``"<name> = <value> <fault> (<text>)"``, or None if ``value`` obeys the rule."""
        fault = self.fault(value)
        if fault is None:
            return None
        return f"{name} = {value!r} {fault}" + (f" ({self.text})" if self.text else "")


def _pos(hi: float, unit: str, text: str) -> Rule:
    return Rule(0.0, hi, lo_open=True, unit=unit, text=text)


#: every numeric parameter with a rule, by its full (ROS parameter) name
RULES: dict[str, Rule] = {
    # vehicle (Table 1 and geometry)
    "vehicle.mp": Rule(1.0, 1000.0, unit="kg", text="passenger seat mass Mp"),
    "vehicle.m": Rule(100.0, 10000.0, unit="kg", text="sprung mass M"),
    "vehicle.m_front": Rule(1.0, 1000.0, unit="kg", text="unsprung mass per front wheel M1 = M3"),
    "vehicle.m_rear": Rule(1.0, 1000.0, unit="kg", text="unsprung mass per rear wheel M2 = M4"),
    "vehicle.ix": Rule(10.0, 20000.0, unit="kg m^2", text="sprung-mass roll inertia Ix"),
    "vehicle.iy": Rule(10.0, 50000.0, unit="kg m^2", text="sprung-mass pitch inertia Iy"),
    "vehicle.kt": Rule(1e4, 5e6, unit="N/m", text="tyre stiffness Kt"),
    "vehicle.ct": Rule(0.0, 1e5, unit="N s/m", text="tyre damping Ct (paper: 0)"),
    "vehicle.a": Rule(0.1, 5.0, unit="m", text="CG to front axle a"),
    "vehicle.b": Rule(0.1, 5.0, unit="m", text="CG to rear axle b"),
    "vehicle.w": Rule(0.1, 2.0, unit="m", text="half track W"),
    "vehicle.xp": Rule(-5.0, 5.0, unit="m", text="seat position ahead of the CG Xp, within [-b, a]"),
    "vehicle.yp": Rule(-2.0, 2.0, unit="m", text="seat position right of the CG Yp, within [-W, W]"),
    # design variables: hard limits; the paper's Table 2 bounds are advisory (flagged, not refused)
    "design.kp": _pos(1e10, "N/m", "passenger seat stiffness Kp"),
    "design.cp": _pos(1e8, "N s/m", "passenger seat damping Cp"),
    "design.kf": _pos(1e10, "N/m", "front suspension stiffness K1 = K3"),
    "design.cf": _pos(1e8, "N s/m", "front suspension damping C1 = C3"),
    "design.kr": _pos(1e10, "N/m", "rear suspension stiffness K2 = K4"),
    "design.cr": _pos(1e8, "N s/m", "rear suspension damping C2 = C4"),
    # LQR
    "lqr.r": Rule(1e-12, 1e12, unit="1/N^2", text="LQR control weight R = r I"),
    # episode
    "duration": Rule(MIN_EPISODE_S, MAX_EPISODE_S, unit="s",
                     text=f"episode duration; the 1 s MTVV window needs >= {MIN_EPISODE_S:g} s"),
    "rate": Rule(100.0, 100000.0, unit="Hz", text="plant rate"),
    "controller_rate": Rule(1.0, 100000.0, unit="Hz", text="LQR update rate, dividing the plant rate"),
    "force_limit": _pos(1e12, "N", "actuator force limit"),
    # the nonlinear car (core/nonlinear): every element off by default (stiffness 0, bandwidth 0, rate limit 0)
    **{f"vehicle.{end}_stop_clearance_{ax}": Rule(0.0, 1.0, unit="m", text=f"{ax} {end} stop clearance from the "
       "static ride height") for end in ("bump", "rebound") for ax in ("front", "rear")},
    **{f"vehicle.{end}_stop_k_{ax}": Rule(0.0, 1e8, unit="N/m", text=f"{ax} {end} stop linear stiffness "
       "(0 with k3 = 0: no stop)") for end in ("bump", "rebound") for ax in ("front", "rear")},
    **{f"vehicle.{end}_stop_k3_{ax}": Rule(0.0, 1e14, unit="N/m^3", text=f"{ax} {end} stop cubic (progressive) "
       "stiffness") for end in ("bump", "rebound") for ax in ("front", "rear")},
    "vehicle.actuator_bandwidth_hz": Rule(0.0, 1e4, unit="Hz", text="actuator first-order lag bandwidth (0: ideal)"),
    "vehicle.actuator_rate_limit": Rule(0.0, 1e12, unit="N/s", text="actuator force-rate limit (0: none; needs "
                                        "a bandwidth)"),
}


#: every ``lqr.log_weight.<group>`` (groups: :data:`susp_ros.core.lqr.WEIGHT_GROUPS`)
LOG_WEIGHT_RULE = Rule(-6.0, 16.0, text="log10 of an LQR state weight")



def reason(name: str, value: Any) -> str | None:
    """Why ``value`` is not acceptable for parameter ``name``, or None if it is (or ``name`` has no rule).

    ``road.<type>.<key>`` names have no rule here: the road classes answer them
    (:func:`susp_ros.core.road.parameter_reason` asks both).
    """
    rule = RULES.get(name) or (LOG_WEIGHT_RULE if name.startswith("lqr.log_weight.") else None)
    if rule is not None:
        return rule.reason(name, value)
    return None


def require(name: str, value: Any) -> float:
    """``float(value)`` if :func:`reason` has nothing against it, else raise :class:`ParameterError`."""
    why = reason(name, value)
    if why:
        raise ParameterError(why)
    return float(value)


def check_real(name: str, value: Any, rule: Rule, *, error: type[Exception] = ParameterError) -> float:
    """``float(value)`` if ``rule`` accepts it, else raise ``error`` (:class:`ParameterError`) with the rule's words.

    For a value that is not a user-settable parameter of :data:`RULES` (a function argument such
    as a sampling rate), so that it is refused in the same words as the parameters are::

        >>> check_real("fs", 0.0, Rule(0.0, lo_open=True, unit="Hz", text="sampling rate"))
        Traceback (most recent call last):
        ...
        susp_ros.errors.ParameterError: fs = 0.0 must be > 0 Hz (sampling rate)
    """
    why = rule.reason(name, value)
    if why:
        raise error(why)
    return float(value)
