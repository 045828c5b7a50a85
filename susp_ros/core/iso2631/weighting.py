"""ISO 2631-1:1997 frequency weightings: analog definition and digital filters.

Pure numerical core (NumPy/SciPy only, no ROS).  All signal functions take
arrays of shape ``(..., N)`` with time on the last axis; accelerations are in
m/s^2, frequencies in Hz, sampling rates in Hz and times in s.

Frequency weightings
--------------------
ISO 2631-1:1997 (Annex A; the same parameters are given in ISO 8041-1:2017)
defines every weighting as the product of four analog transfer functions,
with ``s = j 2 pi f`` and ``omega_i = 2 pi f_i``:

* band-limiting high-pass ``1 / (1 + omega1/(Q1 s) + (omega1/s)^2)``
* band-limiting low-pass ``1 / (1 + s/(Q2 omega2) + (s/omega2)^2)``
* acceleration-velocity transition
  ``(1 + s/omega3) / (1 + s/(Q4 omega4) + (s/omega4)^2)``
* upward step ``(1 + s/(Q5 omega5) + (s/omega5)^2) /
  (1 + s/(Q6 omega6) + (s/omega6)^2) * (omega5/omega6)^2``

with ``Q1 = Q2 = 1/sqrt(2)`` and gain ``K = 1``; an absent stage is 1.
Implemented: ``Wk`` (vertical z, seated), ``Wd`` (horizontal x, y), ``We``
(rotational) and ``Wc`` (seat-back x); parameters in :data:`WEIGHTING_PARAMETERS`.

Digital realisation (:func:`weighting_sos`)
-------------------------------------------
Each analog stage is one second-order section (SOS), mapped on its own:

* high-pass (f1 = 0.4 Hz) and upward step (f5 = 2.37 Hz, f6 = 3.35 Hz):
  bilinear transform pre-warped at the section's own corner (f1, resp.
  sqrt(f5 f6)).  Both sections are flat (gain -> 1) at high frequencies, so
  the residual frequency warping of the bilinear transform costs nothing.
* low-pass (f2 = 100 Hz) and a-v transition (f3 = f4): *matched* design.
  The poles are mapped exactly, ``z = exp(s / fs)``; the numerator is the
  second-order FIR whose squared magnitude ``|B(e^{jw})|^2 = c0 + 2 c1 cos w
  + 2 c2 cos 2w`` is the relative least-squares fit of
  ``|H_a(j 2 pi f)|^2 |A(e^{jw})|^2`` on 400 log-spaced frequencies from
  0.01 Hz to ``min(0.3 fs, 200 Hz)``, followed by minimum-phase spectral
  factorisation.  These two sections have a steep slope near 80 Hz, where
  a bilinear transform (even pre-warped) misses by about 1-3 %.

Measured maximum gain error ``| |H_d| / |H_a| - 1 |`` over 0.1 Hz .. 80 Hz
(3000 log-spaced points; checked by ``tests/core/test_iso2631.py``):

=========  ========  ========  ========  ========
fs (Hz)    Wk        Wd        We        Wc
=========  ========  ========  ========  ========
500        0.24 %    0.29 %    0.30 %    0.26 %
1000       0.023 %   0.034 %   0.036 %   0.026 %
2000       0.0017 %  0.0021 %  0.0022 %  0.0016 %
=========  ========  ========  ========  ========

Scanning fs from 260 Hz to 20 kHz: the 1 % bound holds for every
fs >= 270 Hz, and the error is at most 0.35 % for fs >= 290 Hz; below
that (Nyquist close to 80 Hz, the 100 Hz band limit near or above Nyquist)
the realisation is a best effort only (1.7 % at 250 Hz, 9-10 % at 200 Hz).  Above 80 Hz the relative error grows
towards Nyquist (at fs = 1000 Hz: +0.16 % at 200 Hz, +16 % at 400 Hz, where
|Wk| < 0.002).  Phase is not matched exactly (the sections are minimum
phase, as the analog ones are).

Arguments: ``name`` is one of :data:`WEIGHTINGS` (``"Wk"``, ``"Wd"``, ``"We"``,
``"Wc"``), ``fs`` the sampling rate in Hz (finite, > 0); an unknown name or a bad
rate raises :class:`~susp_ros.errors.ParameterError`.
"""
from __future__ import annotations

import functools
import math
from typing import Any, Final, NamedTuple

import numpy as np
import numpy.typing as npt

from ...errors import ParameterError
from ..rules import Rule, check_real

__all__ = [
    "WEIGHTINGS",
    "WEIGHTING_PARAMETERS",
    "WeightingParameters",
    "analog_response",
    "weighting_sos",
    "digital_response",
    "weighting_gain_error",
    "apply_weighting",
    "WeightingFilter",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


class WeightingParameters(NamedTuple):
    """Parameters of one ISO 2631-1 weighting (frequencies in Hz).

    ``None`` for f5, Q5, f6, Q6 means the upward-step stage is absent.
    """

    f1: float
    f2: float
    f3: float
    f4: float
    Q4: float
    f5: float | None
    Q5: float | None
    f6: float | None
    Q6: float | None


#: ISO 2631-1:1997 Annex A (also ISO 8041-1:2017); Q1 = Q2 = 1/sqrt(2), K = 1.
WEIGHTING_PARAMETERS: Final[dict[str, WeightingParameters]] = {
    "Wk": WeightingParameters(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": WeightingParameters(0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None),
    "We": WeightingParameters(0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None),
    "Wc": WeightingParameters(0.4, 100.0, 8.0, 8.0, 0.63, None, None, None, None),
}

#: Names accepted by every function of this module.
WEIGHTINGS: Final[tuple[str, ...]] = tuple(WEIGHTING_PARAMETERS)

_Q_BAND: Final[float] = 1.0 / math.sqrt(2.0)

#: a sampling rate (the rules of :mod:`susp_ros.core.rules`, for a function argument)
_FS_RULE: Final[Rule] = Rule(0.0, lo_open=True, unit="Hz", text="sampling rate")


def _scipy_signal() -> Any:
    """``scipy.signal``, imported on first use: it costs ~0.5 s (it pulls in scipy.stats), and the
    nodes that only need this module's constants and design formulas (plant, controller, road)
    never filter."""
    from scipy import signal

    return signal


def _freqz_sos(*args: Any, **kw: Any) -> Any:
    sig = _scipy_signal()
    return (getattr(sig, "freqz_sos", None) or sig.sosfreqz)(*args, **kw)


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------
def _check_name(name: Any) -> str:
    if not isinstance(name, str) or name not in WEIGHTING_PARAMETERS:
        raise ParameterError(
            f"unknown weighting name={name!r}; expected one of {', '.join(WEIGHTINGS)}"
        )
    return name


def _check_fs(fs: Any) -> float:
    return check_real("fs", fs, _FS_RULE)


def _as_finite(x: Any, arg: str, *, min_ndim: int = 0) -> FloatArray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{arg} must be a real numeric array, got {type(x).__name__}") from None
    if a.ndim < min_ndim:
        raise ParameterError(
            f"{arg} must have at least {min_ndim} dimension(s) (time on the last axis), "
            f"got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        bad = a[~np.isfinite(a)].flat[0]
        raise ParameterError(f"{arg} contains non-finite values (e.g. {bad!r})")
    return a


def _as_signal(x: Any, arg: str) -> FloatArray:
    a = _as_finite(x, arg, min_ndim=1)
    if a.shape[-1] < 1:
        raise ParameterError(f"{arg} must contain at least one sample, got shape {a.shape}")
    return a


# --------------------------------------------------------------------------
# analog weighting
# --------------------------------------------------------------------------
def _analog_sections(name: str) -> list[tuple[FloatArray, FloatArray, str, float]]:
    """Analog second-order sections of weighting ``name``.

    Returns a list of ``(b, a, kind, f_ref)`` with ``b``, ``a`` the
    coefficients of ``b0 s^2 + b1 s + b2`` (resp. ``a``) in rad/s, ``kind``
    "bilinear" or "matched", and ``f_ref`` the section corner in Hz.
    """
    p = WEIGHTING_PARAMETERS[name]
    w1, w2, w3, w4 = (2.0 * math.pi * f for f in (p.f1, p.f2, p.f3, p.f4))
    secs: list[tuple[FloatArray, FloatArray, str, float]] = [
        # high-pass s^2 / (s^2 + s w1/Q1 + w1^2)
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / _Q_BAND, w1 * w1]), "bilinear", p.f1),
        # low-pass w2^2 / (s^2 + s w2/Q2 + w2^2)
        (np.array([0.0, 0.0, w2 * w2]), np.array([1.0, w2 / _Q_BAND, w2 * w2]), "matched", p.f2),
        # a-v transition w4^2 (1 + s/w3) / (s^2 + s w4/Q4 + w4^2)
        (
            np.array([0.0, w4 * w4 / w3, w4 * w4]),
            np.array([1.0, w4 / p.Q4, w4 * w4]),
            "matched",
            p.f4,
        ),
    ]
    if p.f5 is not None:
        assert p.Q5 is not None and p.f6 is not None and p.Q6 is not None
        w5, w6 = 2.0 * math.pi * p.f5, 2.0 * math.pi * p.f6
        # upward step (s^2 + s w5/Q5 + w5^2) / (s^2 + s w6/Q6 + w6^2)
        secs.append(
            (
                np.array([1.0, w5 / p.Q5, w5 * w5]),
                np.array([1.0, w6 / p.Q6, w6 * w6]),
                "bilinear",
                math.sqrt(p.f5 * p.f6),
            )
        )
    return secs


def analog_response(name: str, f: npt.ArrayLike) -> ComplexArray:
    """Complex analog transfer function ``H(j 2 pi f)`` of the ISO 2631-1 weighting ``name``.

    Parameters
    ----------
    f : array_like
        Frequencies in Hz (any shape, finite; ``f = 0`` gives 0).

    Returns
    -------
    numpy.ndarray of complex
        Dimensionless weighting factor, same shape as ``f``; the product of
        the four stages of ISO 2631-1:1997 Annex A.

    Raises
    ------
    ParameterError
        Unknown ``name`` or non-finite ``f``.
    """
    _check_name(name)
    fa = _as_finite(f, "f")
    s = 2j * np.pi * fa
    h = np.ones(fa.shape, dtype=np.complex128)
    for b, a, _, _ in _analog_sections(name):
        h *= np.polyval(b, s) / np.polyval(a, s)
    return h


# --------------------------------------------------------------------------
# digital realisation
# --------------------------------------------------------------------------
def _bilinear_section(b: FloatArray, a: FloatArray, fs: float, f_warp: float) -> FloatArray:
    """Bilinear transform of one analog biquad, pre-warped at ``f_warp`` (Hz)."""
    f_warp = min(f_warp, 0.25 * fs)
    wp = 2.0 * math.pi * f_warp
    k = wp / math.tan(wp / (2.0 * fs))
    m = np.array([1.0, -1.0])  # 1 - z^-1
    pl = np.array([1.0, 1.0])  # 1 + z^-1

    def z_poly(c: FloatArray) -> FloatArray:
        return (
            c[0] * k * k * np.convolve(m, m)
            + c[1] * k * np.convolve(m, pl)
            + c[2] * np.convolve(pl, pl)
        )

    bz, az = z_poly(b), z_poly(a)
    return np.concatenate([bz / az[0], az / az[0]])


def _matched_section(b: FloatArray, a: FloatArray, fs: float) -> FloatArray | None:
    """Matched-pole biquad with least-squares magnitude-fitted numerator.

    Returns ``None`` when the fitted squared magnitude cannot be factorised
    (the caller then falls back to the bilinear transform).
    """
    poles = np.roots(a)
    az = np.real(np.poly(np.exp(poles / fs)))
    f_hi = min(0.3 * fs, 200.0)
    f = np.geomspace(min(0.01, f_hi / 100.0), f_hi, 400)
    w = 2.0 * np.pi * f / fs
    s = 2j * np.pi * f
    ha2 = np.abs(np.polyval(b, s) / np.polyval(a, s)) ** 2
    ejw = np.exp(-1j * w)
    ad2 = np.abs(az[0] + az[1] * ejw + az[2] * ejw * ejw) ** 2
    target = ha2 * ad2
    weight = 1.0 / target
    basis = np.stack([np.ones_like(w), 2.0 * np.cos(w), 2.0 * np.cos(2.0 * w)], axis=1)
    c, *_ = np.linalg.lstsq(basis * weight[:, None], target * weight, rcond=None)
    c0, c1, c2 = (float(v) for v in c)
    # |B|^2 = c2 z^2 + c1 z + c0 + c1 z^-1 + c2 z^-2: palindromic, roots r, 1/r.
    roots = np.roots([c2, c1, c0, c1, c2])
    inside = roots[np.abs(roots) < 1.0 - 1e-9]
    if 2 * inside.size != roots.size or inside.size == 0:
        return None
    bz = np.real(np.poly(inside))
    bz = np.concatenate([bz, np.zeros(3 - bz.size)])
    ref = int(np.argmax(target))
    p_ref = float(basis[ref] @ c)
    b_ref = abs(bz[0] + bz[1] * ejw[ref] + bz[2] * ejw[ref] ** 2)
    if not (p_ref > 0.0 and b_ref > 0.0):
        return None
    bz = bz * (math.sqrt(p_ref) / b_ref)
    return np.concatenate([bz / az[0], az / az[0]])


@functools.lru_cache(maxsize=64)
def _weighting_sos_cached(name: str, fs: float) -> FloatArray:
    rows = []
    for b, a, kind, f_ref in _analog_sections(name):
        row = _matched_section(b, a, fs) if kind == "matched" else None
        if row is None:
            row = _bilinear_section(b, a, fs, f_ref)
        rows.append(row)
    sos = np.array(rows, dtype=np.float64)
    sos.setflags(write=False)
    return sos


def weighting_sos(name: str, fs: float) -> FloatArray:
    """Second-order sections of the digital weighting filter ``name`` at ``fs`` Hz.

    Returns
    -------
    numpy.ndarray, shape (n_sections, 6)
        SciPy ``sos`` array ``[b0, b1, b2, 1, a1, a2]`` per row, one row per
        analog stage (3 for Wd, We, Wc; 4 for Wk).  Gain within 1 % of
        ``|analog_response|`` for 0.1 Hz .. 80 Hz at every fs >= 270 Hz (see
        the module docstring for the design and the measured errors).  The
        design is cached per ``(name, fs)``; a fresh copy is returned.

    Raises
    ------
    ParameterError
        Unknown ``name``; ``fs`` non-finite or <= 0.
    """
    _check_name(name)
    return _weighting_sos_cached(name, _check_fs(fs)).copy()


def weighting_gain_error(name: str, fs: float, f_lo: float = 0.1, f_hi: float = 80.0,
                         n: int = 3000) -> tuple[float, float]:
    """Largest relative gain error ``| |H_d| / |H_a| - 1 |`` of the digital weighting at ``fs``.

    Evaluated on ``n`` log-spaced frequencies from ``f_lo`` to ``min(f_hi, 0.45 fs)`` (a
    digital filter has nothing to say above Nyquist), as the table in this module's
    docstring.  Returns ``(error, upper frequency used)``; the error is below 1 % for
    ``fs >= 270`` Hz (Wk).
    """
    fs = _check_fs(fs)
    top = min(float(f_hi), 0.45 * fs)
    f = np.geomspace(float(f_lo), top, int(n))
    ha = np.abs(analog_response(name, f))
    hd = np.abs(digital_response(name, fs, f))
    return float(np.max(np.abs(hd / ha - 1.0))), top


def digital_response(name: str, fs: float, f: npt.ArrayLike) -> ComplexArray:
    """Complex frequency response of :func:`weighting_sos` ``(name, fs)`` at frequencies ``f``.

    Parameters
    ----------
    f : array_like
        Frequencies in Hz (any shape, finite).

    Returns
    -------
    numpy.ndarray of complex
        ``H(exp(j 2 pi f / fs))``, same shape as ``f`` (``scipy.signal.sosfreqz``
        with ``worN=f, fs=fs``).
    """
    _check_name(name)
    fs_v = _check_fs(fs)
    fa = _as_finite(f, "f")
    _, h = _freqz_sos(_weighting_sos_cached(name, fs_v), worN=fa.ravel(), fs=fs_v)
    return np.asarray(h, dtype=np.complex128).reshape(fa.shape)


def apply_weighting(name: str, x: npt.ArrayLike, fs: float) -> FloatArray:
    """Frequency-weight an acceleration record with weighting ``name`` at ``fs`` Hz (zero initial state).

    Parameters
    ----------
    x : array_like, shape (..., N)
        Unweighted acceleration in m/s^2 (or rad/s^2 for ``We``), time on the
        last axis; finite.

    Returns
    -------
    numpy.ndarray, shape (..., N)
        Weighted acceleration ``a_w(t)`` in the unit of ``x``
        (``scipy.signal.sosfilt`` along the last axis, system at rest at t=0).
    """
    _check_name(name)
    fs_v = _check_fs(fs)
    xa = _as_signal(x, "x")
    # copy: the cached array is read-only and sosfilt wants a writable buffer
    return np.asarray(_scipy_signal().sosfilt(weighting_sos(name, fs_v), xa, axis=-1))


class WeightingFilter:
    """Streaming ISO 2631-1 weighting filter ``name`` at ``fs`` Hz that keeps its state between blocks.

    Filtering a record in arbitrary blocks (down to one sample at a time)
    gives the same result as :func:`apply_weighting` on the whole record.

    Parameters
    ----------
    shape : tuple of int, optional
        Leading shape of the signals (e.g. ``(2,)`` for seat and body);
        blocks passed to :meth:`process` have shape ``shape + (n,)``.

    Attributes
    ----------
    name : str
    fs : float
        Sampling rate in Hz.
    shape : tuple of int
    sos : numpy.ndarray, shape (n_sections, 6)
    zi : numpy.ndarray, shape (n_sections,) + shape + (2,)
        ``scipy.signal.sosfilt`` state; zero = system at rest.
    compiled : bool
        Filter with :func:`~.compiled.sos_block` (numba; the same numbers bit for bit) instead of
        ``scipy.signal.sosfilt``: for a process that has numba loaded anyway, ``scipy.signal`` costs
        ~1 s to import.
    """

    def __init__(self, name: str, fs: float, shape: tuple[int, ...] = (), *, compiled: bool = False) -> None:
        self.compiled: bool = bool(compiled)
        self.name: str = _check_name(name)
        self.fs: float = _check_fs(fs)
        try:
            self.shape: tuple[int, ...] = tuple(int(n) for n in shape)
        except TypeError:
            raise ParameterError(f"shape={shape!r} must be a tuple of non-negative ints") from None
        if any(n < 0 for n in self.shape):
            raise ParameterError(f"shape={shape!r} must be a tuple of non-negative ints")
        self.sos: FloatArray = weighting_sos(self.name, self.fs)
        self.zi: FloatArray = np.zeros((self.sos.shape[0],) + self.shape + (2,))

    def reset(self) -> None:
        """Return the filter to rest (zero state)."""
        self.zi = np.zeros_like(self.zi)

    def process(self, x: npt.ArrayLike) -> FloatArray:
        """Filter the next block, continuing the internal state.

        Parameters
        ----------
        x : array_like, shape ``shape + (n,)`` or ``shape``
            Next ``n >= 0`` samples of unweighted acceleration; an array of
            shape ``shape`` is one single sample.  Must be finite (the state
            is left untouched otherwise).

        Returns
        -------
        numpy.ndarray
            Weighted samples, same shape as ``x``.

        Raises
        ------
        ParameterError
            Wrong shape or non-finite values.
        """
        xa = _as_finite(x, "x")
        single = xa.shape == self.shape
        if single:
            xa = xa[..., np.newaxis]
        elif xa.shape[:-1] != self.shape or xa.ndim != len(self.shape) + 1:
            raise ParameterError(
                f"x has shape {xa.shape}; expected {self.shape + ('n',)} or {self.shape}"
            )
        if xa.shape[-1] == 0:
            return xa.copy()
        if self.compiled:
            from .compiled import sos_block

            y = np.array(xa, dtype=np.float64, order="C")  # filtered in place
            z = self.zi.reshape(self.sos.shape[0], -1, 2).copy()
            sos_block(self.sos, z, y.reshape(-1, y.shape[-1]))
            self.zi = z.reshape(self.zi.shape)
        else:
            y, self.zi = _scipy_signal().sosfilt(self.sos, xa, axis=-1, zi=self.zi)
            y = np.asarray(y)
        return y[..., 0] if single else y
