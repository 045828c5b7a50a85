"""Road inputs of the 8-DOF full-car model.

Every road gives the four wheel elevations ``Q`` (m, positive upward) and
their rates ``dQ/dt`` (m/s) as functions of time ``t`` (s).  Corner order is,
everywhere in susp_ros, on the **last** axis of every array:

====  =====  ===================
idx   name   corner
====  =====  ===================
0     Q1     front-left  (FL)
1     Q2     rear-left   (RL)
2     Q3     front-right (FR)
3     Q4     rear-right  (RR)
====  =====  ===================

The rear wheel of each side runs on the same track as the front wheel of that
side, delayed by ``tau = (a + b) / V`` where ``a`` and ``b`` are the distances
from the centre of gravity to the front and rear axle (m) and ``V`` is the
forward speed (m/s).

Profiles provided
-----------------
* :class:`PaperDoubleDepression` -- the road of the reference paper
  ("Road Profile" section): two successive 1 - cos waves, right side delayed.
* :class:`Bump`, :class:`Pothole` -- a single 1 - cos bump / pothole.
* :class:`Step` -- a step in elevation, optionally with a smooth rise.
* :class:`ISO8608Road` -- random roughness following the ISO 8608 displacement
  power spectral density, by superposition of sinusoids.
* :class:`MeasuredRoad` -- a measured profile read from CSV.

:func:`make_road` builds any of them from a configuration mapping and
:func:`sample_road` samples a road on a uniform time grid.

All rates are analytic derivatives of the elevation (never finite
differences).  All road objects are immutable.
"""
from __future__ import annotations

import csv
import dataclasses
import inspect
import math
import numbers
import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from susp_ros.errors import ConfigError, RoadFileError

if TYPE_CHECKING:
    from scipy.interpolate import PPoly

__all__ = [
    "DEFAULT_A",
    "DEFAULT_B",
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "Road",
    "PaperDoubleDepression",
    "Bump",
    "Pothole",
    "Step",
    "ISO8608Road",
    "MeasuredRoad",
    "make_road",
    "sample_road",
    "road_key_reason",
    "road_keys",
    "CSV_KEYS",
]

DEFAULT_A: float = 1.524
"""Default distance from the centre of gravity to the front axle (m)."""

DEFAULT_B: float = 1.156
"""Default distance from the centre of gravity to the rear axle (m)."""

ISO8608_N0: float = 0.1
"""Reference spatial frequency of ISO 8608, n0 = 0.1 cycle/m."""

ISO8608_CLASSES: Mapping[str, float] = MappingProxyType({
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
})
"""Geometric-mean displacement PSD Gd(n0) of each ISO 8608 class, m^3.

Values are per spatial frequency n in cycle/m at n0 = 0.1 cycle/m (one-sided
PSD, m^2 per cycle/m).  They are *not* the values per angular spatial
frequency at Omega0 = 1 rad/m (which are 16 times smaller for w = 2).
"""

_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------
def _real(owner: str, name: str, value: Any, *, positive: bool = False,
          nonnegative: bool = False, unit: str = "") -> float:
    """Return ``value`` as a finite float or raise :class:`ConfigError`."""
    where = f"{owner}.{name}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{where} must be a real number{_u(unit)}, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{where} must be finite{_u(unit)}, got {value!r}")
    if positive and not v > 0.0:
        raise ConfigError(f"{where} must be > 0{_u(unit)}, got {value!r}")
    if nonnegative and not v >= 0.0:
        raise ConfigError(f"{where} must be >= 0{_u(unit)}, got {value!r}")
    return v


def _u(unit: str) -> str:
    return f" (in {unit})" if unit else ""


def _integer(owner: str, name: str, value: Any, *, minimum: int,
             maximum: int | None = None) -> int:
    where = f"{owner}.{name}"
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok and isinstance(value, float) and math.isfinite(value) and value.is_integer():
        ok = True
    if not ok:
        raise ConfigError(f"{where} must be an integer, got {value!r}")
    v = int(value)
    if v < minimum or (maximum is not None and v > maximum):
        rng = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise ConfigError(f"{where} must be {rng}, got {value!r}")
    return v


def _choice(owner: str, name: str, value: Any, valid: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in valid:
        raise ConfigError(
            f"{owner}.{name} must be one of {', '.join(map(repr, valid))}, got {value!r}"
        )
    return value


def _set(obj: object, name: str, value: Any) -> None:
    """Assign to a frozen dataclass during ``__post_init__``."""
    object.__setattr__(obj, name, value)


def _normalise_floats(obj: object, spec: Mapping[str, dict[str, Any]]) -> None:
    owner = type(obj).__name__
    for name, kw in spec.items():
        _set(obj, name, _real(owner, name, getattr(obj, name), **kw))


def _as_time(t: Any) -> np.ndarray:
    return np.asarray(t, dtype=float)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------
# base class
# --------------------------------------------------------------------------
class Road(ABC):
    """Abstract road input of the full-car model.

    Subclasses are frozen dataclasses.  The road is a pure function of time:
    calling :meth:`sample` twice with the same times gives the same result.
    """

    @abstractmethod
    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Wheel elevations and their rates at times ``t``.

        Parameters
        ----------
        t : array_like of float
            Times, s.  Any shape (a scalar gives arrays of shape ``(4,)``).

        Returns
        -------
        q : numpy.ndarray
            Elevations Q1..Q4 (FL, RL, FR, RR), m, shape ``t.shape + (4,)``.
        qdot : numpy.ndarray
            Rates dQ/dt, m/s, same shape, analytic derivative of ``q``.
        """

    @property
    @abstractmethod
    def duration_hint(self) -> float:
        """Time, s, after which every wheel has passed the profile.

        For event roads (paper road, bump, step) the road is flat after this
        time; for random and measured roads it is the time the rear wheels
        need to reach the end of the nominal / recorded length.
        """


def _corner_delays(tau: float, right_delay: float) -> np.ndarray:
    """Delays of the four corners (FL, RL, FR, RR), s, none negative.

    ``right_delay > 0``: the right wheels follow the left ones; ``right_delay < 0``: the right
    side leads, so the *left* wheels reach the profile ``-right_delay`` later.  No wheel ever
    meets the profile before ``start_time`` (the car starts at rest on a flat road).
    """
    left, right = max(0.0, -right_delay), max(0.0, right_delay)
    return np.array([left, left + tau, right, right + tau])


def _event_sample(t: Any, tau: float, right_delay: float,
                  track: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate a single-track time profile on all four corners.

    ``track(s)`` returns the elevation and rate of the front-left wheel at
    times ``s``; the other corners are the same profile delayed.
    """
    tt = _as_time(t)
    s = tt[..., None] - _corner_delays(tau, right_delay)
    return track(s)


def _cosine_wave(s: np.ndarray, amplitude: float, period: float,
                 cycles: float) -> tuple[np.ndarray, np.ndarray]:
    """``amplitude/2 (1 - cos(2 pi s / period))`` on ``0 <= s <= cycles*period``.

    Zero elsewhere.  Returns the value and its analytic time derivative (the
    derivative is continuous at both ends).
    """
    omega = _TWO_PI / period
    inside = (s >= 0.0) & (s <= cycles * period)
    phase = omega * np.where(inside, s, 0.0)
    q = np.where(inside, 0.5 * amplitude * (1.0 - np.cos(phase)), 0.0)
    qd = np.where(inside, 0.5 * amplitude * omega * np.sin(phase), 0.0)
    return q, qd


# --------------------------------------------------------------------------
# paper road
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class PaperDoubleDepression(Road):
    """Road of the reference paper: two successive 1 - cos waves.

    Front-left wheel::

        Q1(t) = sign * h/2 * (1 - cos(w (t - t0)))   for t0 <= t <= t0 + 2 lambda / V
        Q1(t) = 0                                    otherwise,   w = 2 pi V / lambda

    and ``Q2(t) = Q1(t - tau)`` with ``tau = (a + b) / V``,
    ``Q3(t) = Q1(t - right_delay)``, ``Q4(t) = Q2(t - right_delay)``.  A negative
    ``right_delay`` means the right side leads: then ``Q3, Q4`` start at ``t0`` and
    ``Q1, Q2`` are delayed by ``-right_delay`` instead (no wheel starts inside a wave).

    The paper calls the two waves "depressions" of depth ``h`` but prints the
    positive-elevation formula above; ``sign = +1`` (default) reproduces the
    printed formula (two bumps of height ``h``), ``sign = -1`` gives true
    depressions of depth ``h``.

    Parameters
    ----------
    h : float
        Peak-to-trough amplitude of each wave, m (paper: 0.05).
    wavelength : float
        Length ``lambda`` of each wave, m (paper: 20).
    speed : float
        Forward speed ``V``, m/s (paper: 20).
    right_delay : float
        Delay of the right wheels relative to the left ones, s (paper: 0.2); negative: the
        right wheels lead and the left ones follow by ``-right_delay``.
    a, b : float
        Distances from the centre of gravity to the front / rear axle, m.
    start_time : float
        Time ``t0`` (>= 0) at which the leading front wheel enters the first wave, s.
    sign : float
        +1 (printed formula, elevation up) or -1 (true depressions).
    """

    h: float = 0.05
    wavelength: float = 20.0
    speed: float = 20.0
    right_delay: float = 0.2
    a: float = DEFAULT_A
    b: float = DEFAULT_B
    start_time: float = 0.0
    sign: float = 1.0

    def __post_init__(self) -> None:
        _normalise_floats(self, {
            "h": {"unit": "m"},
            "wavelength": {"positive": True, "unit": "m"},
            "speed": {"positive": True, "unit": "m/s"},
            "right_delay": {"unit": "s"},
            "a": {"nonnegative": True, "unit": "m"},
            "b": {"nonnegative": True, "unit": "m"},
            "start_time": {"nonnegative": True, "unit": "s"},
            "sign": {},
        })
        if self.sign not in (1.0, -1.0):
            raise ConfigError(f"PaperDoubleDepression.sign must be +1 or -1, got {self.sign!r}")

    @property
    def tau(self) -> float:
        """Front-to-rear delay ``(a + b) / V``, s."""
        return (self.a + self.b) / self.speed

    @property
    def omega(self) -> float:
        """Forcing frequency ``w = 2 pi V / lambda``, rad/s."""
        return _TWO_PI * self.speed / self.wavelength

    @property
    def duration_hint(self) -> float:
        return (self.start_time + 2.0 * self.wavelength / self.speed
                + abs(self.right_delay) + self.tau)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        period = self.wavelength / self.speed
        return _event_sample(
            t, self.tau, self.right_delay,
            lambda s: _cosine_wave(s - self.start_time, self.sign * self.h, period, 2.0),
        )


# --------------------------------------------------------------------------
# bump, pothole, step
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Bump(Road):
    """A single 1 - cos bump (negative ``height``: a pothole).

    Front-left wheel, with ``s = t - start_time`` and ``T = length / V``::

        Q1 = height/2 * (1 - cos(2 pi s / T))   for 0 <= s <= T,  else 0

    Rear wheels are delayed by ``(a + b) / V``, right wheels by
    ``right_delay``.

    Parameters
    ----------
    height : float
        Peak elevation, m (negative for a pothole).
    length : float
        Length of the bump along the road, m.
    speed : float
        Forward speed, m/s.
    start_time : float
        Time the front-left wheel reaches the bump, s.
    right_delay : float
        Delay of the right wheels, s (0: both sides hit together; negative: the left wheels
        follow by ``-right_delay``).
    a, b : float
        CG to front / rear axle distances, m.
    """

    height: float
    length: float
    speed: float = 20.0
    start_time: float = 0.0
    right_delay: float = 0.0
    a: float = DEFAULT_A
    b: float = DEFAULT_B

    def __post_init__(self) -> None:
        _normalise_floats(self, {
            "height": {"unit": "m"},
            "length": {"positive": True, "unit": "m"},
            "speed": {"positive": True, "unit": "m/s"},
            "start_time": {"nonnegative": True, "unit": "s"},
            "right_delay": {"unit": "s"},
            "a": {"nonnegative": True, "unit": "m"},
            "b": {"nonnegative": True, "unit": "m"},
        })

    @property
    def tau(self) -> float:
        """Front-to-rear delay ``(a + b) / V``, s."""
        return (self.a + self.b) / self.speed

    @property
    def duration_hint(self) -> float:
        return (self.start_time + self.length / self.speed
                + abs(self.right_delay) + self.tau)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        period = self.length / self.speed
        return _event_sample(
            t, self.tau, self.right_delay,
            lambda s: _cosine_wave(s - self.start_time, self.height, period, 1.0),
        )


@dataclass(frozen=True)
class Pothole(Road):
    """A single 1 - cos pothole of positive ``depth`` (m).

    Convenience for ``Bump(height=-depth, length, ...)``: the front-left
    elevation is ``-depth/2 (1 - cos(2 pi s V / length))`` for
    ``0 <= s = t - start_time <= length / V``.  See :class:`Bump` for the
    parameters.
    """

    depth: float
    length: float
    speed: float = 20.0
    start_time: float = 0.0
    right_delay: float = 0.0
    a: float = DEFAULT_A
    b: float = DEFAULT_B

    _bump: Bump = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _normalise_floats(self, {
            "depth": {"positive": True, "unit": "m"},
            "length": {"positive": True, "unit": "m"},
            "speed": {"positive": True, "unit": "m/s"},
            "start_time": {"nonnegative": True, "unit": "s"},
            "right_delay": {"unit": "s"},
            "a": {"nonnegative": True, "unit": "m"},
            "b": {"nonnegative": True, "unit": "m"},
        })
        _set(self, "_bump", Bump(-self.depth, self.length, self.speed, self.start_time,
                                 self.right_delay, self.a, self.b))

    @property
    def height(self) -> float:
        """Signed peak elevation, ``-depth``, m."""
        return -self.depth

    @property
    def tau(self) -> float:
        """Front-to-rear delay ``(a + b) / V``, s."""
        return self._bump.tau

    @property
    def duration_hint(self) -> float:
        return self._bump.duration_hint

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._bump.sample(t)


@dataclass(frozen=True)
class Step(Road):
    """A step of ``height`` (m) in road elevation.

    With ``rise_length == 0`` (default) the front-left elevation is the
    Heaviside step ``Q1 = height`` for ``t >= start_time`` and 0 before; the
    rate is then 0 almost everywhere (the Dirac impulse at the step is not
    represented: ``qdot`` is returned as 0 at every time, including the step
    instant).  With ``rise_length > 0`` the elevation rises as a half cosine
    over ``rise_length`` metres::

        Q1 = height/2 * (1 - cos(pi s / T_r)),  0 <= s <= T_r = rise_length / V

    so the rate is finite and continuous.  Rear wheels are delayed by
    ``(a + b) / V``, right wheels by ``right_delay``.

    Parameters
    ----------
    height : float
        Step height, m (negative for a step down).
    speed : float
        Forward speed, m/s.
    start_time : float
        Time the front-left wheel reaches the step, s.
    rise_length : float
        Length of the smooth rise, m (0: ideal step).
    right_delay : float
        Delay of the right wheels, s.
    a, b : float
        CG to front / rear axle distances, m.
    """

    height: float
    speed: float = 20.0
    start_time: float = 0.0
    rise_length: float = 0.0
    right_delay: float = 0.0
    a: float = DEFAULT_A
    b: float = DEFAULT_B

    def __post_init__(self) -> None:
        _normalise_floats(self, {
            "height": {"unit": "m"},
            "speed": {"positive": True, "unit": "m/s"},
            "start_time": {"nonnegative": True, "unit": "s"},
            "rise_length": {"nonnegative": True, "unit": "m"},
            "right_delay": {"unit": "s"},
            "a": {"nonnegative": True, "unit": "m"},
            "b": {"nonnegative": True, "unit": "m"},
        })

    @property
    def tau(self) -> float:
        """Front-to-rear delay ``(a + b) / V``, s."""
        return (self.a + self.b) / self.speed

    @property
    def duration_hint(self) -> float:
        return (self.start_time + self.rise_length / self.speed
                + abs(self.right_delay) + self.tau)

    def _track(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = s - self.start_time
        if self.rise_length == 0.0:
            q = np.where(s >= 0.0, self.height, 0.0)
            return q, np.zeros_like(q)
        tr = self.rise_length / self.speed
        rising = (s >= 0.0) & (s <= tr)
        phase = (math.pi / tr) * np.where(rising, s, 0.0)
        q = np.where(s > tr, self.height,
                     np.where(rising, 0.5 * self.height * (1.0 - np.cos(phase)), 0.0))
        qd = np.where(rising, 0.5 * self.height * (math.pi / tr) * np.sin(phase), 0.0)
        return q, qd

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _event_sample(t, self.tau, self.right_delay, self._track)


# --------------------------------------------------------------------------
# ISO 8608 random road
# --------------------------------------------------------------------------
_UNIFORM_MIN_POINTS = 64
_CHUNK_ELEMENTS = 1 << 20


def _uniform_step(x: np.ndarray) -> float | None:
    """Return the step if ``x`` is (to rounding) an arithmetic progression."""
    n = x.size
    if n < _UNIFORM_MIN_POINTS:
        return None
    dx = (x[-1] - x[0]) / (n - 1)
    if not math.isfinite(dx) or dx == 0.0:
        return None
    scale = max(1.0, float(np.max(np.abs(x))))
    dev = np.max(np.abs(x - (x[0] + dx * np.arange(n))))
    if not dev <= 1e-12 * scale:
        return None
    return float(dx)


def _sinusoid_sums(x: np.ndarray, n: np.ndarray, coef: np.ndarray,
                   use_imag: np.ndarray) -> np.ndarray:
    """Real parts of complex exponential sums.

    Computes, for every position ``x_j`` and column ``s``::

        F_js = Im(sum_k coef[k, s] exp(i 2 pi n_k x_j))   if use_imag[s]
        F_js = Re(sum_k coef[k, s] exp(i 2 pi n_k x_j))   otherwise

    exactly (to floating-point rounding).  Uniformly spaced ``x`` use a
    block factorisation ``x_j = x_0 + (B p + r) dx`` so that only
    ``O((N/B + B) K)`` complex exponentials are needed and the sum becomes a
    real matrix product; other ``x`` are evaluated directly in chunks.

    Parameters
    ----------
    x : (N,) float array, positions, m
    n : (K,) float array, spatial frequencies, cycle/m
    coef : (K, S) complex array
    use_imag : (S,) bool array

    Returns
    -------
    (N, S) float array
    """
    N = x.size
    K, S = coef.shape
    if N == 0:
        return np.empty((0, S))
    dx = _uniform_step(x)
    if dx is None:
        out = np.empty((N, S))
        chunk = max(1, _CHUNK_ELEMENTS // K)
        # Im(c e) = c_r sin + c_i cos ; Re(c e) = c_r cos - c_i sin
        ws = np.where(use_imag, coef.real, -coef.imag)   # weight of sin
        wc = np.where(use_imag, coef.imag, coef.real)    # weight of cos
        for i in range(0, N, chunk):
            th = np.multiply.outer(x[i:i + chunk], _TWO_PI * n)
            out[i:i + chunk] = np.sin(th) @ ws + np.cos(th) @ wc
        return out

    B = max(1, int(math.ceil(math.sqrt(N))))
    n_blocks = -(-N // B)
    w = _TWO_PI * n
    th_r = np.multiply.outer(dx * np.arange(B), w)
    right = np.concatenate([np.cos(th_r), np.sin(th_r)], axis=1).T   # (2K, B)
    # With P = Pc + i Ps = exp(i w X_p) and E = R_c + i R_s = exp(i w r dx):
    #   Im(c P E) = [Im(cP), Re(cP)] . [R_c; R_s],  Re(c P E) = [Re(cP), -Im(cP)] . [R_c; R_s]
    # and Re(cP) = c_r Pc - c_i Ps, Im(cP) = c_i Pc + c_r Ps, so every row of the
    # left factor is [Pc, Pc] * u_s + [Ps, Ps] * v_s with fixed vectors u_s, v_s.
    cr, ci = coef.real.T, coef.imag.T                                  # (S, K)
    u = np.where(use_imag[:, None], np.concatenate([ci, cr], axis=1),
                 np.concatenate([cr, -ci], axis=1))                    # (S, 2K)
    v = np.where(use_imag[:, None], np.concatenate([cr, -ci], axis=1),
                 np.concatenate([-ci, -cr], axis=1))                   # (S, 2K)
    p_chunk = max(1, _CHUNK_ELEMENTS // (S * K))
    full = np.empty((n_blocks * B, S))
    for p0 in range(0, n_blocks, p_chunk):
        p = np.arange(p0, min(n_blocks, p0 + p_chunk))
        th_p = np.multiply.outer(x[0] + (B * dx) * p, w)
        pc, ps = np.cos(th_p), np.sin(th_p)
        pc2 = np.concatenate([pc, pc], axis=1)[:, None, :]              # (np, 1, 2K)
        ps2 = np.concatenate([ps, ps], axis=1)[:, None, :]
        left = pc2 * u[None] + ps2 * v[None]                           # (np, S, 2K)
        blk = left.reshape(-1, 2 * K) @ right                          # (np*S, B)
        blk = blk.reshape(p.size, S, B).transpose(0, 2, 1)             # (np, B, S)
        full[p0 * B:(p0 + p.size) * B] = blk.reshape(-1, S)
    return full[:N]


@dataclass(frozen=True)
class ISO8608Road(Road):
    """Random road roughness following ISO 8608.

    Each track (left, right) is an independent realisation of the one-sided
    displacement PSD::

        Gd(n) = Gd(n0) * (n / n0) ** (-waviness),   n0 = 0.1 cycle/m

    with ``Gd(n0)`` the geometric mean of the class (:data:`ISO8608_CLASSES`,
    e.g. class C: 256e-6 m^3), generated by superposition of sinusoids::

        z(x) = sum_k A_k sin(2 pi n_k x + phi_k)

    The band ``[n_min, n_max]`` is divided into ``n_components`` sub-bands
    (logarithmic or linear spacing).  Each sub-band ``[e_k, e_k+1]`` holds one
    sinusoid whose power ``A_k**2 / 2`` equals the exact integral of ``Gd``
    over the sub-band, at a frequency ``n_k`` drawn uniformly inside it
    (this frequency jitter prevents periodicity), with a uniform random
    phase.  The mean square of the profile therefore equals
    ``integral of Gd over [n_min, n_max]`` exactly.  Left and right tracks
    draw their own frequencies and phases and are independent.

    Random numbers come from ``numpy.random.default_rng(seed)`` in this
    order: left jitter, left phases, right jitter, right phases (each
    ``n_components`` values).

    The front axle is at ``x = V t``; the rear wheel of each side follows
    its front wheel at ``x - (a + b)``, i.e. delayed by ``(a + b) / V``.
    The profile is defined for every ``x`` (so also for the rear wheels at
    ``t < (a+b)/V``); ``length`` only sets :attr:`duration_hint`.  With
    ``fade_in > 0`` the profile is multiplied by a half-cosine window rising
    from 0 at ``x = 0`` to 1 at ``x = fade_in`` (and is 0 for ``x < 0``), so
    the simulation can start from a flat road.  ``q`` and ``qdot`` are exact:
    ``qdot = V dz/dx`` analytically.

    Parameters
    ----------
    road_class : str
        ISO 8608 class "A" .. "H" (case-insensitive).
    speed : float
        Forward speed V, m/s.
    length : float
        Nominal road length, m (sets ``duration_hint = (length + a + b) / V``).
    seed : int or None
        Seed of ``numpy.random.default_rng``; ``None`` draws fresh entropy.
    n_min, n_max : float
        Spatial frequency band, cycle/m (default 0.011 .. 2.83, the range of
        ISO 8608 octave bands).
    n_components : int
        Number of sinusoids per track (default 1000, so 2000 in total).
    spacing : {"log", "linear"}
        Sub-band spacing; "linear" gives a constant ``dn = (n_max - n_min) /
        n_components``.
    waviness : float
        Exponent w of the PSD (ISO 8608: 2).
    fade_in : float
        Length of the fade-in window, m (0: none).
    a, b : float
        CG to front / rear axle distances, m.
    """

    road_class: str = "C"
    speed: float = 20.0
    length: float = 1000.0
    seed: int | None = 0
    n_min: float = 0.011
    n_max: float = 2.83
    n_components: int = 1000
    spacing: str = "log"
    waviness: float = 2.0
    fade_in: float = 0.0
    a: float = DEFAULT_A
    b: float = DEFAULT_B

    _n: np.ndarray = field(init=False, repr=False, compare=False)
    _amp: np.ndarray = field(init=False, repr=False, compare=False)
    _phase: np.ndarray = field(init=False, repr=False, compare=False)

    MAX_COMPONENTS: ClassVar[int] = 20000

    def __post_init__(self) -> None:
        cls = self.road_class.strip().upper() if isinstance(self.road_class, str) else None
        if cls not in ISO8608_CLASSES:
            raise ConfigError(
                f"ISO8608Road.road_class must be one of {', '.join(ISO8608_CLASSES)}, "
                f"got {self.road_class!r}"
            )
        _set(self, "road_class", cls)
        _normalise_floats(self, {
            "speed": {"positive": True, "unit": "m/s"},
            "length": {"positive": True, "unit": "m"},
            "n_min": {"positive": True, "unit": "cycle/m"},
            "n_max": {"positive": True, "unit": "cycle/m"},
            "waviness": {"positive": True},
            "fade_in": {"nonnegative": True, "unit": "m"},
            "a": {"nonnegative": True, "unit": "m"},
            "b": {"nonnegative": True, "unit": "m"},
        })
        if not self.n_max > self.n_min:
            raise ConfigError(
                f"ISO8608Road.n_max must be > n_min = {self.n_min!r}, got {self.n_max!r}"
            )
        _set(self, "n_components", _integer("ISO8608Road", "n_components", self.n_components,
                                            minimum=1, maximum=self.MAX_COMPONENTS))
        _choice("ISO8608Road", "spacing", self.spacing, ("log", "linear"))
        if self.seed is not None:
            _set(self, "seed", _integer("ISO8608Road", "seed", self.seed, minimum=0))

        K = self.n_components
        if self.spacing == "log":
            edges = np.geomspace(self.n_min, self.n_max, K + 1)
        else:
            edges = np.linspace(self.n_min, self.n_max, K + 1)
        edges[0], edges[-1] = self.n_min, self.n_max
        power = self._band_integral(edges[:-1], edges[1:])       # m^2 per band
        amp = np.sqrt(2.0 * power)
        rng = np.random.default_rng(self.seed)
        n_tracks, ph_tracks = [], []
        for _ in range(2):                                       # left, right
            u = rng.random(K)
            n_tracks.append(edges[:-1] + u * np.diff(edges))
            ph_tracks.append(rng.uniform(0.0, _TWO_PI, K))
        _set(self, "_n", _readonly(np.stack(n_tracks)))
        _set(self, "_amp", _readonly(amp))
        _set(self, "_phase", _readonly(np.stack(ph_tracks)))

    # -- spectral description ---------------------------------------------
    @property
    def gd_n0(self) -> float:
        """Gd(n0) of the class, m^3 (per cycle/m at n0 = 0.1 cycle/m)."""
        return ISO8608_CLASSES[self.road_class]

    def psd(self, n: np.ndarray) -> np.ndarray:
        """Target one-sided displacement PSD Gd(n), m^3, at ``n`` (cycle/m)."""
        n = np.asarray(n, dtype=float)
        return self.gd_n0 * (n / ISO8608_N0) ** (-self.waviness)

    def _band_integral(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        w = self.waviness
        c = self.gd_n0 * ISO8608_N0 ** w
        if w == 1.0:
            return c * np.log(hi / lo)
        return c * (hi ** (1.0 - w) - lo ** (1.0 - w)) / (1.0 - w)

    @property
    def variance(self) -> float:
        """Mean square elevation of each track, m^2 (integral of Gd over the band)."""
        return float(self._band_integral(np.array(self.n_min), np.array(self.n_max)))

    @property
    def components(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(n, amplitude, phase)``: frequencies (2, K) cycle/m, amplitudes (K,) m,
        phases (2, K) rad; row 0 left track, row 1 right track (read-only)."""
        return self._n, self._amp, self._phase

    @property
    def tau(self) -> float:
        """Front-to-rear delay ``(a + b) / V``, s."""
        return (self.a + self.b) / self.speed

    @property
    def duration_hint(self) -> float:
        return (self.length + self.a + self.b) / self.speed

    # -- evaluation ---------------------------------------------------------
    def _window(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        L = self.fade_in
        inside = (x >= 0.0) & (x <= L)
        ph = (math.pi / L) * np.where(inside, x, 0.0)
        w = np.where(x > L, 1.0, np.where(inside, 0.5 * (1.0 - np.cos(ph)), 0.0))
        dw = np.where(inside, 0.5 * (math.pi / L) * np.sin(ph), 0.0)
        return w, dw

    def _track_columns(self, x: np.ndarray, side: int, offsets: tuple[float, ...]
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Elevation and slope of track ``side`` at ``x - offset`` for each offset.

        Returns two arrays of shape (N, len(offsets)): z (m) and dz/dx (-).
        """
        n = self._n[side]
        c = self._amp * np.exp(1j * self._phase[side])
        cols = [c * np.exp(-1j * _TWO_PI * n * off) for off in offsets]
        coef = np.stack(cols + [(_TWO_PI * n) * cc for cc in cols], axis=1)
        m = len(offsets)
        use_imag = np.array([True] * m + [False] * m)
        F = _sinusoid_sums(x, n, coef, use_imag)
        z, dz = F[:, :m], F[:, m:]
        if self.fade_in > 0.0:
            xs = x[:, None] - np.asarray(offsets)[None, :]
            w, dw = self._window(xs)
            z, dz = w * z, w * dz + dw * z
        return z, dz

    def profile(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Track elevations and slopes at road positions ``x``.

        Parameters
        ----------
        x : array_like of float
            Positions along the road, m.

        Returns
        -------
        z : numpy.ndarray
            Elevation of (left, right) track, m, shape ``x.shape + (2,)``.
        dzdx : numpy.ndarray
            Analytic slope dz/dx (dimensionless), same shape.
        """
        xx = np.asarray(x, dtype=float)
        flat = xx.reshape(-1)
        zs, ds = [], []
        for side in (0, 1):
            z, dz = self._track_columns(flat, side, (0.0,))
            zs.append(z[:, 0])
            ds.append(dz[:, 0])
        return (np.stack(zs, axis=-1).reshape(xx.shape + (2,)),
                np.stack(ds, axis=-1).reshape(xx.shape + (2,)))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tt = _as_time(t)
        x = self.speed * tt.reshape(-1)
        wb = self.a + self.b
        q = np.empty((x.size, 4))
        qd = np.empty((x.size, 4))
        for side, (front, rear) in ((0, (0, 1)), (1, (2, 3))):
            z, dz = self._track_columns(x, side, (0.0, wb))
            q[:, front], q[:, rear] = z[:, 0], z[:, 1]
            qd[:, front], qd[:, rear] = self.speed * dz[:, 0], self.speed * dz[:, 1]
        return q.reshape(tt.shape + (4,)), qd.reshape(tt.shape + (4,))


# --------------------------------------------------------------------------
# measured road
# --------------------------------------------------------------------------
def _linear_ppoly(x: np.ndarray, y: np.ndarray) -> PPoly:
    from scipy.interpolate import PPoly  # on first use: most roads need no interpolation

    slope = np.diff(y, axis=0) / np.diff(x)[:, None]
    return PPoly(np.stack([slope, y[:-1]]), x, extrapolate=False)


@dataclass(frozen=True, eq=False)
class MeasuredRoad(Road):
    """A measured road profile interpolated along the road.

    The front axle is at road position ``x(t) = x[0] + V (t - start_time)``
    (so it enters the record at ``start_time``), the rear axle at
    ``x(t) - (a + b)``.  Between samples the profile is interpolated
    piecewise linearly (``method="linear"``, rate piecewise constant) or by a
    not-a-knot cubic spline (``method="cubic"``, rate from the spline's
    analytic derivative).  Outside the record the elevation is 0
    (``outside="zero"``; this jumps if the record does not start and end at
    0) or holds the first / last value (``outside="hold"``); the rate is 0
    there.

    Use :meth:`from_csv` to read a file.

    Parameters
    ----------
    x : numpy.ndarray
        Strictly increasing road positions, m, shape (N,), N >= 2.
    left, right : numpy.ndarray
        Elevation of the left / right track, m, shape (N,).
    speed : float
        Forward speed, m/s.
    a, b : float
        CG to front / rear axle distances, m.
    method : {"cubic", "linear"}
        Interpolation.
    outside : {"zero", "hold"}
        Value outside the record.
    start_time : float
        Time the front axle reaches ``x[0]``, s.
    source : str
        Where the data came from (file name), for messages.
    """

    x: np.ndarray = field(repr=False)
    left: np.ndarray = field(repr=False)
    right: np.ndarray = field(repr=False)
    speed: float = 20.0
    a: float = DEFAULT_A
    b: float = DEFAULT_B
    method: str = "cubic"
    outside: str = "zero"
    start_time: float = 0.0
    source: str = "<array>"

    _interp: PPoly = field(init=False, repr=False, compare=False)
    _deriv: PPoly = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _normalise_floats(self, {
            "speed": {"positive": True, "unit": "m/s"},
            "a": {"nonnegative": True, "unit": "m"},
            "b": {"nonnegative": True, "unit": "m"},
            "start_time": {"nonnegative": True, "unit": "s"},
        })
        _choice("MeasuredRoad", "method", self.method, ("cubic", "linear"))
        _choice("MeasuredRoad", "outside", self.outside, ("zero", "hold"))
        arrs = {}
        for name in ("x", "left", "right"):
            v = np.array(getattr(self, name), dtype=float)
            if v.ndim != 1 or not np.all(np.isfinite(v)):
                raise ConfigError(f"MeasuredRoad.{name} must be a 1-D array of finite values")
            arrs[name] = v
        if arrs["x"].size < 2 or not (arrs["left"].size == arrs["right"].size == arrs["x"].size):
            raise ConfigError("MeasuredRoad.x, left and right must have the same length >= 2")
        if not np.all(np.diff(arrs["x"]) > 0.0):
            raise ConfigError("MeasuredRoad.x must be strictly increasing")
        for name, v in arrs.items():
            _set(self, name, _readonly(v))
        y = np.stack([self.left, self.right], axis=1)
        if self.method == "cubic":
            from scipy.interpolate import CubicSpline  # on first use (only measured roads need it)

            spl: PPoly = CubicSpline(self.x, y, axis=0, extrapolate=False)
        else:
            spl = _linear_ppoly(self.x, y)
        _set(self, "_interp", spl)
        _set(self, "_deriv", spl.derivative())

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], speed: float = 20.0,
                 a: float = DEFAULT_A, b: float = DEFAULT_B, *,
                 method: str = "cubic", outside: str = "zero",
                 start_time: float = 0.0) -> MeasuredRoad:
        """Read a profile from a CSV file.

        The file has a header row naming the columns (case-insensitive,
        surrounding spaces ignored) followed by one row per sample.  Required
        columns: ``x`` (m, strictly increasing) and either ``left`` and
        ``right`` (m) or ``z`` (m, used for both tracks).  Other columns are
        ignored.  Empty lines and lines starting with ``#`` are skipped.

        Parameters
        ----------
        path : str or os.PathLike
            CSV file.
        speed, a, b, method, outside, start_time
            See :class:`MeasuredRoad`.

        Returns
        -------
        MeasuredRoad

        Raises
        ------
        RoadFileError
            If the file cannot be read or is malformed (missing column,
            non-numeric or non-finite cell, wrong number of cells,
            non-increasing ``x``, fewer than 2 data rows); the message names
            the file and the line number.
        ConfigError
            If a parameter is invalid.
        """
        name = os.fspath(path)
        x, left, right = _read_profile_csv(name)
        return cls(x=x, left=left, right=right, speed=speed, a=a, b=b, method=method,
                   outside=outside, start_time=start_time, source=name)

    @property
    def tau(self) -> float:
        """Front-to-rear delay ``(a + b) / V``, s."""
        return (self.a + self.b) / self.speed

    @property
    def duration_hint(self) -> float:
        return self.start_time + (self.x[-1] - self.x[0] + self.a + self.b) / self.speed

    def profile(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Track elevations and slopes at road positions ``x``.

        Returns ``(z, dzdx)``, each of shape ``x.shape + (2,)`` (left, right),
        z in m, dz/dx dimensionless.
        """
        xx = np.asarray(x, dtype=float)
        x0, x1 = self.x[0], self.x[-1]
        inside = (xx >= x0) & (xx <= x1)
        xc = np.clip(xx, x0, x1)
        z = self._interp(xc)
        dz = self._deriv(xc)
        ins = inside[..., None]
        if self.outside == "zero":
            z = np.where(ins, z, 0.0)
        else:
            z = np.where(ins, z, np.where((xx < x0)[..., None], self._interp(x0), self._interp(x1)))
        dz = np.where(ins, dz, 0.0)
        return z, dz

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tt = _as_time(t)
        xf = self.x[0] + self.speed * (tt - self.start_time)
        z, dz = self.profile(np.stack([xf, xf - (self.a + self.b)], axis=-1))
        # z[..., axle, side] -> corners FL, RL, FR, RR = (f,L), (r,L), (f,R), (r,R)
        q = np.stack([z[..., 0, 0], z[..., 1, 0], z[..., 0, 1], z[..., 1, 1]], axis=-1)
        qd = self.speed * np.stack([dz[..., 0, 0], dz[..., 1, 0], dz[..., 0, 1], dz[..., 1, 1]],
                                   axis=-1)
        return q, qd


def _read_profile_csv(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    def fail(line: int | None, msg: str) -> RoadFileError:
        where = f"{name}, line {line}" if line is not None else name
        return RoadFileError(f"{where}: {msg}")

    try:
        fh = open(name, newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise fail(None, f"cannot open road profile file ({exc.strerror or exc})") from exc
    with fh:
        reader = csv.reader(fh)
        header: list[str] | None = None
        header_line = 0
        rows: list[tuple[int, list[str]]] = []
        try:
            for row in reader:
                line = reader.line_num
                if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
                    continue
                if header is None:
                    header, header_line = [c.strip().lower() for c in row], line
                else:
                    rows.append((line, row))
        except (csv.Error, UnicodeDecodeError) as exc:
            raise fail(reader.line_num + 1, f"unreadable CSV ({exc})") from exc
        last_line = reader.line_num

    if header is None:
        raise fail(max(1, last_line), "empty file: expected a header row with columns "
                   "'x' and 'left','right' (or 'z')")
    dup = sorted({c for c in header if header.count(c) > 1 and c})
    if dup:
        raise fail(header_line, f"duplicate column(s) {', '.join(dup)} in header")
    if "x" not in header:
        raise fail(header_line, f"missing column 'x' in header {header}")
    has_lr = "left" in header or "right" in header
    if has_lr and "z" in header:
        raise fail(header_line, "give either 'left' and 'right' or 'z', not both")
    if has_lr:
        for c in ("left", "right"):
            if c not in header:
                raise fail(header_line, f"missing column {c!r} in header {header}")
        wanted = ("x", "left", "right")
    elif "z" in header:
        wanted = ("x", "z", "z")
    else:
        raise fail(header_line, f"missing columns 'left','right' (or 'z') in header {header}")
    idx = [header.index(c) for c in wanted]

    if len(rows) < 2:
        line = rows[-1][0] if rows else header_line
        raise fail(line, f"fewer than 2 data rows (found {len(rows)})")
    data = np.empty((len(rows), 3))
    for i, (line, row) in enumerate(rows):
        if len(row) != len(header):
            raise fail(line, f"expected {len(header)} cells, found {len(row)}")
        for j, (col, k) in enumerate(zip(wanted, idx)):
            cell = row[k].strip()
            try:
                v = float(cell)
            except ValueError:
                raise fail(line, f"column {col!r}: non-numeric value {cell!r}") from None
            if not math.isfinite(v):
                raise fail(line, f"column {col!r}: non-finite value {cell!r}")
            data[i, j] = v
        if i > 0 and not data[i, 0] > data[i - 1, 0]:
            raise fail(line, f"x must be strictly increasing: x = {data[i, 0]!r} after "
                             f"{data[i - 1, 0]!r} (line {rows[i - 1][0]})")
    return data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy()


# --------------------------------------------------------------------------
# factory and sampling
# --------------------------------------------------------------------------
def _csv_factory(*, path: str | os.PathLike[str], speed: float = 20.0, a: float = DEFAULT_A,
                 b: float = DEFAULT_B, method: str = "cubic", outside: str = "zero",
                 start_time: float = 0.0) -> MeasuredRoad:
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(f"csv road: 'path' must be a file path, got {path!r}")
    return MeasuredRoad.from_csv(path, speed, a, b, method=method, outside=outside,
                                 start_time=start_time)


_FACTORIES: dict[str, Callable[..., Road]] = {
    "paper": PaperDoubleDepression,
    "bump": Bump,
    "pothole": Pothole,
    "step": Step,
    "iso8608": ISO8608Road,
    "csv": _csv_factory,
}


def _parameters(factory: Callable[..., Road]) -> tuple[list[str], list[str]]:
    """(all keys, required keys) of a factory, excluding the axle distances."""
    if dataclasses.is_dataclass(factory):
        fs = [f for f in dataclasses.fields(factory) if f.init]
        names = [f.name for f in fs]
        required = [f.name for f in fs if f.default is dataclasses.MISSING
                    and f.default_factory is dataclasses.MISSING]
    else:
        ps = inspect.signature(factory).parameters.values()
        names = [p.name for p in ps]
        required = [p.name for p in ps if p.default is inspect.Parameter.empty]
    names = [n for n in names if n not in ("a", "b")]
    required = [n for n in required if n not in ("a", "b")]
    return names, required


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
    valid_types = ", ".join(sorted(_FACTORIES))
    if "type" not in spec:
        raise ConfigError(f"road spec has no 'type' key; valid types: {valid_types}")
    kind = spec["type"]
    if not isinstance(kind, str) or kind not in _FACTORIES:
        raise ConfigError(f"unknown road type {kind!r}; valid types: {valid_types}")
    factory = _FACTORIES[kind]
    names, required = _parameters(factory)
    params = {k: v for k, v in spec.items() if k != "type"}
    for key in params:
        if key in ("a", "b"):
            raise ConfigError(
                f"road spec key {key!r} is not allowed: the axle distances a and b come from "
                f"the vehicle (make_road(spec, a=..., b=...)); valid keys for type "
                f"{kind!r}: type, {', '.join(names)}"
            )
        if key not in names:
            raise ConfigError(
                f"unknown key {key!r} for road type {kind!r}; valid keys: type, {', '.join(names)}"
            )
    missing = [k for k in required if k not in params]
    if missing:
        raise ConfigError(
            f"road type {kind!r} requires key(s) {', '.join(map(repr, missing))}; "
            f"valid keys: type, {', '.join(names)}"
        )
    return factory(**params, a=a, b=b)


#: keys of ``road.csv.*`` (the measured road read from a file)
CSV_KEYS: tuple[str, ...] = ("path", "speed", "method", "outside", "start_time")


def road_keys(kind: str) -> list[str]:
    """Valid ``road.<kind>.<key>`` keys of a road type (``a``, ``b`` come from the vehicle)."""
    if kind == "csv":
        return list(CSV_KEYS)
    return _parameters(_FACTORIES[kind])[0]


def road_key_reason(name: str, value: Any) -> str | None:
    """Why ``value`` is not acceptable for the flat road parameter ``name``, or None.

    ``name`` is ``road.type`` or ``road.<type>.<key>``; an unknown or misplaced key
    (``road.right_delay`` for ``road.paper.right_delay``, ``road.csv.foo``) is refused,
    naming the valid keys.  A value is checked by the road class itself (its other
    parameters at their defaults), so the words are the class's.  The nodes
    (``road_profile``) and the command line use this one function.
    """
    types = ", ".join(_FACTORIES)
    parts = name.split(".")
    if name == "road.type":
        if not isinstance(value, str) or value not in _FACTORIES:
            return f"road.type = {value!r} must be one of {types}"
        return None
    if len(parts) != 3 or parts[0] != "road" or parts[1] not in _FACTORIES:
        hint = ""
        if len(parts) == 2:
            owners = [k for k in _FACTORIES if parts[1] in road_keys(k)]
            if owners:
                hint = f" (did you mean {', '.join(f'road.{k}.{parts[1]}' for k in owners)}?)"
        return (f"unknown parameter {name!r}: road keys are road.type and road.<type>.<key> with <type> one "
                f"of {types}{hint}")
    kind, key = parts[1], parts[2]
    valid = road_keys(kind)
    if key not in valid:
        return f"unknown parameter {name!r}; valid keys for road type {kind!r}: " + \
            ", ".join(f"road.{kind}.{k}" for k in valid)
    try:
        if kind == "csv":
            if key == "path":
                if not isinstance(value, str):
                    return f"{name} = {value!r} must be a file path (a string)"
                return None
            MeasuredRoad(x=np.array([0.0, 1.0]), left=np.zeros(2), right=np.zeros(2), **{key: value})
        else:
            factory = _FACTORIES[kind]
            base: dict[str, Any] = {"height": 0.05, "length": 5.0, "depth": 0.05}
            _, required = _parameters(factory)
            factory(**{k: base[k] for k in required if k != key}, **{key: value})
    except ConfigError as exc:
        return f"{name} = {value!r}: {exc}"
    except TypeError as exc:  # a value of a type the class cannot take at all
        return f"{name} = {value!r} has the wrong type ({exc})"
    return None


def sample_road(road: Road, duration: float, fs: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample a road on a uniform time grid starting at 0.

    Parameters
    ----------
    road : Road
        The road.
    duration : float
        Duration, s (>= 0).
    fs : float
        Sampling frequency, Hz (> 0).

    Returns
    -------
    t : numpy.ndarray
        ``np.arange(N + 1) / fs`` with ``N = round(duration * fs)``, s,
        shape (N+1,) (10 s at 1 kHz: 10001 samples).
    q : numpy.ndarray
        Elevations, m, shape (N+1, 4).
    qdot : numpy.ndarray
        Rates, m/s, shape (N+1, 4).
    """
    duration = _real("sample_road", "duration", duration, nonnegative=True, unit="s")
    fs = _real("sample_road", "fs", fs, positive=True, unit="Hz")
    n = int(round(duration * fs))
    t = np.arange(n + 1) / fs
    q, qd = road.sample(t)
    return t, q, qd
