"""Event roads: the paper's double depression, a bump, a pothole and a step.

Each is one single-track time profile met by the front-left wheel at
``start_time``; the other corners meet the same profile delayed (rear wheels
by ``(a + b) / V``, right wheels by ``right_delay``).
"""
from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ...errors import ConfigError
from ..rules import Rule
from .base import (
    AXLE,
    DEFAULT_A,
    DEFAULT_B,
    DELAY,
    SPEED,
    START_TIME,
    TWO_PI,
    Road,
    as_time,
    normalise_floats,
    real,
    rule,
)

__all__ = ["EventRoad", "PaperDoubleDepression", "Bump", "Pothole", "Step"]

#: the rules of the parameters every event road has
_COMMON: Mapping[str, Rule] = {"speed": SPEED, "start_time": START_TIME, "right_delay": DELAY,
                               "a": AXLE, "b": AXLE}
ELEVATION = rule("m")
LENGTH = rule("m", positive=True)


def _corner_delays(tau: float, right_delay: float) -> np.ndarray:
    """Delays of the four corners (FL, RL, FR, RR), s, none negative.

    ``right_delay > 0``: the right wheels follow the left ones; ``right_delay < 0``: the right
    side leads, so the *left* wheels reach the profile ``-right_delay`` later.  No wheel ever
    meets the profile before ``start_time`` (the car starts at rest on a flat road).
    """
    left, right = max(0.0, -right_delay), max(0.0, right_delay)
    return np.array([left, left + tau, right, right + tau])


def cosine_wave(s: np.ndarray, amplitude: float, period: float,
                cycles: float) -> tuple[np.ndarray, np.ndarray]:
    """``amplitude/2 (1 - cos(2 pi s / period))`` on ``0 <= s <= cycles*period``.

    Zero elsewhere.  Returns the value and its analytic time derivative (the
    derivative is continuous at both ends).
    """
    omega = TWO_PI / period
    inside = (s >= 0.0) & (s <= cycles * period)
    phase = omega * np.where(inside, s, 0.0)
    q = np.where(inside, 0.5 * amplitude * (1.0 - np.cos(phase)), 0.0)
    qd = np.where(inside, 0.5 * amplitude * omega * np.sin(phase), 0.0)
    return q, qd


class EventRoad(Road):
    """A single-track profile in time, met by the front-left wheel at ``start_time``.

    Subclasses are frozen dataclasses with the fields ``speed``, ``start_time``,
    ``right_delay``, ``a`` and ``b`` (and their own), and define :attr:`extent`
    and :meth:`track`.  The road is flat after :attr:`duration_hint`.
    """

    start_time: float
    right_delay: float

    def __post_init__(self) -> None:
        normalise_floats(self)

    @property
    @abstractmethod
    def extent(self) -> float:
        """Length of the event along the road, m."""

    @abstractmethod
    def track(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Elevation (m) and rate (m/s) of the front-left wheel ``s`` seconds after ``start_time``."""

    @property
    def duration_hint(self) -> float:
        return (self.start_time + self.extent / self.speed
                + abs(self.right_delay) + self.tau)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = as_time(t)[..., None] - _corner_delays(self.tau, self.right_delay)
        return self.track(s - self.start_time)


# --------------------------------------------------------------------------
# paper road
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class PaperDoubleDepression(EventRoad):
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

    FLOAT_RULES: ClassVar[Mapping[str, Rule]] = {"h": ELEVATION, "wavelength": LENGTH, **_COMMON, "sign": Rule()}

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.sign not in (1.0, -1.0):
            raise ConfigError(f"PaperDoubleDepression.sign must be +1 or -1, got {self.sign!r}")

    @property
    def omega(self) -> float:
        """Forcing frequency ``w = 2 pi V / lambda``, rad/s."""
        return TWO_PI * self.speed / self.wavelength

    @property
    def extent(self) -> float:
        return 2.0 * self.wavelength

    def track(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return cosine_wave(s, self.sign * self.h, self.wavelength / self.speed, 2.0)


# --------------------------------------------------------------------------
# bump, pothole, step
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Bump(EventRoad):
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

    FLOAT_RULES: ClassVar[Mapping[str, Rule]] = {"height": ELEVATION, "length": LENGTH, **_COMMON}

    @property
    def extent(self) -> float:
        return self.length

    def track(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return cosine_wave(s, self.height, self.length / self.speed, 1.0)


class Pothole(Bump):
    """A single 1 - cos pothole of positive ``depth`` (m): ``Bump(height=-depth, ...)``.

    The front-left elevation is ``-depth/2 (1 - cos(2 pi s V / length))`` for
    ``0 <= s = t - start_time <= length / V``.  See :class:`Bump` for the
    other parameters; :attr:`height` is ``-depth``.
    """

    DEPTH: ClassVar[Rule] = rule("m", positive=True)
    FLOAT_RULES: ClassVar[Mapping[str, Rule]] = {
        "depth": DEPTH, **{k: v for k, v in Bump.FLOAT_RULES.items() if k != "height"}}

    def __init__(self, depth: float, length: float, speed: float = 20.0, start_time: float = 0.0,
                 right_delay: float = 0.0, a: float = DEFAULT_A, b: float = DEFAULT_B) -> None:
        super().__init__(-real("Pothole", "depth", depth, self.DEPTH), length, speed, start_time,
                         right_delay, a, b)

    @property
    def depth(self) -> float:
        """Depth of the pothole, ``-height``, m (> 0)."""
        return -self.height

    def __repr__(self) -> str:
        return (f"Pothole(depth={self.depth!r}, length={self.length!r}, speed={self.speed!r}, "
                f"start_time={self.start_time!r}, right_delay={self.right_delay!r}, a={self.a!r}, b={self.b!r})")


@dataclass(frozen=True)
class Step(EventRoad):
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

    FLOAT_RULES: ClassVar[Mapping[str, Rule]] = {"height": ELEVATION, "rise_length": rule("m", nonnegative=True),
                                                 **_COMMON}

    @property
    def extent(self) -> float:
        return self.rise_length

    def track(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
