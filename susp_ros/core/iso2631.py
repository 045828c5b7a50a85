"""ISO 2631-1:1997 whole-body vibration: frequency weightings and comfort metrics.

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

Metrics
-------
ISO 2631-1:1997 clause 6: weighted r.m.s. ``a_w`` (6.1, eq. 1), running
r.m.s. with integration time ``tau`` (6.3.1, eq. 2) and its maximum MTVV,
fourth power vibration dose value VDV (6.3.2), crest factor, the
applicability rules of the basic method (6.2, 6.3) and the comfort
reactions of Annex C.
"""
from __future__ import annotations

import functools
import math
from typing import Any, Final, NamedTuple, Union

import numpy as np
import numpy.typing as npt

from susp_ros.errors import ParameterError

__all__ = [
    "WEIGHTINGS",
    "WEIGHTING_PARAMETERS",
    "WeightingParameters",
    "COMFORT_BANDS",
    "analog_response",
    "weighting_sos",
    "digital_response",
    "weighting_gain_error",
    "apply_weighting",
    "WeightingFilter",
    "weighted_rms",
    "running_rms",
    "mtvv",
    "vdv",
    "crest_factor",
    "assessment",
    "comfort_band",
    "comfort_label",
    "RunningAssessment",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
Metric = Union[float, FloatArray]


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

#: ISO 2631-1:1997 Annex C comfort reactions (public transport), overlapping
#: bands in m/s^2 as (label, lower, upper); ``None`` = open end.  The first
#: band is strict (``a_w < 0.315``), the last strict (``a_w > 2``), the
#: others are closed intervals ``lower <= a_w <= upper``.
COMFORT_BANDS: Final[tuple[tuple[str, float | None, float | None], ...]] = (
    ("not uncomfortable", None, 0.315),
    ("a little uncomfortable", 0.315, 0.63),
    ("fairly uncomfortable", 0.5, 1.0),
    ("uncomfortable", 0.8, 1.6),
    ("very uncomfortable", 1.25, 2.5),
    ("extremely uncomfortable", 2.0, None),
)

# Thresholds of ISO 2631-1:1997 6.2 (crest factor) and 6.3 (MTVV and VDV ratios).
_CREST_LIMIT: Final[float] = 9.0
_MTVV_RATIO_LIMIT: Final[float] = 1.5
_VDV_RATIO_LIMIT: Final[float] = 1.75

# Chunk length for the cumulative sums of the running r.m.s. (bounds the
# cancellation error of long records).
_CHUNK: Final[int] = 1 << 16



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


def _check_positive(value: Any, arg: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{arg}={value!r} must be a positive finite number, not a bool")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{arg}={value!r} must be a positive finite number") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ParameterError(f"{arg}={value!r} must be a positive finite number")
    return v


def _check_fs(fs: Any) -> float:
    return _check_positive(fs, "fs")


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


def _window_length(fs: float, tau: float) -> int:
    m = int(round(tau * fs))
    if m < 1:
        raise ParameterError(
            f"tau={tau!r} s is shorter than one sample at fs={fs!r} Hz (tau*fs must round to >= 1)"
        )
    return m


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
    """Complex analog transfer function ``H(j 2 pi f)`` of an ISO 2631-1 weighting.

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wc"}
        Weighting.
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
    """Second-order sections of the digital weighting filter.

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wc"}
        Weighting.
    fs : float
        Sampling rate in Hz (> 0).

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
    """Complex frequency response of :func:`weighting_sos` at frequencies ``f``.

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wc"}
        Weighting.
    fs : float
        Sampling rate in Hz (> 0).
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
    """Frequency-weight an acceleration record (zero initial state).

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wc"}
        Weighting.
    x : array_like, shape (..., N)
        Unweighted acceleration in m/s^2 (or rad/s^2 for ``We``), time on the
        last axis; finite.
    fs : float
        Sampling rate in Hz (> 0).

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
    """Streaming ISO 2631-1 weighting filter that keeps its state between blocks.

    Filtering a record in arbitrary blocks (down to one sample at a time)
    gives the same result as :func:`apply_weighting` on the whole record.

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wc"}
        Weighting.
    fs : float
        Sampling rate in Hz (> 0).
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
    """

    def __init__(self, name: str, fs: float, shape: tuple[int, ...] = ()) -> None:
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
        y, self.zi = _scipy_signal().sosfilt(self.sos, xa, axis=-1, zi=self.zi)
        y = np.asarray(y)
        return y[..., 0] if single else y


# --------------------------------------------------------------------------
# metrics of a weighted signal
# --------------------------------------------------------------------------
def _scalar(v: FloatArray) -> Metric:
    return float(v) if v.ndim == 0 else v


def weighted_rms(aw: npt.ArrayLike, fs: float | None = None) -> FloatArray:
    """Weighted r.m.s. acceleration ``a_w`` over the whole record (ISO 2631-1 eq. 1).

    Parameters
    ----------
    aw : array_like, shape (..., N)
        Weighted acceleration in m/s^2, time on the last axis.
    fs : float, optional
        Sampling rate in Hz; only validated (the r.m.s. of uniformly sampled
        data does not depend on it).

    Returns
    -------
    numpy.ndarray, shape (...)
        ``sqrt(mean(aw**2))`` in m/s^2.
    """
    if fs is not None:
        _check_fs(fs)
    a = _as_signal(aw, "aw")
    return np.sqrt(np.mean(a * a, axis=-1))


def _window_sums(sq: FloatArray, m: int) -> FloatArray:
    """Sums of the last ``m`` values of ``sq`` ending at every sample (zeros before 0)."""
    n = sq.shape[-1]
    ext = np.concatenate([np.zeros(sq.shape[:-1] + (m,)), sq], axis=-1)
    out = np.empty(sq.shape)
    for start in range(0, n, _CHUNK):
        stop = min(start + _CHUNK, n)
        c0 = np.cumsum(ext[..., start : stop + m], axis=-1)
        c0 = np.concatenate([np.zeros(sq.shape[:-1] + (1,)), c0], axis=-1)
        k = stop - start
        out[..., start:stop] = c0[..., m + 1 : m + 1 + k] - c0[..., 1 : 1 + k]
    return np.maximum(out, 0.0)


def running_rms(aw: npt.ArrayLike, fs: float, tau: float = 1.0) -> FloatArray:
    """Running r.m.s. with linear integration (ISO 2631-1:1997 eq. 2).

    ``a_w(t0) = sqrt( (1/tau) * integral_{t0 - tau}^{t0} a_w(t)^2 dt )``,
    evaluated at every sample as ``sqrt(sum(aw[k-M+1 .. k]**2) / M)`` with
    ``M = round(tau * fs)`` samples (``tau`` is rounded to a whole number of
    samples).  Before ``tau`` has elapsed (``k < M - 1``) the sum starts at
    the first sample and is still divided by ``M``: the signal is taken as
    zero before the record starts, as the standard's integral implies.

    Parameters
    ----------
    aw : array_like, shape (..., N)
        Weighted acceleration in m/s^2.
    fs : float
        Sampling rate in Hz.
    tau : float, optional
        Integration time in s (the standard recommends 1 s).

    Returns
    -------
    numpy.ndarray, shape (..., N)
        Running r.m.s. in m/s^2.
    """
    fs_v = _check_fs(fs)
    m = _window_length(fs_v, _check_positive(tau, "tau"))
    a = _as_signal(aw, "aw")
    return np.sqrt(_window_sums(a * a, m) / m)


def mtvv(aw: npt.ArrayLike, fs: float, tau: float = 1.0) -> FloatArray:
    """Maximum transient vibration value MTVV (ISO 2631-1:1997 6.3.1).

    Parameters
    ----------
    aw : array_like, shape (..., N)
        Weighted acceleration in m/s^2.
    fs : float
        Sampling rate in Hz.
    tau : float, optional
        Integration time of the running r.m.s. in s.

    Returns
    -------
    numpy.ndarray, shape (...)
        ``max_t`` of :func:`running_rms`, in m/s^2 (for a record shorter
        than ``tau`` this is ``sqrt(sum(aw**2) / (tau fs))``).
    """
    return np.max(running_rms(aw, fs, tau), axis=-1)


def vdv(aw: npt.ArrayLike, fs: float) -> FloatArray:
    """Fourth power vibration dose value VDV (ISO 2631-1:1997 6.3.2).

    Parameters
    ----------
    aw : array_like, shape (..., N)
        Weighted acceleration in m/s^2.
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    numpy.ndarray, shape (...)
        ``(sum(aw**4) / fs) ** 0.25`` in m/s^1.75.
    """
    fs_v = _check_fs(fs)
    a = _as_signal(aw, "aw")
    a2 = a * a
    return (np.sum(a2 * a2, axis=-1) / fs_v) ** 0.25


def crest_factor(aw: npt.ArrayLike) -> FloatArray:
    """Crest factor: peak ``max|aw|`` divided by the r.m.s. (ISO 2631-1:1997 6.2).

    Parameters
    ----------
    aw : array_like, shape (..., N)
        Weighted acceleration.

    Returns
    -------
    numpy.ndarray, shape (...)
        Dimensionless; NaN for an all-zero record.
    """
    a = _as_signal(aw, "aw")
    rms = np.sqrt(np.mean(a * a, axis=-1))
    peak = np.max(np.abs(a), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(rms > 0.0, peak / np.where(rms > 0.0, rms, 1.0), np.nan)


def _assemble(
    n: int, fs: float, sum2: FloatArray, sum4: FloatArray, peak: FloatArray, max_ws: FloatArray, m: int
) -> dict[str, Any]:
    """Build the assessment dict from accumulated sums (shared by batch and streaming)."""
    duration = n / fs
    a_w = np.sqrt(sum2 / n)
    mt = np.sqrt(max_ws / m)
    vd = (sum4 / fs) ** 0.25
    with np.errstate(invalid="ignore", divide="ignore"):
        pos = a_w > 0.0
        safe = np.where(pos, a_w, 1.0)
        cf = np.where(pos, peak / safe, np.nan)
        mr = np.where(pos, mt / safe, np.nan)
        vr = np.where(pos, vd / (safe * duration**0.25), np.nan)
    # NaN (all-zero record) triggers none of the rules: nothing to add to a_w = 0.
    ok = ~(cf > _CREST_LIMIT) & ~(mr > _MTVV_RATIO_LIMIT) & ~(vr > _VDV_RATIO_LIMIT)
    return {
        "a_w": _scalar(a_w),
        "mtvv": _scalar(mt),
        "vdv": _scalar(vd),
        "crest_factor": _scalar(cf),
        "mtvv_ratio": _scalar(mr),
        "vdv_ratio": _scalar(vr),
        "basic_method_sufficient": bool(ok) if ok.ndim == 0 else ok,
        "peak": _scalar(peak),
        "duration": duration,
    }


def assessment(aw: npt.ArrayLike, fs: float, tau: float = 1.0) -> dict[str, Any]:
    """ISO 2631-1:1997 clause 6 evaluation of a weighted acceleration record.

    Parameters
    ----------
    aw : array_like, shape (N,) or (..., N)
        Weighted acceleration in m/s^2 (output of :func:`apply_weighting`).
    fs : float
        Sampling rate in Hz.
    tau : float, optional
        Integration time of the running r.m.s. in s (1 s in the standard).

    Returns
    -------
    dict
        ``a_w`` (m/s^2), ``mtvv`` (m/s^2), ``vdv`` (m/s^1.75),
        ``crest_factor`` (peak / a_w), ``mtvv_ratio`` (MTVV / a_w),
        ``vdv_ratio`` (VDV / (a_w T^(1/4)), T = N / fs the duration),
        ``basic_method_sufficient`` (crest factor <= 9 and MTVV / a_w <= 1.5
        and VDV ratio <= 1.75; ISO 2631-1 6.2 and 6.3), ``peak``
        (max |aw|, m/s^2) and ``duration`` (T, s).  Values are floats / bool
        for a 1-D record, arrays of shape ``(...)`` otherwise.  For an
        all-zero record the ratios are NaN and the basic method is reported
        sufficient.
    """
    fs_v = _check_fs(fs)
    m = _window_length(fs_v, _check_positive(tau, "tau"))
    a = _as_signal(aw, "aw")
    sq = a * a
    return _assemble(
        a.shape[-1],
        fs_v,
        np.sum(sq, axis=-1),
        np.sum(sq * sq, axis=-1),
        np.max(np.abs(a), axis=-1),
        np.max(_window_sums(sq, m), axis=-1),
        m,
    )


def comfort_band(aw_value: float) -> list[str]:
    """ISO 2631-1:1997 Annex C comfort reactions whose band contains ``aw_value``.

    The bands overlap, so a value can lie in two of them.

    Parameters
    ----------
    aw_value : float
        Overall weighted r.m.s. acceleration in m/s^2 (>= 0, finite).

    Returns
    -------
    list of str
        Labels in increasing order, e.g. ``0.55 -> ["a little uncomfortable",
        "fairly uncomfortable"]``.  Bands: < 0.315 not uncomfortable;
        0.315-0.63 a little uncomfortable; 0.5-1 fairly uncomfortable;
        0.8-1.6 uncomfortable; 1.25-2.5 very uncomfortable; > 2 extremely
        uncomfortable (inner limits inclusive).
    """
    if isinstance(aw_value, (bool, np.bool_)):
        raise ParameterError(f"aw_value={aw_value!r} must be a finite number >= 0")
    try:
        v = float(aw_value)
    except (TypeError, ValueError):
        raise ParameterError(f"aw_value={aw_value!r} must be a finite number >= 0") from None
    if not math.isfinite(v) or v < 0.0:
        raise ParameterError(f"aw_value={aw_value!r} must be a finite number >= 0")
    labels = []
    for label, lo, hi in COMFORT_BANDS:
        if lo is None:
            inside = hi is not None and v < hi
        elif hi is None:
            inside = v > lo
        else:
            inside = lo <= v <= hi
        if inside:
            labels.append(label)
    return labels


def comfort_label(value: float) -> str:
    """Comfort reaction(s) of :func:`comfort_band` joined with ``" / "``.

    Parameters
    ----------
    value : float
        Overall weighted r.m.s. acceleration in m/s^2.

    Returns
    -------
    str
        E.g. ``"a little uncomfortable / fairly uncomfortable"`` for 0.55.
    """
    return " / ".join(comfort_band(value))


# --------------------------------------------------------------------------
# streaming assessment
# --------------------------------------------------------------------------
class RunningAssessment:
    """Online ISO 2631-1 evaluation of raw acceleration arriving in blocks.

    Each :meth:`update` weights the block with a :class:`WeightingFilter`
    and accumulates the sum of squares, the sum of fourth powers, the peak
    and the maximum running r.m.s. (a buffer of the last ``round(tau fs)``
    squared samples).  :meth:`result` equals :func:`assessment` applied to
    the whole weighted record (to rounding, ~1e-12 relative).

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wc"}
        Weighting.
    fs : float
        Sampling rate in Hz.
    tau : float, optional
        Integration time of the running r.m.s. in s.
    shape : tuple of int, optional
        Leading shape of the signals (e.g. ``(2,)`` for seat and body).

    Attributes
    ----------
    filter : WeightingFilter
    n_samples : int
        Number of samples received.
    """

    def __init__(self, name: str, fs: float, tau: float = 1.0, shape: tuple[int, ...] = ()) -> None:
        self.filter: WeightingFilter = WeightingFilter(name, fs, shape)
        self.fs: float = self.filter.fs
        self.tau: float = _check_positive(tau, "tau")
        self._m: int = _window_length(self.fs, self.tau)
        self.shape: tuple[int, ...] = self.filter.shape
        self.reset()

    def reset(self) -> None:
        """Forget all samples and return the filter to rest."""
        self.filter.reset()
        self.n_samples: int = 0
        self._sum2 = np.zeros(self.shape)
        self._sum4 = np.zeros(self.shape)
        self._peak = np.zeros(self.shape)
        self._max_ws = np.zeros(self.shape)
        self._buf = np.zeros(self.shape + (self._m,))

    def update(self, block: npt.ArrayLike) -> FloatArray:
        """Weight and accumulate the next block of raw acceleration.

        Parameters
        ----------
        block : array_like, shape ``shape + (n,)`` or ``shape``
            Unweighted acceleration in m/s^2 (``shape`` alone = one sample).

        Returns
        -------
        numpy.ndarray
            The weighted samples, same shape as ``block``.
        """
        y = self.filter.process(block)
        yb = y[..., np.newaxis] if y.shape == self.shape else y
        n = yb.shape[-1]
        if n == 0:
            return y
        sq = yb * yb
        self._sum2 = self._sum2 + np.sum(sq, axis=-1)
        self._sum4 = self._sum4 + np.sum(sq * sq, axis=-1)
        self._peak = np.maximum(self._peak, np.max(np.abs(yb), axis=-1))
        m = self._m
        local = np.concatenate([self._buf, sq], axis=-1)
        c0 = np.concatenate([np.zeros(self.shape + (1,)), np.cumsum(local, axis=-1)], axis=-1)
        ws = np.maximum(c0[..., m + 1 : m + 1 + n] - c0[..., 1 : 1 + n], 0.0)
        self._max_ws = np.maximum(self._max_ws, np.max(ws, axis=-1))
        self._buf = local[..., -m:].copy()
        self.n_samples += n
        return y

    def result(self) -> dict[str, Any]:
        """Assessment of everything received so far (same keys as :func:`assessment`).

        Raises
        ------
        ParameterError
            If no sample has been received yet.
        """
        if self.n_samples == 0:
            raise ParameterError("RunningAssessment.result(): no samples received yet (n_samples=0)")
        return _assemble(
            self.n_samples, self.fs, self._sum2, self._sum4, self._peak, self._max_ws, self._m
        )
