"""ISO 2631-1:1997 clause 6 (vibration evaluation) metrics of a weighted acceleration, and Annex C.

One implementation: :class:`MetricSums`.  It accumulates, block by block, the
sums every metric of clause 6 follows from: the number of samples ``n``, the
sum of squares, the sum of fourth powers, the peak ``max |a_w|`` and the
largest sum of squares over a window of ``M = round(tau fs)`` samples.  Every
other path is a use of it:

* :func:`assessment`, :func:`weighted_rms`, :func:`running_rms`, :func:`mtvv`,
  :func:`vdv`, :func:`crest_factor`: the whole record fed to one
  :class:`MetricSums` (in blocks of 65536 samples);
* :class:`RunningAssessment`: a :class:`~.weighting.WeightingFilter` followed
  by a :class:`MetricSums`;
* :class:`susp_ros.core.metrics.EpisodeAccumulator` (seat and body of P
  designs): a :class:`RunningAssessment` of shape ``(P, 2)``;
* the fused numba kernel of :mod:`susp_ros.core.simulate` accumulates the
  same four sums in compiled code and hands them over with
  :meth:`MetricSums.set_totals`; it is tested against this class.

Definitions (``a`` the weighted acceleration in m/s^2 sampled at ``fs`` Hz,
``n`` samples, duration ``T = n / fs``):

* weighted r.m.s. ``a_w = sqrt(sum(a^2) / n)`` (6.1, eq. 1);
* running r.m.s. ``sqrt(sum(a[k-M+1 .. k]^2) / M)`` (6.3.1, eq. 2, linear
  integration over ``tau``, the signal taken as zero before the record);
  MTVV is its maximum;
* ``VDV = (sum(a^4) / fs)^(1/4)`` in m/s^1.75 (6.3.2);
* crest factor ``peak / a_w`` (6.2), ``MTVV / a_w`` and
  ``VDV / (a_w T^(1/4))`` (6.3); the basic method is sufficient when the
  crest factor is at most 9 and the ratios at most 1.5 and 1.75.

**A zero signal** (``a_w = 0``): the crest factor and both ratios are
``peak / 0`` with ``peak = 0``, undefined, and are reported as NaN (the
standard defines them as ratios to ``a_w`` and gives no value for
``a_w = 0``; 0 would claim a perfectly smooth signal has a crest factor
below that of a sine).  NaN triggers none of the rules, so the basic method
is reported sufficient: there is nothing to add to ``a_w = 0``.
"""
from __future__ import annotations

from typing import Any, Final

import numpy as np
import numpy.typing as npt

from ...errors import ParameterError
from ..rules import Rule, check_real
from .weighting import FloatArray, WeightingFilter, _as_signal, _check_fs

__all__ = [
    "COMFORT_BANDS",
    "MetricSums",
    "window_length",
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

Metric = float | FloatArray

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

# Samples per block when a whole record is fed to MetricSums (bounds its temporaries).
_CHUNK: Final[int] = 1 << 16

_TAU_RULE: Final[Rule] = Rule(0.0, lo_open=True, unit="s", text="integration time of the running r.m.s.")
_AW_RULE: Final[Rule] = Rule(0.0, unit="m/s^2", text="overall weighted r.m.s. acceleration")


def window_length(fs: float, tau: float) -> int:
    """Samples ``M = round(tau fs)`` of the running r.m.s. window (ISO 2631-1 eq. 2).

    Raises
    ------
    ParameterError
        ``fs`` or ``tau`` not a positive finite number, or ``tau fs`` rounding to 0.
    """
    fs_v = _check_fs(fs)
    tau_v = check_real("tau", tau, _TAU_RULE)
    m = int(round(tau_v * fs_v))
    if m < 1:
        raise ParameterError(
            f"tau = {tau!r} s is shorter than one sample at fs = {fs!r} Hz (tau*fs must round to >= 1)"
        )
    return m


def _scalar(v: FloatArray) -> Metric:
    return float(v) if v.ndim == 0 else v


def _ratio(num: FloatArray, a_w: FloatArray) -> FloatArray:
    """``num / a_w``, NaN where ``a_w = 0`` (undefined; see the module docstring)."""
    pos = a_w > 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(pos, num / np.where(pos, a_w, 1.0), np.nan)


class MetricSums:
    """The running sums of a weighted acceleration that every clause 6 metric follows from.

    Parameters
    ----------
    fs : float
        Sampling rate in Hz.
    tau : float, optional
        Integration time of the running r.m.s. in s (1 s in the standard).
    shape : tuple of int, optional
        Leading shape of the signals; blocks passed to :meth:`add` have shape
        ``shape + (n,)``.

    Attributes
    ----------
    n : int
        Samples accumulated.
    sum2, sum4, peak, max_window : numpy.ndarray, shape ``shape``
        ``sum(a^2)``, ``sum(a^4)``, ``max |a|`` and the largest sum of squares
        over ``window`` consecutive samples (zeros before the first sample).
    window : int
        ``M = round(tau fs)``.
    """

    def __init__(self, fs: float, tau: float = 1.0, shape: tuple[int, ...] = ()) -> None:
        self.window: int = window_length(fs, tau)
        self.fs: float = float(fs)
        self.tau: float = float(tau)
        self.shape: tuple[int, ...] = tuple(shape)
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        self.n: int = 0
        self.sum2: FloatArray = np.zeros(self.shape)
        self.sum4: FloatArray = np.zeros(self.shape)
        self.peak: FloatArray = np.zeros(self.shape)
        self.max_window: FloatArray = np.zeros(self.shape)
        # cumulative sums of squares at the last M + 1 samples, relative to the last one
        # (the last entry is 0, and no sum grows with the record)
        self._ring: FloatArray = np.zeros(self.shape + (self.window + 1,))

    def add(self, a: FloatArray) -> FloatArray:
        """Accumulate the next block ``a`` (shape ``shape + (n,)``, weighted, finite).

        Returns
        -------
        numpy.ndarray, shape ``shape + (n,)``
            The sum of squares over the window ending at each sample of the
            block (>= 0), whose square root over ``M`` is the running r.m.s.
        """
        n = a.shape[-1]
        if n == 0:
            return np.zeros(a.shape)
        sq = a * a
        self.sum2 = self.sum2 + sq.sum(axis=-1)
        self.sum4 = self.sum4 + (sq * sq).sum(axis=-1)
        # max |a| as max(max a, -min a): no |a| temporary
        self.peak = np.maximum(self.peak, np.maximum(a.max(axis=-1), -a.min(axis=-1)))
        m = self.window
        ws = np.empty(sq.shape)
        # window sums from cumulative sums over at most M samples at a time, re-based on the
        # last sample: a large past leaves no rounding error once it is two windows old
        for k in range(0, n, m):
            part = sq[..., k:k + m]
            ln = part.shape[-1]
            ext = np.concatenate([self._ring, np.cumsum(part, axis=-1)], axis=-1)
            ws[..., k:k + ln] = ext[..., m + 1:] - ext[..., 1:ln + 1]
            self._ring = ext[..., ln:] - ext[..., -1:]
        np.maximum(ws, 0.0, out=ws)
        self.max_window = np.maximum(self.max_window, ws.max(axis=-1))
        self.n += n
        return ws

    def set_totals(self, n: int, sum2: npt.ArrayLike, sum4: npt.ArrayLike, peak: npt.ArrayLike,
                   max_window: npt.ArrayLike) -> None:
        """Take the sums of a whole record computed elsewhere (the fused kernel).

        Only the metrics may follow (the window of the last samples is not known:
        :meth:`add` and :meth:`current_window` are not meaningful afterwards).
        """
        self.n = int(n)
        self.sum2, self.sum4, self.peak, self.max_window = (
            np.array(v, dtype=float).reshape(self.shape) for v in (sum2, sum4, peak, max_window))

    def take(self, other: MetricSums, idx: Any) -> None:
        """Overwrite the signals ``idx`` (an index of the leading axes) with those of ``other``."""
        for name in ("sum2", "sum4", "peak", "max_window", "_ring"):
            getattr(self, name)[idx] = getattr(other, name)

    def current_window(self) -> FloatArray:
        """Sum of squares over the last ``window`` samples (the running r.m.s. now is
        ``sqrt(current_window() / window)``)."""
        return np.maximum(-self._ring[..., 0], 0.0)

    def _require_samples(self) -> int:
        if self.n == 0:
            raise ParameterError("no samples received yet (n_samples=0): no ISO 2631-1 metric")
        return self.n

    @property
    def a_w(self) -> FloatArray:
        """Weighted r.m.s. ``sqrt(sum2 / n)`` (m/s^2)."""
        return np.sqrt(self.sum2 / self._require_samples())

    @property
    def mtvv(self) -> FloatArray:
        """Maximum transient vibration value ``sqrt(max_window / M)`` (m/s^2)."""
        return np.sqrt(self.max_window / self.window)

    @property
    def vdv(self) -> FloatArray:
        """Vibration dose value ``(sum4 / fs)^(1/4)`` (m/s^1.75)."""
        return (self.sum4 / self.fs) ** 0.25

    @property
    def crest_factor(self) -> FloatArray:
        """``peak / a_w``; NaN for a zero signal."""
        return _ratio(self.peak, self.a_w)

    def result(self) -> dict[str, Any]:
        """Every metric, as :func:`assessment` returns them.

        Raises
        ------
        ParameterError
            If no sample has been received yet.
        """
        a_w = self.a_w
        duration = self.n / self.fs
        mt, vd = self.mtvv, self.vdv
        cf = _ratio(self.peak, a_w)
        mr = _ratio(mt, a_w)
        vr = _ratio(vd, a_w * duration**0.25)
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
            "peak": _scalar(self.peak),
            "duration": duration,
        }


def _record(aw: npt.ArrayLike, fs: float, tau: float = 1.0,
            keep: list[FloatArray] | None = None) -> MetricSums:
    """A whole weighted record fed to one :class:`MetricSums` (window sums appended to ``keep``)."""
    a = _as_signal(aw, "aw")
    sums = MetricSums(fs, tau, a.shape[:-1])
    for start in range(0, a.shape[-1], _CHUNK):
        ws = sums.add(a[..., start:start + _CHUNK])
        if keep is not None:
            keep.append(ws)
    return sums


# The record functions below take ``aw``: the weighted acceleration in m/s^2, shape (..., N)
# with time on the last axis (finite, N >= 1); ``fs`` the sampling rate in Hz; ``tau`` the
# integration time of the running r.m.s. in s.  They return arrays of shape (...).

def weighted_rms(aw: npt.ArrayLike, fs: float | None = None) -> FloatArray:
    """Weighted r.m.s. ``a_w = sqrt(mean(aw**2))`` over the whole record (ISO 2631-1 eq. 1), m/s^2.

    ``fs`` is only validated (the r.m.s. of uniformly sampled data does not depend on it).
    """
    return _record(aw, 1.0 if fs is None else fs).a_w


def running_rms(aw: npt.ArrayLike, fs: float, tau: float = 1.0) -> FloatArray:
    """Running r.m.s. with linear integration (ISO 2631-1:1997 eq. 2) at every sample, m/s^2.

    ``a_w(t0) = sqrt( (1/tau) * integral_{t0 - tau}^{t0} a_w(t)^2 dt )``,
    evaluated as ``sqrt(sum(aw[k-M+1 .. k]**2) / M)`` with ``M = round(tau * fs)``
    samples.  Before ``tau`` has elapsed (``k < M - 1``) the sum starts at the
    first sample and is still divided by ``M``: the signal is taken as zero
    before the record starts, as the standard's integral implies.  Shape (..., N).
    """
    keep: list[FloatArray] = []
    sums = _record(aw, fs, tau, keep)
    return np.sqrt(np.concatenate(keep, axis=-1) / sums.window)


def mtvv(aw: npt.ArrayLike, fs: float, tau: float = 1.0) -> FloatArray:
    """Maximum transient vibration value MTVV (ISO 2631-1:1997 6.3.1): max of :func:`running_rms`, m/s^2.

    For a record shorter than ``tau`` this is ``sqrt(sum(aw**2) / (tau fs))``.
    """
    return _record(aw, fs, tau).mtvv


def vdv(aw: npt.ArrayLike, fs: float) -> FloatArray:
    """Fourth power vibration dose value ``VDV = (sum(aw**4) / fs) ** 0.25`` (ISO 2631-1:1997 6.3.2), m/s^1.75."""
    return _record(aw, fs).vdv


def crest_factor(aw: npt.ArrayLike) -> FloatArray:
    """Crest factor ``max|aw| / a_w`` (ISO 2631-1:1997 6.2), dimensionless; NaN for an all-zero record."""
    return _record(aw, 1.0).crest_factor


def assessment(aw: npt.ArrayLike, fs: float, tau: float = 1.0) -> dict[str, Any]:
    """ISO 2631-1:1997 clause 6 evaluation of a weighted acceleration record.

    Parameters
    ----------
    aw : array_like, shape (N,) or (..., N)
        Weighted acceleration in m/s^2 (output of :func:`~.weighting.apply_weighting`).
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
    return _record(aw, fs, tau).result()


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
    v = check_real("aw_value", aw_value, _AW_RULE)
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
    """Comfort reaction(s) of :func:`comfort_band` joined with ``" / "``,
    e.g. ``"a little uncomfortable / fairly uncomfortable"`` for 0.55 m/s^2."""
    return " / ".join(comfort_band(value))


class RunningAssessment:
    """Online ISO 2631-1 evaluation of raw acceleration arriving in blocks.

    Each :meth:`update` weights the block with a :class:`~.weighting.WeightingFilter`
    and adds it to a :class:`MetricSums`; :meth:`result` equals :func:`assessment`
    applied to the whole weighted record (to rounding, ~1e-12 relative).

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
    compiled : bool, optional
        The filter's (:class:`~.weighting.WeightingFilter`).

    Attributes
    ----------
    filter : WeightingFilter
    sums : MetricSums
    """

    def __init__(self, name: str, fs: float, tau: float = 1.0, shape: tuple[int, ...] = (), *,
                 compiled: bool = False) -> None:
        self.filter: WeightingFilter = WeightingFilter(name, fs, shape, compiled=compiled)
        self.fs: float = self.filter.fs
        self.shape: tuple[int, ...] = self.filter.shape
        self.sums: MetricSums = MetricSums(self.fs, tau, self.shape)
        self.tau: float = self.sums.tau

    @property
    def n_samples(self) -> int:
        """Number of samples received."""
        return self.sums.n

    def reset(self) -> None:
        """Forget all samples and return the filter to rest."""
        self.filter.reset()
        self.sums.reset()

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
        self.sums.add(y[..., np.newaxis] if y.shape == self.shape else y)
        return y

    def result(self) -> dict[str, Any]:
        """Assessment of everything received so far (same keys as :func:`assessment`).

        Raises
        ------
        ParameterError
            If no sample has been received yet.
        """
        return self.sums.result()
