"""Options of the nonlinear car: tyre lift-off, bump and rebound stops, measured curves, actuator dynamics.

Every element is off by default (:class:`CarOptions` ``()``), and then the car is the linear model
of :mod:`susp_ros.core.model` exactly.  Parameter names are ``vehicle.<field>`` (the field names of
:class:`CarOptions`); the numeric ones have their rules in :data:`susp_ros.core.rules.RULES`.

Conventions (those of :mod:`susp_ros.core.model`): ``s_i`` is the suspension extension of corner i
from the static ride height (m, positive = extension, negative = bump/compression), ``v_i = s_i'``
its rate (m/s, negative in bump, positive in rebound); forces are what the element adds between
body corner and wheel, positive pushing the body up (the actuator's sign).

Elements
--------
Tyre lift-off (``tyre_liftoff``)
    The tyre pushes, never pulls: the contact force is ``W_i - kt d_i - ct d_i'`` (``W_i`` the static
    wheel load of :func:`~susp_ros.core.metrics.static_wheel_loads`, ``d_i = Z_i - Q_i``) while the
    gap ``d_i - W_i / kt`` is not positive and that force is positive, else 0.
Bump and rebound stops, per axle (``<end>_stop_{clearance,k,k3}_<axle>``)
    Beyond the clearance ``c`` the penetration ``delta`` (``-s - c`` in bump, ``s - c`` in rebound)
    meets the progressive force ``k delta + k3 delta^3`` (N; ``k`` in N/m, ``k3`` in N/m^3), pushing
    the body up in bump and down in rebound; its energy is ``k delta^2 / 2 + k3 delta^4 / 4``.
    A stop with ``k = k3 = 0`` is off.
Measured curves, per axle (``damper_curve_<axle>``, ``spring_curve_<axle>``: CSV files)
    Piecewise linear between the points (:class:`Curve`, extrapolated with the end segments'
    slopes).  A damper curve gives the damper's force per unit of the design's coefficient against
    the extension rate: column 1 the rate v (m/s, negative = bump, positive = rebound, so one file
    holds both, asymmetric as measured), column 2 the force divided by the coefficient the design
    variable stands for (N per N s/m, i.e. m/s); the damper's force on the body is ``-c h(v)`` with
    ``c`` the design's ``cf`` or ``cr``.  A spring curve gives the same for the spring against the
    extension s (m, force per N/m, i.e. m), the force ``-k g(s)`` with ``k`` = ``kf`` or ``kr``.
    So GA/SA still optimise the same six numbers, and the linear element is the curve ``y = x``
    (a file ``-1,-1 / 0,0 / 1,1``) bit for bit.  A curve passes through (0, 0) (the static ride
    height stays the equilibrium) and its x values increase.
Actuator (``actuator_bandwidth_hz``, ``actuator_rate_limit``)
    A first-order lag ``F' = (u - F) / tau``, ``tau = 1 / (2 pi f_bw)``, from the commanded force
    ``u`` (the law's force, held and clipped to the force limit as today) to the delivered force F,
    with ``|F'|`` at most the rate limit (N/s).  Bandwidth 0 is the ideal actuator (F = u); a rate
    limit needs a bandwidth.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ConfigError, ParameterError
from ..rules import require

__all__ = ["AXLES", "CORNER_AXLE", "Curve", "CarOptions", "load_curve", "linear_curve", "car_options_from_mapping",
           "car_options_from_record", "OPTION_KEYS", "option_reason"]

AXLES: tuple[str, str] = ("front", "rear")
#: axle of each corner, in the model's corner order FL, RL, FR, RR
CORNER_AXLE: tuple[int, int, int, int] = (0, 1, 0, 1)


@dataclass(frozen=True)
class Curve:
    """A piecewise linear curve ``y(x)`` through points of increasing x, extrapolated linearly at both ends.

    Each segment j (between ``x[j]`` and ``x[j+1]``) is evaluated as ``slope[j] * x + intercept[j]``
    with ``slope[j] = (y[j+1] - y[j]) / (x[j+1] - x[j])`` and ``intercept[j] = y[j] - slope[j] x[j]``:
    for points on ``y = x`` the slope is exactly 1 and the intercept exactly 0, so the curve is the
    identity bit for bit.  Below ``x[1]`` segment 0 applies, from ``x[-2]`` on the last one.
    """

    x: tuple[float, ...]
    y: tuple[float, ...]
    source: str = "<points>"
    slope: np.ndarray = field(init=False, repr=False, compare=False)
    intercept: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        y = np.asarray(self.y, dtype=float)
        if x.ndim != 1 or x.shape != y.shape or x.size < 2:
            raise ConfigError(f"{self.source}: a curve needs at least two points (x, y)")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ConfigError(f"{self.source}: every point must be finite")
        if np.any(np.diff(x) <= 0.0):
            j = int(np.argmax(np.diff(x) <= 0.0))
            raise ConfigError(f"{self.source}: x must increase, but point {j + 2} ({x[j + 1]!r}) "
                              f"follows {x[j]!r}")
        slope = np.diff(y) / np.diff(x)
        object.__setattr__(self, "slope", slope)
        object.__setattr__(self, "intercept", y[:-1] - slope * x[:-1])
        if self(0.0) != 0.0:
            raise ConfigError(f"{self.source}: the curve must pass through (0, 0) (the static ride height is the "
                              f"equilibrium), it gives {float(self(0.0))!r} at 0")

    def segment(self, v: np.ndarray | float) -> np.ndarray:
        """Index of the segment that evaluates ``v``."""
        xs = np.asarray(self.x[1:-1], dtype=float)
        return np.searchsorted(xs, np.asarray(v, dtype=float), side="right")

    def __call__(self, v: np.ndarray | float) -> np.ndarray:
        """``y(v)``, elementwise."""
        j = self.segment(v)
        return self.slope[j] * np.asarray(v, dtype=float) + self.intercept[j]


def linear_curve() -> Curve:
    """The identity ``y = x`` (the linear element), as a curve."""
    return Curve((-1.0, 0.0, 1.0), (-1.0, 0.0, 1.0), source="linear")


def load_curve(path: str | Path) -> Curve:
    """Read a curve from a CSV file: two numbers per line (x, y); ``#`` comments, blank lines and one
    header line before the first point are skipped.

    Raises
    ------
    ConfigError
        One line naming the file (and the line): missing or unreadable file, a line that is not two
        finite numbers, fewer than two points, x not increasing, or no pass through (0, 0).
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ConfigError(f"curve file {str(p)!r}: cannot be read ({e.strerror or e})") from None
    xs: list[float] = []
    ys: list[float] = []
    rows = csv.reader(line.split("#", 1)[0] for line in text.splitlines())
    for n, row in enumerate(rows, start=1):
        cells = [c.strip() for c in row if c.strip()]
        if not cells:
            continue
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            if not xs and not any(c[:1].isdigit() or c[:1] in "+-." for c in cells):
                continue  # the header line
            raise ConfigError(f"{p}:{n}: expected two numbers 'x, y', got {','.join(cells)!r}") from None
        if len(vals) != 2:
            raise ConfigError(f"{p}:{n}: expected two numbers 'x, y', got {len(vals)}")
        if not all(math.isfinite(v) for v in vals):
            raise ConfigError(f"{p}:{n}: the point must be finite, got {','.join(cells)!r}")
        if xs and vals[0] <= xs[-1]:
            raise ConfigError(f"{p}:{n}: x must increase, {vals[0]!r} follows {xs[-1]!r}")
        xs.append(vals[0])
        ys.append(vals[1])
    if len(xs) < 2:
        raise ConfigError(f"curve file {str(p)!r}: needs at least two points 'x, y', found {len(xs)}")
    return Curve(tuple(xs), tuple(ys), source=str(p))


@dataclass(frozen=True)
class CarOptions:
    """The nonlinear elements of the car (module docstring); every one off by default.

    Field ``f`` is the parameter ``vehicle.f``; curves are given as :class:`Curve` (or a path,
    loaded with :func:`load_curve`), None for the linear element.
    """

    tyre_liftoff: bool = False
    bump_stop_clearance_front: float = 0.08
    bump_stop_clearance_rear: float = 0.08
    bump_stop_k_front: float = 0.0
    bump_stop_k_rear: float = 0.0
    bump_stop_k3_front: float = 0.0
    bump_stop_k3_rear: float = 0.0
    rebound_stop_clearance_front: float = 0.1
    rebound_stop_clearance_rear: float = 0.1
    rebound_stop_k_front: float = 0.0
    rebound_stop_k_rear: float = 0.0
    rebound_stop_k3_front: float = 0.0
    rebound_stop_k3_rear: float = 0.0
    damper_curve_front: Curve | None = None
    damper_curve_rear: Curve | None = None
    spring_curve_front: Curve | None = None
    spring_curve_rear: Curve | None = None
    actuator_bandwidth_hz: float = 0.0
    actuator_rate_limit: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            name, v = f.name, getattr(self, f.name)
            if name == "tyre_liftoff":
                if not isinstance(v, bool | np.bool_):
                    raise ParameterError(f"vehicle.tyre_liftoff = {v!r} must be true or false")
                object.__setattr__(self, name, bool(v))
            elif name.endswith(("_curve_front", "_curve_rear")):
                if isinstance(v, str | Path):
                    object.__setattr__(self, name, None if str(v) == "" else load_curve(v))
                elif v is not None and not isinstance(v, Curve):
                    raise ParameterError(f"vehicle.{name} = {v!r} must be a CSV file's path or empty")
            else:
                object.__setattr__(self, name, require("vehicle." + name, v))
        if self.actuator_rate_limit > 0.0 and self.actuator_bandwidth_hz == 0.0:
            raise ParameterError("vehicle.actuator_rate_limit needs vehicle.actuator_bandwidth_hz > 0 (the rate "
                                 "limit acts on the actuator's lag)")

    # -- per corner (FL, RL, FR, RR), for the engines
    def stops(self) -> np.ndarray:
        """(4, 6) per corner: bump clearance, k, k3, rebound clearance, k, k3 (m, N/m, N/m^3)."""
        out = np.empty((4, 6))
        for i, a in enumerate(CORNER_AXLE):
            ax = AXLES[a]
            out[i] = [getattr(self, f"{end}_stop_{w}_{ax}") for end in ("bump", "rebound")
                      for w in ("clearance", "k", "k3")]
        return out

    @property
    def has_stops(self) -> bool:
        s = self.stops()
        return bool(np.any(s[:, [1, 2, 4, 5]] > 0.0))

    def curves(self, kind: str) -> tuple[Curve | None, Curve | None, Curve | None, Curve | None]:
        """The curve of each corner (``kind`` "damper" or "spring"), None where linear."""
        c = [getattr(self, f"{kind}_curve_{ax}") for ax in AXLES]
        return c[0], c[1], c[0], c[1]

    @property
    def has_curves(self) -> bool:
        return any(c is not None for k in ("damper", "spring") for c in self.curves(k))

    @property
    def actuator_tau(self) -> float:
        """The lag's time constant (s), 0 for the ideal actuator."""
        f = self.actuator_bandwidth_hz
        return 0.0 if f == 0.0 else 1.0 / (2.0 * math.pi * f)

    @property
    def linear(self) -> bool:
        """True when every element is off: the car is the linear model."""
        return not (self.tyre_liftoff or self.has_stops or self.has_curves or self.actuator_bandwidth_hz > 0.0)

    def describe(self) -> dict[str, Any]:
        """JSON-ready values of the elements that are on (curves by their file), ``{}`` when linear."""
        out: dict[str, Any] = {}
        base = CarOptions()
        for f in fields(self):
            v = getattr(self, f.name)
            if v != getattr(base, f.name):
                out[f"vehicle.{f.name}"] = v.source if isinstance(v, Curve) else v
        return out


#: every option's parameter name
OPTION_KEYS: tuple[str, ...] = tuple(f"vehicle.{f.name}" for f in fields(CarOptions))


def car_options_from_mapping(flat: Mapping[str, Any], *, base: str | Path | None = None) -> CarOptions:
    """:class:`CarOptions` of the ``vehicle.<option>`` keys of a flattened parameter mapping (others ignored).

    Curve paths are relative to ``base`` (the parameter file's folder) when given.
    """
    kw: dict[str, Any] = {}
    for k in OPTION_KEYS:
        if k in flat:
            v = flat[k]
            name = k[len("vehicle."):]
            if name.endswith(("_curve_front", "_curve_rear")) and isinstance(v, str) and v and base is not None:
                v = str(Path(base) / v)
            kw[name] = v
    return CarOptions(**kw)


def car_options_from_record(values: Mapping[str, Any]) -> CarOptions:
    """:class:`CarOptions` of a record of every field, as the ``susp_interfaces/msg/CarOptions`` message carries
    them (a reset request's ``car``, an episode result's, its JSON in a bag): field name -> value, a curve as its
    points (``x``, ``y`` and ``source``, attributes or keys; no points: the linear element).

    Raises
    ------
    ParameterError, ConfigError
        A field missing or a value the options refuse (naming it).
    """
    kw: dict[str, Any] = {}
    for f in fields(CarOptions):
        if f.name not in values:
            raise ParameterError(f"the car's record has no {f.name!r}")
        v = values[f.name]
        if f.name.endswith(("_curve_front", "_curve_rear")):
            def part(key: str, v: Any = v) -> Any:
                return v[key] if isinstance(v, Mapping) else getattr(v, key)
            xs = tuple(float(a) for a in part("x"))
            kw[f.name] = Curve(xs, tuple(float(b) for b in part("y")), source=part("source") or "<points>") \
                if xs else None
        else:
            kw[f.name] = bool(v) if f.name == "tyre_liftoff" else float(v)
    return CarOptions(**kw)


def option_reason(name: str, value: Any) -> str | None:
    """Why ``value`` cannot be the option ``name`` (``vehicle.<option>``) on its own, or None: a bool for
    ``tyre_liftoff``, a readable curve file (or empty) for a curve, the core's rule for a number.

    The rule between options (a rate limit needs a bandwidth) is :class:`CarOptions`'.
    """
    field_name = name[len("vehicle."):] if name.startswith("vehicle.") else name
    if f"vehicle.{field_name}" not in OPTION_KEYS:
        return f"{name!r} is not an option of the car"
    if field_name == "tyre_liftoff":
        return None if isinstance(value, bool | np.bool_) else f"vehicle.tyre_liftoff = {value!r} must be true or false"
    if field_name.endswith(("_curve_front", "_curve_rear")):
        if not isinstance(value, str):
            return f"vehicle.{field_name} = {value!r} must be a CSV file's path or empty"
        if value == "":
            return None
        try:
            load_curve(value)
        except ConfigError as exc:
            return f"vehicle.{field_name}: {exc}"
        return None
    from ..rules import reason

    return reason(f"vehicle.{field_name}", value)
