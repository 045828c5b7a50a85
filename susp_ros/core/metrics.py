"""Episode metrics: the paper's Table 3 rows, ISO 2631-1 values, g1..g17 and the objective.

One streaming accumulator, :class:`EpisodeAccumulator`, computes every
time-domain episode metric: the batch evaluator feeds it large time blocks of
every design at once, the ``iso_metrics`` node the samples of one design as they
arrive, ``susp bag metrics`` the samples of a recorded episode, so all give the
same numbers.  Its ISO 2631-1 values (weighted RMS, MTVV, VDV, crest factor) are
those of :class:`susp_ros.core.iso2631.MetricSums`, the package's one
implementation of them.  The fused numba kernel of :mod:`susp_ros.core.simulate`
is a compiled fast path of the same sums, handed over with
:meth:`EpisodeAccumulator.set_totals` (``tests/core/test_evaluate.py`` compares it at
1e-9 with the stepper path, which feeds this class).  The frequency-domain values of
:mod:`susp_ros.core.spectral_comfort` are a different quantity (expectations on
a random road, from the FRFs).

Definitions (every signal sampled at the plant rate, samples k = 0..N):

* ``seat_wrms`` / ``body_wrms``: RMS over the whole episode of the seat /
  sprung-mass (CG) vertical acceleration weighted with ISO 2631-1 Wk;
  ``*_mtvv`` (1 s running RMS), ``*_vdv``, ``seat_crest_factor`` (NaN for a
  zero seat signal, where peak / RMS is undefined): :mod:`susp_ros.core.iso2631`.
* ``*_max``: maximum absolute value over the episode of the raw signal.
* ``seat_jerk_max`` / ``body_jerk_max``: max |j| with the jerk taken as the
  backward difference of the sampled acceleration, j[k] = (a[k] - a[k-1]) fs,
  j[0] = 0 (:func:`backward_jerk`).
* ``travel_max[i]``: max |z_body(corner i) - Z_i|;
  ``wheel_disp_max[i]`` ("road holding" in the paper): max |Z_i|;
  ``tyre_defl_max[i]``: max |Z_i - Q_i|;
  ``tyre_load_ratio_max[i]``: max Kt |Z_i - Q_i| / static wheel load, the load from the
  model's static equilibrium under gravity (:func:`static_wheel_loads`).
* ``actuator_force_max[i]`` / ``actuator_force_rms[i]``: max |F_i| and RMS of F_i
  over the samples, F_i being the force acting over the step that ends at the sample
  (N; 0 in passive episodes).
* ``actuator_power_mean[i]`` / ``actuator_power_max[i]``: mean and max over the
  samples of the mechanical power |F_i (zb_i' - zw_i')| (W), with the
  suspension's extension rate at the sample (``travel_rate_i``).
* ``natural_freq_hz``: damped frequency of the lowest body (bounce/pitch)
  mode of the passive suspension (see :func:`body_mode_frequency`).
* ``front_ride_freq_hz`` / ``rear_ride_freq_hz``: ride frequencies of a
  front / rear corner, sqrt(k_ride / m_corner) / (2 pi), ride rate
  k_ride = K Kt / (K + Kt), corner sprung mass M b / (2 (a + b)) at the front
  and M a / (2 (a + b)) at the rear (Gillespie 1992, ch. 6).
* Constraints (feasible when g_i <= 0; paper's values):
  g1 = seat_wrms - 0.315 m/s^2; g2..g5 = travel_max[i] - 0.127 m;
  g6 = seat_acc_max - 4.5 m/s^2; g7..g10 = tyre_defl_max[i] - 0.0508 m;
  g11..g14 = wheel_disp_max[i] - 0.07 m; g15 = max(0.8 - fn, fn - 1.5) Hz;
  g16 = seat_jerk_max - 18 m/s^3; g17 = rear_ride_freq - front_ride_freq Hz.
* Objective (eqs. 16-17): Y = seat_wrms + alpha * sum_i max(0, g_i).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import iso2631
from .model import N_STATE, OUT, OUTPUT_NAMES, FullCarModel
from .params import DESIGN_NAMES

__all__ = [
    "Limits",
    "EpisodeAccumulator",
    "body_mode_frequency",
    "ride_frequencies",
    "constraints",
    "objective",
    "METRIC_KEYS",
    "CORNER_KEYS",
    "G_COUNT",
    "FAILED_OBJECTIVE",
]

G_COUNT = 17
#: objective reported for a diverging or failed episode (large, finite)
FAILED_OBJECTIVE = 1.0e9
#: the magnitude of an output at or beyond which the response counts as diverged: none but infinity (NaN
#: too), so a finite response, however large, is computed (a 1e6 m bump's 1.9e8 m/s^2); a growing one is
#: found from the episode's own closed loop (:func:`susp_ros.core.evaluate.evaluate_plan`)
DIVERGED = float("inf")

#: scalar metrics (Table 3 and ISO 2631-1 extras)
METRIC_KEYS: tuple[str, ...] = (
    "seat_wrms", "body_wrms", "seat_acc_max", "body_acc_max", "seat_disp_max", "body_disp_max",
    "pitch_max_rad", "pitch_max_deg", "pitch_acc_max", "roll_max_rad", "roll_max_deg", "roll_acc_max",
    "seat_jerk_max", "body_jerk_max", "natural_freq_hz", "front_ride_freq_hz", "rear_ride_freq_hz",
    "seat_mtvv", "seat_vdv", "seat_crest_factor", "body_mtvv", "body_vdv",
)
#: per-corner metrics, arrays of 4 in corner order FL, RL, FR, RR
CORNER_KEYS: tuple[str, ...] = (
    "travel_max", "wheel_disp_max", "tyre_defl_max", "tyre_load_ratio_max", "actuator_force_max",
    "actuator_force_rms", "actuator_power_mean", "actuator_power_max",
)

_G = 9.80665
_MAXED = (
    ["seat_acc", "body_acc", "seat_disp", "body_disp", "pitch", "pitch_acc", "roll", "roll_acc",
     "seat_jerk", "body_jerk"]
    + [f"travel_{i}" for i in range(1, 5)] + [f"wheel_disp_{i}" for i in range(1, 5)]
    + [f"tyre_defl_{i}" for i in range(1, 5)] + [f"force_{i}" for i in range(1, 5)]
    + [f"travel_rate_{i}" for i in range(1, 5)]
)
#: output rows the accumulator needs, in this order
NEEDED_OUTPUTS: tuple[int, ...] = tuple(OUT[n] for n in _MAXED)
_ROW = {n: i for i, n in enumerate(_MAXED)}
_ACC_ROWS = [_ROW["seat_acc"], _ROW["body_acc"]]
_JERK_ROWS = [_ROW["seat_jerk"], _ROW["body_jerk"]]
_FORCE_ROWS = [_ROW[f"force_{i}"] for i in range(1, 5)]
_RATE_ROWS = [_ROW[f"travel_rate_{i}"] for i in range(1, 5)]


@dataclass(frozen=True)
class Limits:
    """Constraint limits of the paper and the penalty factor alpha."""

    seat_wrms: float = 0.315       # m/s^2
    travel: float = 0.127          # m
    seat_acc: float = 4.5          # m/s^2
    tyre_defl: float = 0.0508      # m
    wheel_disp: float = 0.07       # m
    freq_band: tuple[float, float] = (0.8, 1.5)  # Hz
    seat_jerk: float = 18.0        # m/s^3
    alpha: float = 10000.0         # penalty factor (the paper: 8000-10000)


def body_mode_frequency(model: FullCarModel, eig: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Damped frequency (Hz) of the lowest body bounce/pitch mode, per design.

    Modes are the eigenvectors of the passive A.  A mode counts as a body
    bounce/pitch mode when the kinetic-energy share of Z and theta in its
    position part exceeds that of the seat, of roll and of the wheels.  The
    smallest damped frequency |Im(lambda)| / (2 pi) among them is returned.
    ``eig``: ``np.linalg.eig(model.A)`` if the caller has it already.
    """
    A = model.A
    lam, vec = np.linalg.eig(A) if eig is None else eig
    pos = vec[:, 0::2, :]  # (P, 8, 16) positions of each mode
    mdiag = np.diag(model.M)[None, :, None]
    e = mdiag * np.abs(pos) ** 2
    e = e / e.sum(axis=1, keepdims=True)
    groups = np.stack([e[:, 0], e[:, 1] + e[:, 3], e[:, 2], e[:, 4:].sum(axis=1)], axis=1)  # (P,4,16)
    is_body = (np.argmax(groups, axis=1) == 1) & (lam.imag > 0)
    f = np.where(is_body, np.abs(lam.imag) / (2 * np.pi), np.inf)
    out = f.min(axis=1)
    return np.where(np.isfinite(out), out, np.nan)


def ride_frequencies(model: FullCarModel) -> tuple[np.ndarray, np.ndarray]:
    """Front and rear corner ride frequencies (Hz) per design (Gillespie's definition)."""
    v = model.vehicle
    x = model.designs
    kf, kr = x[:, DESIGN_NAMES.index("kf")], x[:, DESIGN_NAMES.index("kr")]
    rf = kf * v.kt / (kf + v.kt)
    rr = kr * v.kt / (kr + v.kt)
    mf = v.m * v.b / (2 * v.wheelbase)
    mr = v.m * v.a / (2 * v.wheelbase)
    return np.sqrt(rf / mf) / (2 * np.pi), np.sqrt(rr / mr) / (2 * np.pi)


def static_wheel_loads(model: FullCarModel) -> np.ndarray:
    """Static vertical tyre load per corner (N), shape (P, 4), from the model's static equilibrium.

    Under gravity the model settles at ``K q0 = f_g`` with the generalised gravity force
    ``f_g = -g [Mp, M, 0, 0, M1, M2, M3, M4]`` (gravity acts at the CG, so it has no roll
    or pitch moment; the seat mass hangs on its own spring), and the tyre of corner i
    carries ``-Kt Z_i0``.  The four loads sum to the weight and balance its moments, and
    they split as the stiffnesses do: a full car on four springs is statically
    indeterminate, so a lever rule (which ignores the front/rear roll-stiffness split) is
    off by up to about 1 %.
    """
    v = model.vehicle
    f = -_G * np.array([v.mp, v.m, 0.0, 0.0, v.m_front, v.m_rear, v.m_front, v.m_rear])
    q0 = np.linalg.solve(model.K, np.broadcast_to(f, (model.K.shape[0], 8))[..., None])[..., 0]
    return -v.kt * q0[:, 4:]


def constraints(m: Mapping[str, Any], limits: Limits = Limits()) -> np.ndarray:
    """Constraint values g1..g17, shape (P, 17); feasible where all <= 0."""
    P = np.asarray(m["seat_wrms"]).shape[0]
    g = np.empty((P, G_COUNT))
    g[:, 0] = m["seat_wrms"] - limits.seat_wrms
    g[:, 1:5] = m["travel_max"] - limits.travel
    g[:, 5] = m["seat_acc_max"] - limits.seat_acc
    g[:, 6:10] = m["tyre_defl_max"] - limits.tyre_defl
    g[:, 10:14] = m["wheel_disp_max"] - limits.wheel_disp
    fn = m["natural_freq_hz"]
    lo, hi = limits.freq_band
    g[:, 14] = np.maximum(lo - fn, fn - hi)
    g[:, 15] = m["seat_jerk_max"] - limits.seat_jerk
    g[:, 16] = m["rear_ride_freq_hz"] - m["front_ride_freq_hz"]
    return g


def objective(seat_wrms: np.ndarray, g: np.ndarray, limits: Limits = Limits()) -> np.ndarray:
    """Penalised objective of eqs. 16-17, Y = f + alpha sum max(0, g_i)."""
    return seat_wrms + limits.alpha * np.maximum(g, 0.0).sum(axis=1)


def backward_jerk(acc: np.ndarray, fs: float, prev: np.ndarray | None = None) -> np.ndarray:
    """Jerk as the backward difference of sampled acceleration, time on the last axis.

    ``j[k] = (a[k] - a[k-1]) * fs``; ``prev`` is the sample before the block
    (default: the first sample itself, giving j = 0 at the start).
    """
    acc = np.asarray(acc, dtype=float)
    p = acc[..., :1] if prev is None else np.asarray(prev, dtype=float)[..., None]
    if acc.shape[-1] == 1:  # one sample (the plant's step): the same two operations, fewer calls
        return (acc - p) * fs
    d = np.empty_like(acc)  # np.diff(acc, prepend=p), without concatenating
    np.subtract(acc[..., :1], p, out=d[..., :1])
    np.subtract(acc[..., 1:], acc[..., :-1], out=d[..., 1:])
    return d * fs


@dataclass
class EpisodeAccumulator:
    """Streaming accumulator of every episode metric for P designs.

    Feed it blocks of the needed output rows (see :data:`NEEDED_OUTPUTS`) in
    time order with :meth:`update`; :meth:`result` gives the metrics of what
    has been fed so far.  The ISO 2631-1 values of the seat and the body are a
    :class:`~susp_ros.core.iso2631.RunningAssessment` of shape (P, 2), the
    package's one implementation of them.

    Parameters
    ----------
    P : int
        Number of designs (signals) accumulated in parallel.
    fs : float
        Sample rate (Hz).
    mtvv_tau : float
        Integration time of the running RMS for MTVV (s), ISO 2631-1: 1 s.
    compiled_filter : bool
        Weight with the compiled cascade (numba), the same numbers bit for bit
        (:class:`~susp_ros.core.iso2631.WeightingFilter`'s ``compiled``).
    """

    P: int
    fs: float
    mtvv_tau: float = 1.0
    compiled_filter: bool = False
    _iso: iso2631.RunningAssessment = field(init=False, repr=False)
    _max: np.ndarray = field(init=False, repr=False)
    _n: int = field(init=False, default=0)
    _last_acc: np.ndarray = field(init=False, repr=False)
    _finite: np.ndarray = field(init=False, repr=False)
    _force: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._iso = iso2631.RunningAssessment("Wk", self.fs, self.mtvv_tau, shape=(self.P, 2),
                                              compiled=self.compiled_filter)
        self._max = np.zeros((self.P, len(_MAXED)))
        self._finite = np.ones(self.P, dtype=bool)
        self._last_acc = np.zeros((self.P, 2))
        # per corner: sum F^2, sum |F v|, max |F v|
        self._force = np.zeros((self.P, 12))

    @property
    def samples(self) -> int:
        """Samples accumulated so far."""
        return self._n

    def update(self, y: np.ndarray) -> None:
        """Add a block of samples, ``y`` of shape (P, len(NEEDED_OUTPUTS), nb).

        Any block size gives the same numbers (to rounding): the filter and the
        running sums carry their state across blocks.
        """
        nb = y.shape[-1]
        if nb == 0:
            return
        # max |y| as max(max y, 0 - min y): two reductions, no |y| temporary; NaN propagates; 0 - min y, not
        # -min y, and the tie goes to the second argument: an all-zero row (a passive episode's forces) is +0.0
        ymax = np.maximum(y.max(axis=2), 0.0 - y.min(axis=2))
        with np.errstate(invalid="ignore"):
            fin = (ymax < DIVERGED).all(axis=1)  # False for NaN and inf
        self._finite &= fin
        np.maximum(self._max, ymax, out=self._max)
        acc = y[:, _ACC_ROWS, :]
        if not fin.all():
            # a diverged design (its result is discarded: objective FAILED_OBJECTIVE);
            # feed the weighting filter finite zeros for it so the others go on
            acc = np.where(fin[:, None, None], acc, 0.0)
        # max |jerk| of the block, the jerk from the one backward difference (continued across blocks)
        d = np.abs(backward_jerk(acc, self.fs, self._last_acc if self._n else None)).max(axis=2)
        self._last_acc = acc[:, :, -1].copy()
        self._max[:, _JERK_ROWS] = np.maximum(self._max[:, _JERK_ROWS], d)
        self._iso.update(acc)
        f = y[:, _FORCE_ROWS, :]
        pw = np.abs(f * y[:, _RATE_ROWS, :])
        self._force[:, 0:4] += (f * f).sum(axis=2)
        self._force[:, 4:8] += pw.sum(axis=2)
        np.maximum(self._force[:, 8:12], pw.max(axis=2), out=self._force[:, 8:12])
        self._n += nb

    # -- for the fused kernel (simulate.fused_modal_metrics), which computes the same sums
    acc_rows = property(lambda self: list(_ACC_ROWS), doc="Rows of seat and body acceleration in the blocks.")
    jerk_rows = property(lambda self: list(_JERK_ROWS),
                         doc="Rows of seat and body jerk (left zero in the blocks, computed here).")
    force_rows = property(lambda self: list(_FORCE_ROWS), doc="Rows of the actuator forces F1..F4.")
    rate_rows = property(lambda self: list(_RATE_ROWS),
                         doc="Rows of the suspension extension rates (for the actuator power).")
    filter_sos = property(lambda self: self._iso.filter.sos, doc="Second-order sections of the Wk filter.")
    window = property(lambda self: self._iso.sums.window, doc="Samples of the MTVV running-RMS window.")

    def set_totals(self, ymax: np.ndarray, stats: np.ndarray, finite: np.ndarray, samples: int,
                   force: np.ndarray | None = None) -> None:
        """Take the totals of a whole episode computed elsewhere (the fused kernel).

        ``ymax`` (P, rows) max |y| (jerk rows: max |jerk|); ``stats`` (P, 8): sums of
        squares and of fourth powers of the weighted seat/body accelerations, their
        peaks, and their largest running window sums of squares
        (:meth:`~susp_ros.core.iso2631.MetricSums.set_totals`); ``force`` (P, 12) per
        corner sum F^2, sum |F v| and max |F v| (None: zeros, a passive episode).
        Only :meth:`result` may follow (the streaming state is not set).
        """
        self._force = np.zeros((ymax.shape[0], 12)) if force is None else np.array(force, dtype=float)
        self._max = np.array(ymax, dtype=float)
        self._iso.sums.set_totals(samples, stats[:, 0:2], stats[:, 2:4], stats[:, 4:6], stats[:, 6:8])
        self._finite = np.array(finite, dtype=bool)
        self._n = int(samples)

    def take(self, other: EpisodeAccumulator, idx: np.ndarray) -> None:
        """Overwrite designs ``idx`` with the totals of ``other`` (which holds exactly those designs)."""
        for name in ("_max", "_finite", "_force"):
            getattr(self, name)[idx] = getattr(other, name)
        self._iso.sums.take(other._iso.sums, idx)

    def running(self) -> dict[str, np.ndarray]:
        """Values so far (for progress displays): weighted RMS of seat and body,
        the seat's running RMS over the last tau and the max |seat acceleration|."""
        sums = self._iso.sums
        wrms = sums.a_w if self._n else np.zeros((self.P, 2))
        return {"seat_wrms": wrms[:, 0], "body_wrms": wrms[:, 1],
                "seat_running_rms": np.sqrt(sums.current_window()[:, 0] / sums.window),
                "seat_acc_max": self._max[:, _ROW["seat_acc"]].copy()}

    def result(self, model: FullCarModel, limits: Limits = Limits()) -> dict[str, np.ndarray]:
        """All metrics, g and the objective, as arrays with leading axis P."""
        n = max(self._n, 1)
        mx = self._max
        r: dict[str, np.ndarray] = {}
        for k, row in (("seat_acc_max", "seat_acc"), ("body_acc_max", "body_acc"),
                       ("seat_disp_max", "seat_disp"), ("body_disp_max", "body_disp"),
                       ("pitch_max_rad", "pitch"), ("pitch_acc_max", "pitch_acc"),
                       ("roll_max_rad", "roll"), ("roll_acc_max", "roll_acc"),
                       ("seat_jerk_max", "seat_jerk"), ("body_jerk_max", "body_jerk")):
            r[k] = mx[:, _ROW[row]].copy()
        r["pitch_max_deg"] = np.degrees(r["pitch_max_rad"])
        r["roll_max_deg"] = np.degrees(r["roll_max_rad"])
        for k, q in (("travel_max", "travel"), ("wheel_disp_max", "wheel_disp"),
                     ("tyre_defl_max", "tyre_defl"), ("actuator_force_max", "force")):
            r[k] = mx[:, [_ROW[f"{q}_{i}"] for i in range(1, 5)]]
        r["actuator_force_rms"] = np.sqrt(self._force[:, 0:4] / n)
        r["actuator_power_mean"] = self._force[:, 4:8] / n
        r["actuator_power_max"] = self._force[:, 8:12].copy()
        r["tyre_load_ratio_max"] = r["tyre_defl_max"] * model.vehicle.kt / static_wheel_loads(model)
        r["natural_freq_hz"] = body_mode_frequency(model)
        r["front_ride_freq_hz"], r["rear_ride_freq_hz"] = ride_frequencies(model)
        iso = self._iso.sums
        for signal, col in (("seat", 0), ("body", 1)):
            r[f"{signal}_wrms"] = iso.a_w[:, col]
            r[f"{signal}_mtvv"] = iso.mtvv[:, col]
            r[f"{signal}_vdv"] = iso.vdv[:, col]
        r["seat_crest_factor"] = iso.crest_factor[:, 0]
        g = constraints(r, limits)
        obj = objective(r["seat_wrms"], g, limits)
        ok = self._finite & np.all(np.isfinite(g), axis=1) & np.isfinite(obj)
        r["g"] = g
        r["objective"] = np.where(ok, obj, FAILED_OBJECTIVE)
        r["feasible"] = ok & np.all(g <= 0.0, axis=1)
        r["ok"] = ok
        return r


def state_dim_check(x: np.ndarray) -> None:
    """Raise ValueError unless ``x`` has the state dimension on its last axis."""
    if x.shape[-1] != N_STATE:
        raise ValueError(f"state must have {N_STATE} entries, got shape {x.shape}")


__all__ += ["NEEDED_OUTPUTS", "static_wheel_loads", "OUTPUT_NAMES", "backward_jerk"]
