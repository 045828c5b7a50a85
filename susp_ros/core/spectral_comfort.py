"""Spectral ride comfort of the 8-DOF model on ISO 8608 random roads (no time simulation).

Built on the frequency response functions of :mod:`susp_ros.core.frequency`
(closed loop ``F = -K x``, modal form, one road as the car sees it: the rear
wheel delayed by ``tau = (a + b) / v``, two tracks with coherence ``rho``).

Spectral ride comfort
---------------------
For an ISO 8608 road (:class:`~susp_ros.core.road.ISO8608Road`: displacement
PSD ``Gd(n) = Gd(n0) (n/n0)^-w`` per cycle/m, n0 = 0.1 cycle/m, on the band
``n_min .. n_max``) at speed ``v`` the temporal one-sided PSD of each track is
``Gq(f) = Gd(f / v) / v`` (m^2/Hz) on ``f = v n_min .. v n_max``.  The mean
square of an output is::

    sigma^2 = int_{v n_min}^{v n_max} Gq(f) |W(f)|^2 (|H_L|^2 + |H_R|^2 + 2 rho Re(H_L H_R*)) df

with ``W = Wk`` (the exact analog ISO 2631-1 weighting of
:func:`~susp_ros.core.iso2631.analog_response`) for ``seat_wrms`` and
``body_wrms``, ``W = 1`` for plain RMS values and ``W = j w`` for jerk.  The
integral is a composite Gauss-Legendre rule in ``ln f`` (:class:`Quadrature`,
default 30 panels per decade of 6 nodes each, 435 nodes at 20 m/s).  Against
120 panels of 8 nodes the largest relative change of any metric was 1.9e-5
(passive: 300 random Table 2 designs, the paper's four and the least damped
corner of the box, 10-40 m/s) and 2e-10 (LQR); the issue asks for 1e-4 and
``tests/core/test_frequency.py`` checks it.  The sums run in a compiled numba
kernel (numpy fallback, same numbers to 1e-14) in parallel threads.

The expectation over road realisations of the time-domain mean square of a
long episode equals sigma^2 (the sinusoid superposition of
:class:`ISO8608Road` puts the exact band power in each sub-band); a test
compares both within the sampling confidence interval.  Not modelled: the
sampled-data controller of the time domain (force held over a plant step and
computed from the previous state) — the frequency domain uses the continuous
law ``F = -K x``.

Constraints on random roads
---------------------------
A maximum of a stationary random signal is not defined (it grows with the
episode length), so the paper's max constraints are applied to the
:data:`PEAK_FACTOR` (3) sigma value, the level a Gaussian signal exceeds 0.27 %
of the time: g1 = seat_wrms - 0.315 (as in the time domain); g2..g5 =
3 sigma(travel) - 0.127 m; g6 = 3 sigma(seat acc) - 4.5 m/s^2; g7..g10 =
3 sigma(tyre deflection) - 0.0508 m; g15 (body mode band) and g17 (ride
frequencies) as in the time domain (properties of the design).  Not applied
(NaN, :data:`G_APPLIED` lists the others):

* g11..g14 (|Z_i| <= 0.07 m, "road holding"): on a random road the wheel
  follows the road's long waves, so |Z_i| measures the road (its low cut-off
  ``n_min``), not the suspension; the tyre deflection constraints g7..g10 and
  the dynamic tyre load are the road-holding measures that apply.
* g16 (seat jerk <= 18 m/s^3): the jerk on a random road is set by the road's
  short waves; on class C at 20 m/s its RMS is about 30 m/s^3 for every design
  of the Table 2 box (3 sigma about 90), so the paper's limit for its single
  double depression would dominate the objective without ranking comfort.
  ``seat_jerk_rms`` (jerk as the derivative of the acceleration) is reported.
"""
from __future__ import annotations

import functools
import importlib.util
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from . import iso2631
from .frequency import CORNERS, Planned, closed_loop, direct_response, feedback_gains, modal_form, system
from .metrics import G_COUNT, Limits, body_mode_frequency, ride_frequencies, static_wheel_loads
from .model import FullCarModel
from .road import ISO8608Road

__all__ = [
    "PEAK_FACTOR",
    "G_APPLIED",
    "SPECTRAL_KEYS",
    "SPECTRAL_CORNER_KEYS",
    "Quadrature",
    "spectral_metrics",
    "spectral_constraints",
    "SpectralResult",
]

#: sigma multiple used for the paper's max constraints on random roads
PEAK_FACTOR: float = 3.0
#: constraints that apply on random roads (1-based); g11..g14 do not (see the module docstring)
G_APPLIED: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 17)


@dataclass(frozen=True)
class Quadrature:
    """Composite Gauss-Legendre rule in ln f.

    Parameters
    ----------
    panels_per_decade : int
        Equal panels per decade of frequency (the band gets at least one).
    order : int
        Gauss-Legendre nodes per panel.
    """

    panels_per_decade: int = 30
    order: int = 6

    def __post_init__(self) -> None:
        for n in ("panels_per_decade", "order"):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
                raise ParameterError(f"Quadrature.{n} must be an integer >= 1, got {v!r}")

    def nodes(self, f_lo: float, f_hi: float) -> tuple[np.ndarray, np.ndarray]:
        """Nodes f (Hz) and weights (Hz) with ``sum w g(f) ~ int_{f_lo}^{f_hi} g df``."""
        if not (math.isfinite(f_lo) and math.isfinite(f_hi) and 0 < f_lo < f_hi):
            raise ParameterError(f"integration band must satisfy 0 < f_lo < f_hi, got {f_lo!r} .. {f_hi!r}")
        u0, u1 = math.log(f_lo), math.log(f_hi)
        n = max(1, int(math.ceil(self.panels_per_decade * (u1 - u0) / math.log(10.0))))
        x, w = _leggauss(self.order)
        edges = np.linspace(u0, u1, n + 1)
        h = np.diff(edges)[:, None] / 2.0
        u = (edges[:-1, None] + h * (x[None] + 1.0)).reshape(-1)
        f = np.exp(u)
        return f, (h * w[None]).reshape(-1) * f


@functools.lru_cache(maxsize=16)
def _leggauss(order: int) -> tuple[np.ndarray, np.ndarray]:
    return np.polynomial.legendre.leggauss(order)


#: scalar spectral metrics (m/s^2, rad/s^2, m/s^3, Hz) and the per-corner ones (4 values, FL RL FR RR)
SPECTRAL_KEYS: tuple[str, ...] = (
    "seat_wrms", "body_wrms", "seat_acc_rms", "body_acc_rms", "pitch_acc_rms", "roll_acc_rms",
    "seat_jerk_rms", "body_jerk_rms", "natural_freq_hz", "front_ride_freq_hz", "rear_ride_freq_hz",
)
SPECTRAL_CORNER_KEYS: tuple[str, ...] = (
    "travel_rms", "tyre_defl_rms", "tyre_load_rms", "tyre_load_ratio_rms", "force_rms",
)
_ROWS = ("seat_acc", "body_acc", "pitch_acc", "roll_acc", *(f"travel_{c}" for c in CORNERS),
         *(f"tyre_defl_{c}" for c in CORNERS))
_FORCE_ROWS = tuple(f"force_{c}" for c in CORNERS)
_N_ACC = 2  # the first rows (seat, body acceleration) are also Wk-weighted and differentiated (jerk)

#: True when the compiled spectral kernel can be used (numba installed)
HAVE_NUMBA = importlib.util.find_spec("numba") is not None
_KERNEL: list[Callable[..., None]] = []


def _spectral_sums(lam, CVt, VB, D, s, e, rho, gq, gw, gj, n_acc, var, var_w, var_j):  # pragma: no cover (numba)
    """Quadrature sums of the track output spectra of P designs in modal form (compiled by numba).

    For design p and node f: b_k,t = (VB[k, front t] + VB[k, rear t] e_f) / (s_f - lam_k),
    H_i,t = sum_k CVt[k, i] b_k,t + D[i, front t] + D[i, rear t] e_f (t = left, right),
    S_i = |H_i,L|^2 + |H_i,R|^2 + 2 rho_f Re(H_i,L conj(H_i,R)); var_i += gq_f S_i, and for the
    first ``n_acc`` rows var_w += gw_f S_i, var_j += gj_f S_i.  Same numbers as the numpy path
    (to rounding).  ``CVt`` is C V transposed, (P, n, r), so the inner loop runs over rows.
    """
    P, n, r = CVt.shape
    nf = s.shape[0]
    hl = np.empty(r, dtype=np.complex128)
    hr = np.empty(r, dtype=np.complex128)
    for p in range(P):
        for i in range(r):
            var[p, i] = 0.0
        for i in range(n_acc):
            var_w[p, i] = 0.0
            var_j[p, i] = 0.0
        for fi in range(nf):
            sf = s[fi]
            ef = e[fi]
            for i in range(r):
                hl[i] = D[p, i, 0] + D[p, i, 1] * ef
                hr[i] = D[p, i, 2] + D[p, i, 3] * ef
            for k in range(n):
                rk = 1.0 / (sf - lam[p, k])
                bl = rk * (VB[p, k, 0] + VB[p, k, 1] * ef)
                br = rk * (VB[p, k, 2] + VB[p, k, 3] * ef)
                for i in range(r):
                    c = CVt[p, k, i]
                    hl[i] += c * bl
                    hr[i] += c * br
            g0 = gq[fi]
            r0 = 2.0 * rho[fi]
            for i in range(r):
                a = hl[i]
                b = hr[i]
                S = a.real * a.real + a.imag * a.imag + b.real * b.real + b.imag * b.imag
                if r0 != 0.0:
                    S += r0 * (a.real * b.real + a.imag * b.imag)
                var[p, i] += g0 * S
                if i < n_acc:
                    var_w[p, i] += gw[fi] * S
                    var_j[p, i] += gj[fi] * S


def _kernel() -> Callable[..., None]:
    if not _KERNEL:
        import numba
        _KERNEL.append(numba.njit(cache=True, nogil=True, fastmath=True)(_spectral_sums))
    return _KERNEL[0]


@dataclass
class SpectralResult:
    """Spectral metrics of P designs on one random road.

    ``metrics[key]`` arrays with leading axis P (:data:`SPECTRAL_KEYS`: (P,),
    :data:`SPECTRAL_CORNER_KEYS`: (P, 4), ``g``: (P, 17) with NaN for the
    constraints that do not apply, ``objective``, ``feasible``).
    """

    designs: np.ndarray
    mode: str
    road: dict[str, Any]
    metrics: dict[str, np.ndarray]

    def __len__(self) -> int:
        return int(self.designs.shape[0])

    def one(self, p: int) -> dict[str, Any]:
        """JSON-ready dict of design p (``susp eval --method spectral --json``)."""
        from .params import DESIGN_NAMES

        m = self.metrics
        out: dict[str, Any] = {k: float(m[k][p]) for k in SPECTRAL_KEYS}
        out.update({k: [float(v) for v in m[k][p]] for k in SPECTRAL_CORNER_KEYS})
        out["g"] = [None if not math.isfinite(v) else float(v) for v in m["g"][p]]
        out["g_applied"] = [f"g{i}" for i in G_APPLIED]
        out["peak_factor"] = PEAK_FACTOR
        out["objective"] = float(m["objective"][p])
        out["feasible"] = bool(m["feasible"][p])
        out["comfort"] = iso2631.comfort_label(out["seat_wrms"]) if math.isfinite(out["seat_wrms"]) else None
        out["design"] = {n: float(self.designs[p, j]) for j, n in enumerate(DESIGN_NAMES)}
        out["mode"] = self.mode
        out["method"] = "spectral"
        out["road"] = dict(self.road)
        out["error"] = None if bool(m["stable"][p]) else "closed loop not asymptotically stable"
        return out

    def to_dicts(self) -> list[dict[str, Any]]:
        return [self.one(p) for p in range(len(self))]


def _coherence(coherence: float | Callable[[np.ndarray], np.ndarray], n: np.ndarray) -> np.ndarray:
    rho = coherence(n) if callable(coherence) else np.full(n.shape, float(coherence))
    rho = np.asarray(rho, dtype=float)
    if rho.shape != n.shape or not np.all(np.isfinite(rho)) or np.any(np.abs(rho) > 1.0):
        raise ParameterError("track coherence must be a real correlation coefficient in [-1, 1] "
                             f"(a number or a function of n returning one per frequency), got {coherence!r}")
    return rho


def _threads(threads: int | None) -> int:
    if threads is None:
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # pragma: no cover (not Linux)
            return max(1, os.cpu_count() or 1)
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1:
        raise ParameterError(f"threads must be an integer >= 1 or None, got {threads!r}")
    return int(threads)


def spectral_metrics(model: FullCarModel | Planned, road: ISO8608Road, K: Any = None, *,
                     quadrature: Quadrature = Quadrature(), coherence: float | Callable[[np.ndarray], np.ndarray] = 0.0,
                     limits: Limits | None = None, mode: str | None = None, chunk: int = 256,
                     threads: int | None = None, method: str = "auto") -> SpectralResult:
    """RMS responses of P designs on an ISO 8608 random road, from the FRFs (no simulation).

    Parameters
    ----------
    model : FullCarModel (P designs) or EpisodePlan (its model, linear law, mode and limits)
    road : ISO8608Road
        Class (``gd_n0``), waviness, band ``n_min .. n_max`` (cycle/m), speed (m/s) and
        wheelbase delay ``road.tau``; its random phases are not used.
    K : None, (4, 16) or (P, 4, 16)
        State feedback ``F = -K x``; None = passive (with a model only).  A design whose closed loop is
        not asymptotically stable gets NaN metrics, objective
        :data:`~susp_ros.core.metrics.FAILED_OBJECTIVE` and ``feasible = False``.
    quadrature : Quadrature
        Rule in ln f over ``road.speed * [n_min, n_max]``.
    coherence : float or callable n -> rho(n)
        Real correlation coefficient of the two tracks (default 0: independent).
    limits : Limits
        Constraint limits and alpha (see the module docstring for which apply); default: the plan's,
        else :class:`~susp_ros.core.metrics.Limits`.
    mode : label stored in the result (default: the plan's, else "active" if K is given, else "passive")
    chunk : designs per block (memory of the numpy path ~ chunk * 16 * 2 * nodes complex numbers)
    threads : blocks evaluated in parallel threads (default: the CPUs this process may use);
        the results do not depend on it
    method : "auto" (compiled kernel if numba is installed), "numba" or "numpy" (the reference)

    Returns
    -------
    SpectralResult
    """
    from concurrent.futures import ThreadPoolExecutor

    from .metrics import FAILED_OBJECTIVE

    if not isinstance(model, FullCarModel):  # a plan: its mode and limits unless given
        mode = mode or getattr(model, "mode", None)
        limits = limits or getattr(model, "limits", None)
    model, K = system(model, K)
    limits = limits or Limits()
    if not isinstance(road, ISO8608Road):
        raise ParameterError(f"spectral metrics need an ISO8608Road, got {type(road).__name__}")
    if method not in ("auto", "numba", "numpy"):
        raise ParameterError(f"method must be 'auto', 'numba' or 'numpy', got {method!r}")
    use_numba = method == "numba" or (method == "auto" and HAVE_NUMBA)
    kern = _kernel() if use_numba else None
    Kp = feedback_gains(model, K)
    P = model.size
    v = road.speed
    f, wq = quadrature.nodes(v * road.n_min, v * road.n_max)
    n = f / v
    gq = road.psd(n) / v * wq                                    # m^2 per node (PSD x weight)
    gw = gq * np.abs(iso2631.analog_response("Wk", f)) ** 2
    gj = gq * (2 * np.pi * f) ** 2
    rho = _coherence(coherence, n)
    e = np.exp(-2j * np.pi * f * road.tau)
    s = 2j * np.pi * f
    rows = _ROWS + (_FORCE_ROWS if Kp is not None else ())
    var = np.empty((P, len(rows)))
    var_w = np.empty((P, _N_ACC))
    var_j = np.empty((P, _N_ACC))
    stable = np.ones(P, dtype=bool)
    fn = np.empty(P)

    def block(sl: slice) -> None:
        sub = _submodel(model, sl)
        A, B, C, D = closed_loop(sub, None if Kp is None else Kp[sl], rows)
        eig_p = np.linalg.eig(sub.A)
        fn[sl] = body_mode_frequency(sub, eig=eig_p)
        m = modal_form(A, B, C, D, eig=eig_p if Kp is None else None)
        stable[sl] = np.all(m.lam.real < 0, axis=1) & ~m.direct
        if kern is not None:
            kern(m.lam, np.ascontiguousarray(m.CV.transpose(0, 2, 1)), m.VB, m.D, s, e, rho, gq, gw, gj, _N_ACC,
                 var[sl], var_w[sl], var_j[sl])
        else:
            R = 1.0 / (s[None, None, :] - m.lam[:, :, None])                       # (p, n, nf)
            HL = m.CV @ (R * (m.VB[:, :, 0, None] + m.VB[:, :, 1, None] * e))      # (p, r, nf)
            HR = m.CV @ (R * (m.VB[:, :, 2, None] + m.VB[:, :, 3, None] * e))
            HL += m.D[:, :, 0, None] + m.D[:, :, 1, None] * e
            HR += m.D[:, :, 2, None] + m.D[:, :, 3, None] * e
            S = HL.real ** 2 + HL.imag ** 2 + HR.real ** 2 + HR.imag ** 2 + 2.0 * rho * (HL * HR.conj()).real
            var[sl] = S @ gq
            var_w[sl] = S[:, :_N_ACC] @ gw
            var_j[sl] = S[:, :_N_ACC] @ gj
        for p in np.where(m.direct)[0]:  # nearly defective: direct solve
            Hd = direct_response(A[p], B[p], C[p], D[p], s)
            HL1, HR1 = Hd[:, 0] + Hd[:, 1] * e, Hd[:, 2] + Hd[:, 3] * e
            S1 = np.abs(HL1) ** 2 + np.abs(HR1) ** 2 + 2.0 * rho * (HL1 * HR1.conj()).real
            var[sl.start + p] = S1 @ gq
            var_w[sl.start + p] = S1[:_N_ACC] @ gw
            var_j[sl.start + p] = S1[:_N_ACC] @ gj
            stable[sl.start + p] = bool(np.all(np.linalg.eigvals(A[p]).real < 0))

    nt = min(_threads(threads), max(1, -(-P // 16)))
    size = max(1, min(int(chunk), -(-P // nt)))
    blocks = [slice(c0, min(P, c0 + size)) for c0 in range(0, P, size)]
    with np.errstate(all="ignore"):  # an unstable or diverging candidate must not warn; it is marked
        if nt == 1 or len(blocks) == 1:
            for sl in blocks:
                block(sl)
        else:
            with ThreadPoolExecutor(max_workers=nt) as pool:
                list(pool.map(block, blocks))
        sd = np.sqrt(np.where(stable[:, None], var, np.nan))
        sw = np.sqrt(np.where(stable[:, None], var_w, np.nan))
        sj = np.sqrt(np.where(stable[:, None], var_j, np.nan))
    r = {name: i for i, name in enumerate(rows)}

    def cols(q: str) -> list[int]:
        return [r[f"{q}_{c}"] for c in CORNERS]

    mets: dict[str, np.ndarray] = {
        "seat_wrms": sw[:, 0], "body_wrms": sw[:, 1],
        "seat_acc_rms": sd[:, r["seat_acc"]], "body_acc_rms": sd[:, r["body_acc"]],
        "pitch_acc_rms": sd[:, r["pitch_acc"]], "roll_acc_rms": sd[:, r["roll_acc"]],
        "seat_jerk_rms": sj[:, 0], "body_jerk_rms": sj[:, 1],
        "travel_rms": sd[:, cols("travel")], "tyre_defl_rms": sd[:, cols("tyre_defl")],
        "force_rms": sd[:, cols("force")] if Kp is not None else np.zeros((P, 4)),
    }
    mets["tyre_load_rms"] = model.vehicle.kt * mets["tyre_defl_rms"]
    mets["tyre_load_ratio_rms"] = mets["tyre_load_rms"] / static_wheel_loads(model)
    mets["natural_freq_hz"] = fn
    mets["front_ride_freq_hz"], mets["rear_ride_freq_hz"] = ride_frequencies(model)
    g = spectral_constraints(mets, limits)
    with np.errstate(invalid="ignore"):
        obj = mets["seat_wrms"] + limits.alpha * np.nansum(np.maximum(g, 0.0), axis=1)
        ok = stable & np.isfinite(obj)
        mets["g"] = g
        mets["objective"] = np.where(ok, obj, FAILED_OBJECTIVE)
        mets["feasible"] = ok & np.all(np.isnan(g) | (g <= 0.0), axis=1)
    mets["stable"] = stable
    info = {"type": "iso8608", "road_class": road.road_class, "speed": float(v), "n_min": float(road.n_min),
            "n_max": float(road.n_max), "waviness": float(road.waviness), "gd_n0": float(road.gd_n0),
            "tau": float(road.tau), "coherence": coherence if not callable(coherence) else "function",
            "quadrature_nodes": int(f.size)}
    return SpectralResult(designs=model.designs, mode=mode or ("active" if Kp is not None else "passive"),
                          road=info, metrics=mets)


def spectral_constraints(m: dict[str, np.ndarray], limits: Limits = Limits()) -> np.ndarray:
    """g1..g17 on a random road, (P, 17); NaN where a constraint does not apply (g11..g14).

    Max values of the time domain are replaced by :data:`PEAK_FACTOR` sigma; g11..g14 (wheel
    displacement) and g16 (seat jerk) are not applied (see the module docstring).
    """
    k = PEAK_FACTOR
    P = np.asarray(m["seat_wrms"]).shape[0]
    g = np.full((P, G_COUNT), np.nan)
    g[:, 0] = m["seat_wrms"] - limits.seat_wrms
    g[:, 1:5] = k * m["travel_rms"] - limits.travel
    g[:, 5] = k * m["seat_acc_rms"] - limits.seat_acc
    g[:, 6:10] = k * m["tyre_defl_rms"] - limits.tyre_defl
    fn = m["natural_freq_hz"]
    lo, hi = limits.freq_band
    g[:, 14] = np.maximum(lo - fn, fn - hi)
    g[:, 16] = m["rear_ride_freq_hz"] - m["front_ride_freq_hz"]
    return g


def _submodel(model: FullCarModel, sl: slice) -> FullCarModel:
    from dataclasses import replace
    return replace(model, K=model.K[sl], C=model.C[sl], A=model.A[sl], designs=model.designs[sl])
