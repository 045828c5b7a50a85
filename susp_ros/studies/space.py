"""The factors of a design study and how a sample of them becomes an episode (no ROS).

A factor is named as the parameter table names it (:mod:`susp_ros.parameters`): the six design
variables ``design.kp`` .. ``design.cr``, ``vehicle.*``, ``road.<type>.<key>`` (``road.iso8608.speed``,
``road.iso8608.road_class`` ...), ``lqr.r``, ``lqr.log_weight.<group>`` and a law's parameters
(``skyhook.c_sky`` ...), plus the payload: ``payload.mass`` (kg), ``payload.x`` and ``payload.y`` (m
from the sprung mass's centre of gravity, forward and left).

Each factor has a distribution (:class:`Factor`): ``uniform`` (``LO:HI``), ``normal`` (mean, sd),
``lognormal`` (median, sigma of ln), ``choice`` (values with optional weights: road classes, laws'
options) or ``const`` (one value: the degenerate distribution).  A study samples the unit cube
(SALib's designs, or a seeded generator) and maps each column through its factor's quantile
function (:meth:`FactorSpace.transform`), so one sampler serves every distribution.

:func:`apply` turns one sample into ``(Design, EpisodeConfig)`` from a *base flat mapping*: the
parameter table's names (``vehicle.*``, ``road.*``, ``lqr.*``) and the node-level keys of the
episode (``mode``, ``duration``, ``rate``, ``controller_rate``, ``force_limit``, ``law``,
``<law>.<name>``), as :func:`base_flat_from_args` builds it from ``susp eval``'s flags.

The payload is a point mass at the height of the centre of gravity (the model has no heights):
:func:`payload_vehicle` adds it to the sprung mass, moves the centre of gravity forward by
``x_c = m_p x / (M + m_p)`` (so ``a`` and ``b`` and the seat's ``xp`` change) and adds its parallel-axis
terms to the pitch and roll inertias about the new centre.  The model's corners sit at ``+-W`` of the
centre of gravity (one half track, left = right), so it cannot take a lateral offset of the centre:
``payload.y`` other than 0 is refused.
"""
from __future__ import annotations

import difflib
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError, ParameterError

if TYPE_CHECKING:
    import argparse

    from ..core.evaluate import EpisodeConfig
    from ..core.params import Design, Vehicle
    from ..parameters import ParamSpec

__all__ = ["Factor", "FactorSpace", "DISTRIBUTIONS", "PAYLOAD_FACTORS", "parse_factor", "factor_from_yaml",
           "load_factors", "space_from", "apply", "sample_design", "payload_vehicle", "config_from_flat",
           "base_flat_from_args", "factor_names", "check_factors"]

#: the distributions a factor may have
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "normal", "lognormal", "choice", "const")
#: the payload's factors: mass (kg), position forward and left of the sprung mass's CG (m)
PAYLOAD_FACTORS: dict[str, str] = {"payload.mass": "kg", "payload.x": "m", "payload.y": "m"}
#: the episode's node-level keys a base flat mapping may hold (the parameter table's names)
EPISODE_KEYS: tuple[str, ...] = ("mode", "duration", "rate", "controller_rate", "force_limit", "law")
_FAMILIES = ("design.", "vehicle.", "road.", "lqr.")
#: quantiles at which an unbounded distribution (normal, lognormal) is cut: u in [EPS, 1 - EPS]
EPS = 1e-12


@functools.cache
def _rows() -> dict[str, ParamSpec]:
    """The parameter table's rows a factor may name, by name."""
    from ..core.control import LAW_PARAMS
    from ..parameters import table

    laws = {f"{law}.{q.name}" for law, qs in LAW_PARAMS.items() for q in qs}
    out: dict[str, ParamSpec] = {}
    for s in table():
        if (s.name.startswith(_FAMILIES) or s.name in laws) and s.name not in out:
            out[s.name] = s
    return out


def factor_names() -> tuple[str, ...]:
    """Every name a factor may have."""
    return (*_rows(), *PAYLOAD_FACTORS)


def _is_numeric(name: str) -> bool:
    if name in PAYLOAD_FACTORS:
        return True
    d = _rows()[name].default
    return isinstance(d, int | float) and not isinstance(d, bool)


def _check_name(name: str) -> None:
    if name in PAYLOAD_FACTORS or name in _rows():
        return
    close = difflib.get_close_matches(name, factor_names(), n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise ConfigError(f"unknown factor {name!r}{hint}; a factor is a parameter of the table (design.*, vehicle.*, "
                      "road.<type>.<key>, lqr.*, <law>.<name>) or payload.mass, payload.x, payload.y")


def _check_value(name: str, value: Any) -> str | None:
    """Why ``value`` is not a value of factor ``name`` (None: it is)."""
    if name == "payload.mass":
        ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value >= 0
        return None if ok else f"payload.mass = {value!r} must be a finite number >= 0 [kg]"
    if name in PAYLOAD_FACTORS:
        ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
        if not ok:
            return f"{name} = {value!r} must be a finite number [m]"
        return _lateral(value) if name == "payload.y" else None
    return _rows()[name].check(value)


def _lateral(y: float) -> str | None:
    """Why a lateral payload position is refused (None for 0)."""
    if y == 0.0:
        return None
    return (f"payload.y = {y:g} m: the model's corners are at +-W of the centre of gravity (one half track, no "
            "left/right split), so it cannot take a lateral CG offset; use payload.y = 0")


@dataclass(frozen=True)
class Factor:
    """One factor of a study: a parameter's name and its distribution.

    Attributes
    ----------
    name : the parameter table's name, or ``payload.mass|x|y``
    dist : one of :data:`DISTRIBUTIONS`
    params : uniform (lo, hi); normal (mean, sd); lognormal (median, sigma of ln); const (value,) for a number
    choices, weights : a choice's values and their probabilities (normalised; equal when not given);
        a ``const`` of a non-number holds its value as the one choice
    table : the name is the parameter table's (or the payload's) and its values are checked; False: a free
        numeric input of an analytic model (:mod:`~susp_ros.studies.functions`)
    """

    name: str
    dist: str
    params: tuple[float, ...] = ()
    choices: tuple[Any, ...] = ()
    weights: tuple[float, ...] = ()
    table: bool = True

    def __post_init__(self) -> None:
        if self.table:
            _check_name(self.name)
        if self.dist not in DISTRIBUTIONS:
            raise ConfigError(f"factor {self.name}: distribution {self.dist!r} is not one of "
                              + ", ".join(DISTRIBUTIONS))
        if self.dist in ("uniform", "normal", "lognormal") and self.table and not _is_numeric(self.name):
            raise ConfigError(f"factor {self.name} is not a number: give it a choice of values (choice:A,B)")
        if self.dist == "choice":
            self._check_choice()
        else:
            self._check_params()

    def _check_params(self) -> None:
        p = self.params
        n = self.name
        if self.dist == "uniform":
            if len(p) != 2 or not all(math.isfinite(v) for v in p):
                raise ConfigError(f"factor {n}: a uniform range is LO:HI with two finite numbers")
            if p[0] >= p[1]:
                raise ConfigError(f"factor {n}: LO {p[0]:g} >= HI {p[1]:g}; a range needs LO < HI "
                                  f"(a fixed value is {n}={p[0]:g})")
            for v in p:
                self._value_ok(v)
        elif self.dist in ("normal", "lognormal"):
            if len(p) != 2 or not all(math.isfinite(v) for v in p):
                raise ConfigError(f"factor {n}: {self.dist} takes two finite numbers")
            if p[1] <= 0:
                raise ConfigError(f"factor {n}: the {self.dist}'s {'sd' if self.dist == 'normal' else 'sigma'} "
                                  f"{p[1]:g} must be > 0 (a fixed value is {n}=VALUE)")
            if self.dist == "lognormal" and p[0] <= 0:
                raise ConfigError(f"factor {n}: the lognormal's median {p[0]:g} must be > 0")
            self._value_ok(p[0])
        elif self.dist == "const":
            if len(p) + len(self.choices) != 1:
                raise ConfigError(f"factor {n}: a fixed value is one value")
            self._value_ok(p[0] if p else self.choices[0])

    def _check_choice(self) -> None:
        n = self.name
        if not self.choices:
            raise ConfigError(f"factor {n}: a choice needs at least one value")
        if len(set(map(repr, self.choices))) != len(self.choices):
            raise ConfigError(f"factor {n}: a choice lists a value twice")
        for v in self.choices:
            self._value_ok(v)
        w = self.weights or (1.0,) * len(self.choices)
        if len(w) != len(self.choices) or not all(math.isfinite(x) and x >= 0 for x in w) or sum(w) <= 0:
            raise ConfigError(f"factor {n}: a choice's weights are one number >= 0 per value, not all 0")
        object.__setattr__(self, "weights", tuple(float(x) / sum(w) for x in w))

    def _value_ok(self, v: Any) -> None:
        if not self.table:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ConfigError(f"factor {self.name}: {v!r} is not a number")
            return
        if _is_numeric(self.name) and isinstance(v, str):
            raise ConfigError(f"factor {self.name}: {v!r} is not a number")
        why = _check_value(self.name, v)
        if why:
            raise ConfigError(f"factor {why}")

    @property
    def numeric(self) -> bool:
        """Its samples are the values themselves (else the index of a choice)."""
        return self.dist in ("uniform", "normal", "lognormal") or (self.dist == "const" and bool(self.params))

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The quantile function: unit samples ``u`` (in [0, 1]) -> this factor's numeric samples
        (a choice's: the index of the value)."""
        from scipy import stats

        u = np.asarray(u, dtype=float)
        p = self.params
        if self.dist == "uniform":
            return p[0] + u * (p[1] - p[0])
        if self.dist == "normal":
            return np.asarray(stats.norm.ppf(np.clip(u, EPS, 1 - EPS), loc=p[0], scale=p[1]))
        if self.dist == "lognormal":
            return np.asarray(p[0] * np.exp(p[1] * stats.norm.ppf(np.clip(u, EPS, 1 - EPS))))
        if self.dist == "const":
            return np.full(u.shape, p[0] if p else 0.0)
        edges = np.cumsum(self.weights)[:-1]
        return np.searchsorted(edges, u, side="right").astype(float)

    def value(self, x: float) -> Any:
        """The parameter's value of one numeric sample (a choice's value; an integer parameter rounded)."""
        if not self.numeric:
            return self.choices[int(x)]
        if self.table and self.name not in PAYLOAD_FACTORS and isinstance(_rows()[self.name].default, int) \
                and not isinstance(_rows()[self.name].default, bool):
            return int(round(float(x)))
        return float(x)

    def describe(self) -> str:
        """One line: ``name ~ distribution``."""
        p = self.params
        if self.dist == "uniform":
            return f"{self.name} ~ U({p[0]:g}, {p[1]:g})"
        if self.dist == "normal":
            return f"{self.name} ~ N({p[0]:g}, sd {p[1]:g})"
        if self.dist == "lognormal":
            return f"{self.name} ~ lognormal(median {p[0]:g}, sigma {p[1]:g})"
        if self.dist == "const":
            return f"{self.name} = {p[0] if p else self.choices[0]!r}"
        return f"{self.name} ~ choice(" + ", ".join(f"{c}: {w:.3g}" for c, w in zip(self.choices, self.weights,
                                                                                    strict=True)) + ")"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (:func:`factor_from_yaml` reads it back)."""
        d: dict[str, Any] = {"dist": self.dist}
        if self.dist == "uniform":
            d.update(lo=self.params[0], hi=self.params[1])
        elif self.dist == "normal":
            d.update(mean=self.params[0], sd=self.params[1])
        elif self.dist == "lognormal":
            d.update(median=self.params[0], sigma=self.params[1])
        elif self.dist == "const":
            d.update(value=self.params[0] if self.params else self.choices[0])
        else:
            d.update(values=list(self.choices), weights=list(self.weights))
        return d


def _number(name: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f"factor {name}: {text!r} is not a number") from None


def _scalar(name: str, text: str) -> Any:
    """A choice's or fixed value as the parameter's type (a number for a number parameter)."""
    import yaml

    from ..core.params import yaml_loader

    text = text.strip()
    if _is_numeric(name):
        return _number(name, text)
    v = yaml.load(text, Loader=yaml_loader())  # noqa: S506 - a SafeLoader subclass
    return text if v is None or isinstance(v, int | float) and not isinstance(v, bool) else v


def parse_factor(text: str) -> Factor:
    """A factor from ``NAME=SPEC`` (the ``--factor`` flag).

    SPEC is ``LO:HI`` or ``uniform:LO:HI``, ``normal:MEAN:SD``, ``lognormal:MEDIAN:SIGMA``,
    ``choice:A,B,C`` (``choice:B=0.5,C=0.3,D=0.2`` with weights) or one ``VALUE`` (fixed).

    Raises
    ------
    ConfigError
        A malformed flag, an unknown factor, a bad distribution, LO >= HI, a value the parameter refuses.
    """
    name, sep, spec = str(text).partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep or not name or not spec:
        raise ConfigError(f"--factor expects NAME=LO:HI (or NAME=normal:MEAN:SD, lognormal:MEDIAN:SIGMA, "
                          f"choice:A,B, VALUE), got {text!r}")
    _check_name(name)
    head, _, rest = spec.partition(":")
    head = head.strip().lower()
    if head in ("uniform", "normal", "lognormal"):
        parts = rest.split(":")
        if len(parts) != 2:
            raise ConfigError(f"factor {name}: {head} expects two numbers {head}:A:B, got {spec!r}")
        return Factor(name, head, tuple(_number(name, x) for x in parts))
    if head == "choice":
        values: list[Any] = []
        weights: list[float] = []
        for item in rest.split(","):
            v, eq, w = item.partition("=")
            if not v.strip():
                raise ConfigError(f"factor {name}: an empty value in {spec!r}")
            values.append(_scalar(name, v))
            if eq:
                weights.append(_number(name, w))
        if weights and len(weights) != len(values):
            raise ConfigError(f"factor {name}: give a weight to every value of the choice or to none")
        return Factor(name, "choice", choices=tuple(values), weights=tuple(weights))
    if head == "const":
        spec = rest
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 2:
            raise ConfigError(f"factor {name}: {spec!r} is not LO:HI")
        return Factor(name, "uniform", tuple(_number(name, x) for x in parts))
    v = _scalar(name, spec)
    return Factor(name, "const", (float(v),)) if isinstance(v, float) else Factor(name, "const", choices=(v,))


def factor_from_yaml(name: str, spec: Any) -> Factor:
    """A factor from a YAML entry: the flag's SPEC as a string, ``[LO, HI]``, a number (fixed), or a mapping
    ``{dist: uniform, lo:, hi:}``, ``{dist: normal, mean:, sd:}``, ``{dist: lognormal, median:, sigma:}``,
    ``{dist: choice, values: [...], weights: [...]}``, ``{dist: const, value:}``."""
    name = str(name)
    _check_name(name)
    if isinstance(spec, str):
        return parse_factor(f"{name}={spec}")
    if isinstance(spec, bool):
        return Factor(name, "const", choices=(spec,))
    if isinstance(spec, int | float):
        return Factor(name, "const", (float(spec),))
    if isinstance(spec, list | tuple):
        if len(spec) != 2:
            raise ConfigError(f"factor {name}: a range is [LO, HI], got {spec!r}")
        return Factor(name, "uniform", tuple(_yaml_number(name, v) for v in spec))
    if not isinstance(spec, Mapping):
        raise ConfigError(f"factor {name}: {spec!r} is not a distribution")
    dist = str(spec.get("dist", "uniform")).lower()
    keys = {"uniform": ("lo", "hi"), "normal": ("mean", "sd"), "lognormal": ("median", "sigma"),
            "choice": ("values",), "const": ("value",)}.get(dist)
    if keys is None:
        raise ConfigError(f"factor {name}: distribution {dist!r} is not one of {', '.join(DISTRIBUTIONS)}")
    extra = sorted(set(spec) - {"dist", "weights" if dist == "choice" else "dist", *keys})
    missing = [k for k in keys if k not in spec]
    if extra or missing:
        raise ConfigError(f"factor {name}: a {dist} has the keys {', '.join(keys)}"
                          + (f" (unknown: {', '.join(map(str, extra))})" if extra else "")
                          + (f" (missing: {', '.join(missing)})" if missing else ""))
    if dist == "choice":
        values = spec["values"]
        if not isinstance(values, list):
            raise ConfigError(f"factor {name}: a choice's values are a list")
        vals = tuple(_yaml_number(name, v) if _is_numeric(name) else v for v in values)
        w = spec.get("weights") or ()
        return Factor(name, "choice", choices=vals, weights=tuple(_yaml_number(name, x) for x in w))
    if dist == "const":
        v = spec["value"]
        return Factor(name, "const", (_yaml_number(name, v),)) if _is_numeric(name) else \
            Factor(name, "const", choices=(v,))
    return Factor(name, dist, tuple(_yaml_number(name, spec[k]) for k in keys))


def _yaml_number(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ConfigError(f"factor {name}: {v!r} is not a number")
    return float(v)


def load_factors(path: str | Path) -> list[Factor]:
    """The factors of a YAML file: a mapping ``name: spec`` (see :func:`factor_from_yaml`), at the top
    level or under ``factors:``."""
    import yaml

    from ..core.params import yaml_loader

    p = Path(path)
    try:
        data = yaml.load(p.read_text(), Loader=yaml_loader())  # noqa: S506 - a SafeLoader subclass
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the factors file: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not YAML: {str(exc).splitlines()[0]}") from None
    if isinstance(data, Mapping) and set(data) == {"factors"}:
        data = data["factors"]
    if not isinstance(data, Mapping) or not data:
        raise ConfigError(f"{p}: expected a mapping of factor names to distributions (under 'factors:')")
    out = []
    for k, v in data.items():
        try:
            out.append(factor_from_yaml(k, v))
        except ConfigError as exc:
            raise ConfigError(f"{p}: {exc}") from None
    return out


@dataclass(frozen=True)
class FactorSpace:
    """The factors of a study, in order (the columns of its samples)."""

    factors: tuple[Factor, ...]

    def __post_init__(self) -> None:
        names = [f.name for f in self.factors]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(f"factor {dup[0]} is given twice")
        if not names:
            raise ConfigError("a study needs at least one factor (--factor NAME=LO:HI or --factors FILE.yaml)")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    def __len__(self) -> int:
        return len(self.factors)

    def transform(self, U: np.ndarray) -> np.ndarray:
        """Unit-cube samples (N, d) -> numeric samples (N, d) through each factor's quantile function."""
        U = np.asarray(U, dtype=float)
        if U.ndim != 2 or U.shape[1] != len(self):
            raise ParameterError(f"unit samples must have shape (N, {len(self)}), got {U.shape}")
        return np.column_stack([f.ppf(U[:, j]) for j, f in enumerate(self.factors)])

    def values(self, x: Sequence[float]) -> dict[str, Any]:
        """One numeric sample -> {name: the parameter's value}."""
        return {f.name: f.value(v) for f, v in zip(self.factors, x, strict=True)}

    def as_dict(self) -> dict[str, Any]:
        return {f.name: f.as_dict() for f in self.factors}


def space_from(flags: Sequence[str] = (), path: str | Path | None = None) -> FactorSpace:
    """The factors of ``--factors FILE.yaml`` then the ``--factor`` flags (a flag may not repeat a name)."""
    factors = load_factors(path) if path else []
    factors += [parse_factor(t) for t in flags]
    return FactorSpace(tuple(factors))


def check_factors(space: FactorSpace, base_flat: Mapping[str, Any]) -> None:
    """Refuse a factor that would not act on the base episode (a silent no-op is a wrong study).

    Raises
    ------
    ConfigError
        A ``road.<type>.*`` factor of another road type than the study's (``road.type``, or the values of a
        ``road.type`` factor), a law parameter of another law, an ``lqr.*`` factor of an episode without the LQR.
    """
    from ..core.control import LAW_PARAMS

    types = {str(base_flat.get("road.type", "paper"))}
    for f in space.factors:
        if f.name == "road.type":
            types = {str(c) for c in f.choices}
    law = base_flat.get("law") or None
    mode = base_flat.get("mode") or ("active" if law else "passive")  # as config_from_flat reads it
    lqr_on = mode == "active" and law in (None, "lqr")
    for f in space.factors:
        head, _, rest = f.name.partition(".")
        if head == "road" and f.name != "road.type":
            kind = rest.partition(".")[0]
            if kind not in types:
                raise ConfigError(f"factor {f.name} is a key of the {kind} road; the study's road is "
                                  f"{' or '.join(sorted(types))} (--road {kind})")
        elif head == "lqr" and not lqr_on:
            raise ConfigError(f"factor {f.name} acts on the LQR of an active episode; the study's episode is "
                              + (str(mode) if law is None else f"under the {law} law")
                              + " (--mode active, or --controller lqr)")
        elif head in LAW_PARAMS and head != "lqr" and head != law:
            raise ConfigError(f"factor {f.name} is a parameter of the {head} law; the study's law is "
                              f"{law or 'none'} (--controller {head})")


# ------------------------------------------------------------------ the payload
def payload_vehicle(vehicle: Vehicle, mass: float, x: float = 0.0, y: float = 0.0) -> Vehicle:
    """The vehicle with a point mass ``mass`` (kg) on the body at ``(x, y)`` (m, forward and left of the sprung
    mass's centre of gravity, at its height).

    ``M' = M + m_p``; the centre of gravity moves forward by ``x_c = m_p x / M'``, so ``a' = a - x_c``,
    ``b' = b + x_c`` and the seat's ``xp' = xp - x_c``; about the new centre (parallel axes, a point mass
    has no inertia of its own) ``Iy' = Iy + M x_c^2 + m_p (x - x_c)^2`` and ``Ix' = Ix`` (``y = 0``).

    Raises
    ------
    ParameterError
        ``y != 0`` (the model's track is symmetric about the centre of gravity: its corners are at ``+-W``, so a
        lateral offset of the centre cannot be modelled), a negative mass, or a centre of gravity moved
        beyond an axle.
    """
    mass, x, y = float(mass), float(x), float(y)
    for name, v in (("payload.mass", mass), ("payload.x", x), ("payload.y", y)):
        why = _check_value(name, v)
        if why:
            raise ParameterError(why)
    m = vehicle.m + mass
    xc = mass * x / m
    if not -vehicle.b < xc < vehicle.a:
        raise ParameterError(f"payload.x = {x:g} m with payload.mass = {mass:g} kg moves the centre of gravity "
                             f"{xc:g} m forward, beyond an axle (a = {vehicle.a:g} m, b = {vehicle.b:g} m)")
    iy = vehicle.iy + vehicle.m * xc ** 2 + mass * (x - xc) ** 2
    return replace(vehicle, m=m, iy=iy, a=vehicle.a - xc, b=vehicle.b + xc, xp=vehicle.xp - xc)


# ------------------------------------------------------------------ a sample -> an episode
def config_from_flat(flat: Mapping[str, Any]) -> EpisodeConfig:
    """The episode of a base flat mapping: the table's ``vehicle.* road.* lqr.*`` keys
    (:func:`~susp_ros.config.episode_config_from_flat`) and the node-level keys ``mode``, ``duration``,
    ``rate``, ``controller_rate``, ``force_limit`` (0: none), ``law`` and ``<law>.<name>``."""
    from ..config import episode_config_from_flat
    from ..core.control import LAW_PARAMS
    from ..parameters import law_values

    law = flat.get("law") or None
    if law is not None and law not in LAW_PARAMS:
        raise ConfigError(f"law {law!r} is not one of {', '.join(LAW_PARAMS)}")
    for k in flat:
        head = k.split(".", 1)[0]
        if head in LAW_PARAMS and head != "lqr" and head != law:
            raise ConfigError(f"{k} is a parameter of the {head} law; the study's law is {law or 'none'} "
                              f"(--controller {head})")
    mode = flat.get("mode") or ("active" if law else "passive")
    fs = float(flat.get("rate", 1000.0))
    limit = flat.get("force_limit") or None
    rest = {k: v for k, v in flat.items() if k not in EPISODE_KEYS and not k.startswith(tuple(
        f"{name}." for name in LAW_PARAMS if name != "lqr"))}
    return episode_config_from_flat(rest, mode=mode, duration=float(flat.get("duration", 10.0)), fs=fs,
                                    controller_rate=float(flat.get("controller_rate", fs)), force_limit=limit,
                                    controller=law or "lqr",
                                    controller_params=tuple(law_values(flat, law).items()) if law else ())


def sample_design(base_design: Design, values: Mapping[str, Any]) -> Design:
    """The design of a sample: ``base_design`` with its ``design.*`` values (the others are ignored)."""
    from ..core.params import Design

    d = base_design.as_dict()
    d.update({k[len("design."):]: float(v) for k, v in values.items() if k.startswith("design.")})
    return Design(**d)


def apply(base_flat: Mapping[str, Any], base_design: Design, values: Mapping[str, Any]) -> tuple[Design, EpisodeConfig]:
    """One sample's design and episode: ``values`` (factor name -> value) over the base.

    ``design.*`` values replace the base design's variables; ``payload.*`` add the payload
    (:func:`payload_vehicle`) to the vehicle of the base and the other values; every other value replaces
    the base flat mapping's key of that name (see :func:`config_from_flat`).

    Raises
    ------
    ConfigError, ParameterError
        An unknown name, a value its parameter refuses, a payload the model cannot take.
    """
    from ..core.nonlinear import OPTION_KEYS
    from ..core.params import vehicle_from_mapping

    flat = dict(base_flat)
    payload: dict[str, float] = {}
    for k, v in values.items():
        _check_name(k)
        if k.startswith("design."):
            continue
        if k in PAYLOAD_FACTORS:
            payload[k[len("payload."):]] = float(v)
        else:
            flat[k] = v
    if payload:
        base = vehicle_from_mapping({k: v for k, v in flat.items()
                                     if k.startswith("vehicle.") and k not in OPTION_KEYS})
        veh = payload_vehicle(base, payload.get("mass", 0.0), payload.get("x", 0.0), payload.get("y", 0.0))
        flat.update({f"vehicle.{k}": v for k, v in veh.as_dict().items()})
    return sample_design(base_design, values), config_from_flat(flat)


def base_flat_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The base flat mapping of ``susp eval``'s episode flags: what
    :func:`~susp_ros.config.episode_config_from_args` reads, as the table's names, so that
    ``config_from_flat(base_flat_from_args(args))`` is its episode (the spectral method's road: ISO 8608
    class C at 20 m/s unless the files or flags give one)."""
    from ..config import _curves_from, car_option_flags, controller_from_args, road_flat
    from ..core.params import load_params_file
    from ..parameters import node_keys

    flat: dict[str, Any] = {}
    for f in getattr(args, "params_file", None) or []:
        flat.update(_curves_from(load_params_file(f), Path(f).parent))
    node_level = node_keys()  # a shared file's node settings: the flags give them, as susp eval's
    flat = {k: v for k, v in flat.items() if k not in node_level}
    flat.update(car_option_flags(args))
    spectral = getattr(args, "method", "time") == "spectral"
    flat = road_flat(args, flat, default_type="iso8608" if spectral else "paper")
    if spectral and "road.type" not in flat:
        flat["road.type"] = "iso8608"
    law, given = controller_from_args(args)
    mode = getattr(args, "mode", None) or (
        "active" if law or "active" in str(getattr(args, "design", "")) else "passive")
    flat["mode"] = mode
    # a command without one of eval's episode flags (susp optimize has no --rate ...) keeps the default
    rate = getattr(args, "rate", None)
    for key, value in (("duration", getattr(args, "duration", None)), ("rate", rate),
                       ("controller_rate", getattr(args, "controller_rate", None) or rate),
                       ("force_limit", getattr(args, "force_limit", None) or 0.0)):
        if value is not None:
            flat[key] = float(value)
    if law:
        flat["law"] = law
        flat.update({f"{law}.{k}": v for k, v in given.items()})
    return flat
