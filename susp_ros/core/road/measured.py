"""A measured road profile, interpolated along the road, and its CSV reader."""
from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...errors import ConfigError, RoadFileError
from ..rules import Rule
from .base import (
    AXLE,
    DEFAULT_A,
    DEFAULT_B,
    SPEED,
    START_TIME,
    Road,
    as_time,
    choice,
    normalise_floats,
    readonly,
    set_field,
)

if TYPE_CHECKING:
    from scipy.interpolate import PPoly

__all__ = ["MeasuredRoad", "read_profile_csv"]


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

    #: the interpolant of (left, right) and its derivative, built on first use (:meth:`_splines`)
    _spl: tuple[PPoly, PPoly] | None = field(init=False, repr=False, compare=False, default=None)

    FLOAT_RULES: ClassVar[Mapping[str, Rule]] = {"speed": SPEED, "a": AXLE, "b": AXLE, "start_time": START_TIME}
    METHODS: ClassVar[tuple[str, ...]] = ("cubic", "linear")
    OUTSIDE: ClassVar[tuple[str, ...]] = ("zero", "hold")

    def __post_init__(self) -> None:
        normalise_floats(self)
        choice("MeasuredRoad", "method", self.method, self.METHODS)
        choice("MeasuredRoad", "outside", self.outside, self.OUTSIDE)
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
            set_field(self, name, readonly(v))

    def _splines(self) -> tuple[PPoly, PPoly]:
        """The interpolant and its derivative, built once on first use: a road checked and never sampled
        (a node's parameter check at start-up) does not import scipy.interpolate (~0.7 s)."""
        if self._spl is None:
            y = np.stack([self.left, self.right], axis=1)
            if self.method == "cubic":
                from scipy.interpolate import CubicSpline

                spl: PPoly = CubicSpline(self.x, y, axis=0, extrapolate=False)
            else:
                spl = _linear_ppoly(self.x, y)
            set_field(self, "_spl", (spl, spl.derivative()))
        assert self._spl is not None
        return self._spl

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
        x, left, right = read_profile_csv(name)
        return cls(x=x, left=left, right=right, speed=speed, a=a, b=b, method=method,
                   outside=outside, start_time=start_time, source=name)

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
        interp, deriv = self._splines()
        z = interp(xc)
        dz = deriv(xc)
        ins = inside[..., None]
        if self.outside == "zero":
            z = np.where(ins, z, 0.0)
        else:
            z = np.where(ins, z, np.where((xx < x0)[..., None], interp(x0), interp(x1)))
        dz = np.where(ins, dz, 0.0)
        return z, dz

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tt = as_time(t)
        xf = self.x[0] + self.speed * (tt - self.start_time)
        z, dz = self.profile(np.stack([xf, xf - (self.a + self.b)], axis=-1))
        # z[..., axle, side] -> corners FL, RL, FR, RR = (f,L), (r,L), (f,R), (r,R)
        q = np.stack([z[..., 0, 0], z[..., 1, 0], z[..., 0, 1], z[..., 1, 1]], axis=-1)
        qd = self.speed * np.stack([dz[..., 0, 0], dz[..., 1, 0], dz[..., 0, 1], dz[..., 1, 1]],
                                   axis=-1)
        return q, qd


def _fail(name: str, line: int | None, msg: str) -> RoadFileError:
    return RoadFileError(f"{name}, line {line}: {msg}" if line is not None else f"{name}: {msg}")


def _read_rows(name: str) -> tuple[list[str] | None, int, list[tuple[int, list[str]]], int]:
    """(header or None, its line, the data rows with their lines, the last line) of a CSV file.

    Empty lines and lines starting with ``#`` are skipped; header cells are stripped and lower-cased.
    """
    try:
        # SIM115: entered by ``with fh:`` below; opened apart so that only open()'s OSError reads "cannot open"
        fh = open(name, newline="", encoding="utf-8-sig")  # noqa: SIM115
    except OSError as exc:
        raise _fail(name, None, f"cannot open road profile file ({exc.strerror or exc})") from exc
    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    with fh:
        reader = csv.reader(fh)
        try:
            for row in reader:
                if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
                    continue
                if header is None:
                    header, header_line = [c.strip().lower() for c in row], reader.line_num
                else:
                    rows.append((reader.line_num, row))
        except (csv.Error, UnicodeDecodeError) as exc:
            raise _fail(name, reader.line_num + 1, f"unreadable CSV ({exc})") from exc
        return header, header_line, rows, reader.line_num


def _profile_columns(name: str, header: list[str], line: int) -> tuple[str, str, str]:
    """The columns read for x, left and right: ``("x", "left", "right")`` or ``("x", "z", "z")``."""
    dup = sorted({c for c in header if header.count(c) > 1 and c})
    if dup:
        raise _fail(name, line, f"duplicate column(s) {', '.join(dup)} in header")
    if "x" not in header:
        raise _fail(name, line, f"missing column 'x' in header {header}")
    has_lr = "left" in header or "right" in header
    if has_lr and "z" in header:
        raise _fail(name, line, "give either 'left' and 'right' or 'z', not both")
    if not has_lr and "z" in header:
        return ("x", "z", "z")
    for c in ("left", "right"):
        if c not in header:
            raise _fail(name, line, f"missing column {c!r} in header {header}" if has_lr
                        else f"missing columns 'left','right' (or 'z') in header {header}")
    return ("x", "left", "right")


def read_profile_csv(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(x, left, right)`` of a road profile CSV file (see :meth:`MeasuredRoad.from_csv`).

    Raises
    ------
    RoadFileError
        The file cannot be read or is malformed; the message names the file and the line.
    """
    header, header_line, rows, last_line = _read_rows(name)
    if header is None:
        raise _fail(name, max(1, last_line), "empty file: expected a header row with columns "
                    "'x' and 'left','right' (or 'z')")
    wanted = _profile_columns(name, header, header_line)
    idx = [header.index(c) for c in wanted]
    if len(rows) < 2:
        raise _fail(name, rows[-1][0] if rows else header_line, f"fewer than 2 data rows (found {len(rows)})")
    data = np.empty((len(rows), 3))
    for i, (line, row) in enumerate(rows):
        if len(row) != len(header):
            raise _fail(name, line, f"expected {len(header)} cells, found {len(row)}")
        for j, (col, k) in enumerate(zip(wanted, idx, strict=True)):
            cell = row[k].strip()
            try:
                v = float(cell)
            except ValueError:
                raise _fail(name, line, f"column {col!r}: non-numeric value {cell!r}") from None
            if not math.isfinite(v):
                raise _fail(name, line, f"column {col!r}: non-finite value {cell!r}")
            data[i, j] = v
        if i > 0 and not data[i, 0] > data[i - 1, 0]:
            raise _fail(name, line, f"x must be strictly increasing: x = {data[i, 0]!r} after "
                                    f"{data[i - 1, 0]!r} (line {rows[i - 1][0]})")
    return data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy()
