"""The road's base class and the validators every road uses (rules from :mod:`susp_ros.core.rules`)."""
from __future__ import annotations

import dataclasses
import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ...errors import ConfigError
from ..rules import Rule, check_real

__all__ = ["DEFAULT_A", "DEFAULT_B", "Road", "sample_road"]

DEFAULT_A: float = 1.524
"""Default distance from the centre of gravity to the front axle (m)."""

DEFAULT_B: float = 1.156
"""Default distance from the centre of gravity to the rear axle (m)."""

TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------
# rules of the roads' real parameters and the validators
# --------------------------------------------------------------------------
def rule(unit: str = "", *, positive: bool = False, nonnegative: bool = False) -> Rule:
    """A finite real, optionally > 0 or >= 0, in ``unit``."""
    return Rule(0.0 if positive or nonnegative else None, lo_open=positive, unit=unit)


#: rules shared by the roads: speed, axle distances, start time and the right-side delay
SPEED = rule("m/s", positive=True)
AXLE = rule("m", nonnegative=True)
START_TIME = rule("s", nonnegative=True)
DELAY = rule("s")


def real(owner: str, name: str, value: Any, r: Rule) -> float:
    """``value`` as a float if it obeys ``r``, else :class:`ConfigError` naming ``owner.name``."""
    return check_real(f"{owner}.{name}", value, r, error=ConfigError)


def integer(owner: str, name: str, value: Any, *, minimum: int, maximum: int | None = None) -> int:
    """``value`` as an int in ``[minimum, maximum]`` (an integral float is accepted), else :class:`ConfigError`."""
    real(owner, name, value, Rule(float(minimum), None if maximum is None else float(maximum), integer=True))
    return int(value) if isinstance(value, numbers.Integral) else int(float(value))


def choice(owner: str, name: str, value: Any, valid: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in valid:
        raise ConfigError(
            f"{owner}.{name} must be one of {', '.join(map(repr, valid))}, got {value!r}"
        )
    return value


def set_field(obj: object, name: str, value: Any) -> None:
    """Assign to a frozen dataclass during ``__post_init__``."""
    object.__setattr__(obj, name, value)


def normalise_floats(obj: Any) -> None:
    """Check and convert every dataclass field of ``obj`` that has a rule in ``obj.FLOAT_RULES``."""
    owner = type(obj).__name__
    for f in dataclasses.fields(obj):
        r = obj.FLOAT_RULES.get(f.name)
        if r is not None:
            set_field(obj, f.name, real(owner, f.name, getattr(obj, f.name), r))


def as_time(t: Any) -> np.ndarray:
    return np.asarray(t, dtype=float)


def readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------
# base class
# --------------------------------------------------------------------------
class Road(ABC):
    """Abstract road input of the full-car model.

    Subclasses are frozen dataclasses with (at least) the fields ``speed``, ``a`` and ``b``,
    and declare in :attr:`FLOAT_RULES` the rule of each real parameter.  The road is a pure
    function of time: calling :meth:`sample` twice with the same times gives the same result.
    """

    #: the rule of each real constructor parameter, by name (checked in ``__post_init__``)
    FLOAT_RULES: ClassVar[Mapping[str, Rule]] = {}

    speed: float
    a: float
    b: float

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

    @property
    def tau(self) -> float:
        """Front-to-rear delay ``(a + b) / V``, s."""
        return (self.a + self.b) / self.speed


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
    duration = real("sample_road", "duration", duration, rule("s", nonnegative=True))
    fs = real("sample_road", "fs", fs, rule("Hz", positive=True))
    n = int(round(duration * fs))
    t = np.arange(n + 1) / fs
    q, qd = road.sample(t)
    return t, q, qd
