"""Frequency domain: FRFs of the 8-DOF model and spectral ride comfort on ISO 8608 roads.

Pure numpy (no ROS, no time simulation).  Everything is vectorised over a
leading population axis P, like :mod:`susp_ros.core.model`.

Frequency response functions
----------------------------
The model ``x' = A x + B Q + G F`` (:func:`~susp_ros.core.model.build_model`)
with any linear state feedback ``F = -K x`` (``K`` of shape (4, 16) or
(P, 4, 16), N per state unit; ``K = None`` is the passive car) is the closed
loop ``x' = (A - G K) x + B Q`` with outputs ``y = (Cx - Df K) x + Dq Q``
(:func:`~susp_ros.core.model.output_matrices`).  Its FRF from the road
displacement ``Q_j`` (m) of corner j to output i is::

    H_ij(f) = [C (j w I - A_cl)^-1 B + D]_ij,   w = 2 pi f

in SI units per metre of road: m/s^2/m for accelerations, rad/s^2/m for
pitch and roll accelerations, m/m for travel and tyre deflection, N/m for the
dynamic tyre load.  It is evaluated in modal form,
``H = (C V) diag(1 / (j w - lambda)) (V^-1 B) + D`` with ``A_cl = V diag(lambda) V^-1``
(one eigendecomposition per design, then a few multiplications per
frequency); a design whose eigenvector matrix is ill-conditioned
(``cond(V) > 1e8``: nearly defective) is evaluated by a direct solve of
``(j w I - A_cl) X = B`` at every frequency instead.  Both are tested against
``control.frequency_response`` and ``scipy.signal.freqresp``.

Output names (:data:`FRF_OUTPUTS`, corner labels FL RL FR RR = model corners 1..4):
``seat_acc``, ``body_acc`` (CG), ``pitch_acc``, ``roll_acc``, ``travel_XX``
(body corner minus wheel, + = extension), ``tyre_defl_XX`` (wheel minus road,
- = compression), ``tyre_load_XX`` (dynamic tyre load ``-Kt (Z_i - Q_i)``,
+ = more load).  :data:`EXTRA_OUTPUTS` adds displacements, wheel motion and
the actuator force ``force_XX``.  Inputs are ``FL``, ``RL``, ``FR``, ``RR``.

One road as the car sees it
---------------------------
On a straight road at speed ``v`` the rear wheel of each track follows the
front one with the delay ``tau = (a + b) / v``, so the response to the
left track ``QL`` (and likewise the right one) is::

    H_i,L(f) = H_i,FL(f) + H_i,RL(f) exp(-j w tau)

The two tracks are *independent* realisations of the same PSD (as
:class:`~susp_ros.core.road.ISO8608Road` generates them), so their output
spectra add.  Optionally (``coherence``) the tracks share a real correlation
coefficient ``rho(n)`` at each spatial frequency, cross-spectral density
``G_LR = rho G``; then ``S_y = G (|H_L|^2 + |H_R|^2 + 2 rho Re(H_L conj(H_R)))``.
``rho = 0`` (default) is the independent tracks of the time-domain road,
``rho = 1`` identical tracks (no roll input).  (ISO 8608 gives no coherence
model; measured roads have rho falling from near 1 at long wavelengths to 0
at short ones, e.g. rho(n) = exp(-n / n_c) with n_c of a few 0.1 cycle/m.)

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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import iso2631
from ..errors import ParameterError
from .metrics import G_COUNT, Limits, body_mode_frequency, ride_frequencies, static_wheel_loads
from .model import N_STATE, OUT, FullCarModel, output_matrices
from .road import ISO8608Road

__all__ = [
    "CORNERS",
    "FRF_INPUTS",
    "FRF_OUTPUTS",
    "EXTRA_OUTPUTS",
    "PEAK_FACTOR",
    "G_APPLIED",
    "SPECTRAL_KEYS",
    "SPECTRAL_CORNER_KEYS",
    "FRF",
    "Quadrature",
    "closed_loop",
    "log_grid",
    "frequency_response",
    "track_response",
    "spectral_metrics",
    "spectral_constraints",
    "SpectralResult",
]

#: corner labels in the model's corner order 1..4
CORNERS: tuple[str, ...] = ("FL", "RL", "FR", "RR")
#: FRF inputs: road displacement (m) under each wheel
FRF_INPUTS: tuple[str, ...] = CORNERS
#: default FRF outputs (``susp freq``)
FRF_OUTPUTS: tuple[str, ...] = (
    "seat_acc", "body_acc", "pitch_acc", "roll_acc",
    *(f"travel_{c}" for c in CORNERS),
    *(f"tyre_defl_{c}" for c in CORNERS),
    *(f"tyre_load_{c}" for c in CORNERS),
)
#: further outputs :func:`frequency_response` accepts
EXTRA_OUTPUTS: tuple[str, ...] = (
    "seat_disp", "body_disp", "pitch", "roll",
    *(f"wheel_disp_{c}" for c in CORNERS),
    *(f"force_{c}" for c in CORNERS),
)
#: sigma multiple used for the paper's max constraints on random roads
PEAK_FACTOR: float = 3.0
#: constraints that apply on random roads (1-based); g11..g14 do not (see the module docstring)
G_APPLIED: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 17)

_MODEL_NAME = {**{f"{q}_{c}": f"{q}_{i + 1}" for q in ("travel", "tyre_defl", "wheel_disp", "force")
                  for i, c in enumerate(CORNERS)},
               **{n: n for n in ("seat_acc", "body_acc", "pitch_acc", "roll_acc", "seat_disp", "body_disp",
                                 "pitch", "roll")}}
_COND_MAX = 1e8


# --------------------------------------------------------------------------
# state space of the closed loop
# --------------------------------------------------------------------------
def _gains(model: FullCarModel, K: Any) -> np.ndarray | None:
    if K is None:
        return None
    K = np.asarray(K, dtype=float)
    P = model.size
    if K.shape == (4, N_STATE):
        K = np.broadcast_to(K, (P, 4, N_STATE))
    if K.shape != (P, 4, N_STATE):
        raise ParameterError(f"state-feedback gain K must have shape (4, {N_STATE}) or ({P}, 4, {N_STATE}) "
                             f"(F = -K x, N per state unit), got {K.shape}")
    if not np.all(np.isfinite(K)):
        raise ParameterError("state-feedback gain K contains non-finite values")
    return K


def _check_outputs(outputs: Sequence[str]) -> tuple[str, ...]:
    outs = tuple(outputs)
    valid = FRF_OUTPUTS + EXTRA_OUTPUTS
    for o in outs:
        if o not in valid:
            raise ParameterError(f"unknown FRF output {o!r}; valid: {', '.join(valid)}")
    if not outs:
        raise ParameterError("no FRF outputs requested")
    return outs


def closed_loop(model: FullCarModel, K: Any = None, outputs: Sequence[str] = FRF_OUTPUTS
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State space from road displacement to ``outputs`` under ``F = -K x``.

    Parameters
    ----------
    model : FullCarModel
        P designs.
    K : None, (4, 16) or (P, 4, 16)
        Linear state-feedback gain (N per state unit); None = passive.
    outputs : sequence of str
        Names from :data:`FRF_OUTPUTS` and :data:`EXTRA_OUTPUTS`.

    Returns
    -------
    A : (P, 16, 16), B : (P, 16, 4), C : (P, r, 16), D : (P, r, 4)
        ``x' = A x + B Q``, ``y = C x + D Q`` (Q in m, y in SI units).
    """
    outs = _check_outputs(outputs)
    Kp = _gains(model, K)
    P = model.size
    Cx, Dq, Df = output_matrices(model)
    rows = [OUT[_MODEL_NAME[o.replace("tyre_load", "tyre_defl")]] for o in outs]
    C, D, Dfr = Cx[:, rows].copy(), Dq[:, rows].copy(), Df[:, rows]
    A = model.A.copy()
    if Kp is not None:
        A -= model.G[None] @ Kp
        C -= Dfr @ Kp
    load = np.array([o.startswith("tyre_load_") for o in outs])
    if load.any():
        # dynamic tyre load -Kt (Z_i - Q_i), the tyre's force on the wheel (ct = 0)
        C[:, load] *= -model.vehicle.kt
        D[:, load] *= -model.vehicle.kt
    B = np.broadcast_to(model.B, (P, N_STATE, 4)).copy()
    return A, B, C, D


# --------------------------------------------------------------------------
# FRF evaluation
# --------------------------------------------------------------------------
def log_grid(f_min: float = 0.1, f_max: float = 100.0, points: int = 200) -> np.ndarray:
    """``points`` log-spaced frequencies from ``f_min`` to ``f_max`` (Hz)."""
    if not (math.isfinite(f_min) and math.isfinite(f_max) and 0 < f_min < f_max):
        raise ParameterError(f"frequency range must satisfy 0 < f_min < f_max, got {f_min!r} .. {f_max!r}")
    if int(points) < 2:
        raise ParameterError(f"points must be >= 2, got {points!r}")
    return np.geomspace(f_min, f_max, int(points))


def _freqs(freqs: Any) -> np.ndarray:
    f = np.asarray(freqs, dtype=float).reshape(-1)
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ParameterError(f"frequencies must be finite and >= 0 Hz, got {freqs!r}")
    return f


@dataclass(frozen=True)
class _Modal:
    """Modal form of P systems: H(s) = CV diag(1/(s - lam)) VB + D."""

    lam: np.ndarray   # (P, n)
    CV: np.ndarray    # (P, r, n)
    VB: np.ndarray    # (P, n, m)
    D: np.ndarray     # (P, r, m)
    direct: np.ndarray  # (P,) bool: evaluate by direct solve instead


def _modal(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
           eig: tuple[np.ndarray, np.ndarray] | None = None) -> _Modal:
    lam, V = np.linalg.eig(A) if eig is None else eig
    finite = np.all(np.isfinite(lam), axis=1) & np.all(np.isfinite(V), axis=(1, 2))
    V = np.where(finite[:, None, None], V, np.eye(A.shape[1]))
    with np.errstate(all="ignore"):
        try:
            Vi = np.linalg.inv(V)
        except np.linalg.LinAlgError:  # some V singular: invert one by one
            Vi = np.stack([_safe_inv(v) for v in V])
        cond = np.abs(V).sum(axis=1).max(axis=1) * np.abs(Vi).sum(axis=1).max(axis=1)  # 1-norm condition
    direct = ~finite | ~(np.isfinite(cond) & (cond < _COND_MAX))
    Vs = np.where(direct[:, None, None], np.eye(A.shape[1]), V)
    Vi = np.where(direct[:, None, None], np.eye(A.shape[1]), Vi)
    return _Modal(lam=np.where(direct[:, None], -1.0, lam), CV=C @ Vs, VB=Vi @ B, D=D.astype(complex),
                  direct=direct)


def _safe_inv(v: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.inv(v)
    except np.linalg.LinAlgError:
        return np.full(v.shape, np.inf, dtype=complex)


def _direct(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, s: np.ndarray) -> np.ndarray:
    """H(s) of one system by direct solves, (r, m, nf)."""
    n = A.shape[0]
    M = s[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B, (s.size, *B.shape)).astype(complex))  # (nf, n, m)
    H = C[None] @ X + D[None]
    return np.moveaxis(H, 0, -1)


@dataclass(frozen=True)
class FRF:
    """Frequency response functions of P designs.

    Attributes
    ----------
    freq_hz : (nf,) frequencies, Hz
    outputs : output names; inputs : input names (FL RL FR RR)
    H : (P, n_outputs, n_inputs, nf) complex, SI units per metre of road displacement
    """

    freq_hz: np.ndarray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    H: np.ndarray

    @property
    def mag(self) -> np.ndarray:
        """|H|, same shape as H."""
        return np.abs(self.H)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of H in degrees, in (-180, 180]."""
        return np.degrees(np.angle(self.H))

    def get(self, output: str, inp: str, p: int = 0) -> np.ndarray:
        """Complex FRF of one output and input of design p, (nf,)."""
        return self.H[p, self.outputs.index(output), self.inputs.index(inp)]

    def to_json(self, p: int = 0) -> dict[str, Any]:
        """``{"freq_hz": [...], "frf": {OUTPUT: {INPUT: {"mag": [...], "phase_deg": [...]}}}}`` of design p."""
        mag, ph = self.mag[p], self.phase_deg[p]
        return {"freq_hz": [float(v) for v in self.freq_hz],
                "frf": {o: {i: {"mag": [float(v) for v in mag[a, b]], "phase_deg": [float(v) for v in ph[a, b]]}
                            for b, i in enumerate(self.inputs)} for a, o in enumerate(self.outputs)}}


def frequency_response(model: FullCarModel, freqs: Any = None, K: Any = None,
                       outputs: Sequence[str] = FRF_OUTPUTS, method: str = "modal") -> FRF:
    """FRFs from each wheel's road displacement to ``outputs``, passive or under ``F = -K x``.

    Parameters
    ----------
    model : FullCarModel
        P designs.
    freqs : array_like, optional
        Frequencies in Hz (>= 0); default :func:`log_grid` (0.1 .. 100 Hz, 200 points).
    K : None, (4, 16) or (P, 4, 16)
        Any linear state-feedback gain, ``F = -K x`` (LQR, skyhook written as a
        gain, ...); None = passive.
    outputs : sequence of str
        :data:`FRF_OUTPUTS` (default) and/or :data:`EXTRA_OUTPUTS`.
    method : "modal" (default; direct solve for nearly defective designs) or "direct"

    Returns
    -------
    FRF
    """
    f = log_grid() if freqs is None else _freqs(freqs)
    outs = _check_outputs(outputs)
    if method not in ("modal", "direct"):
        raise ParameterError(f"method must be 'modal' or 'direct', got {method!r}")
    A, B, C, D = closed_loop(model, K, outs)
    P = model.size
    s = 2j * np.pi * f
    H = np.empty((P, len(outs), 4, f.size), dtype=complex)
    if method == "modal":
        m = _modal(A, B, C, D)
        R = 1.0 / (s[None, None, :] - m.lam[:, :, None])  # (P, n, nf)
        # H[p, r, j, f] = sum_k CV[p, r, k] R[p, k, f] VB[p, k, j] + D
        H[:] = np.einsum("prk,pkf,pkj->prjf", m.CV, R, m.VB, optimize=True) + m.D[..., None]
        todo = np.where(m.direct)[0]
    else:
        todo = np.arange(P)
    for p in todo:
        H[p] = _direct(A[p], B[p], C[p], D[p], s)
    return FRF(freq_hz=f, outputs=outs, inputs=FRF_INPUTS, H=H)


def track_response(frf: FRF, tau: float) -> np.ndarray:
    """Responses to the left and right track with the rear wheel delayed by ``tau`` (s).

    Returns
    -------
    (P, n_outputs, 2, nf) complex: ``[..., 0, :]`` left track (FL + RL e^{-j w tau}),
    ``[..., 1, :]`` right track (FR + RR e^{-j w tau}).
    """
    if not (math.isfinite(tau) and tau >= 0):
        raise ParameterError(f"delay tau must be finite and >= 0 s, got {tau!r}")
    e = np.exp(-2j * np.pi * frf.freq_hz * tau)
    H = frf.H
    return np.stack([H[:, :, 0] + H[:, :, 1] * e, H[:, :, 2] + H[:, :, 3] * e], axis=2)


# --------------------------------------------------------------------------
# spectral metrics
# --------------------------------------------------------------------------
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


def spectral_metrics(model: FullCarModel, road: ISO8608Road, K: Any = None, *,
                     quadrature: Quadrature = Quadrature(), coherence: float | Callable[[np.ndarray], np.ndarray] = 0.0,
                     limits: Limits = Limits(), mode: str | None = None, chunk: int = 256,
                     threads: int | None = None, method: str = "auto") -> SpectralResult:
    """RMS responses of P designs on an ISO 8608 random road, from the FRFs (no simulation).

    Parameters
    ----------
    model : FullCarModel
        P designs.
    road : ISO8608Road
        Class (``gd_n0``), waviness, band ``n_min .. n_max`` (cycle/m), speed (m/s) and
        wheelbase delay ``road.tau``; its random phases are not used.
    K : None, (4, 16) or (P, 4, 16)
        State feedback ``F = -K x``; None = passive.  A design whose closed loop is
        not asymptotically stable gets NaN metrics, objective
        :data:`~susp_ros.core.metrics.FAILED_OBJECTIVE` and ``feasible = False``.
    quadrature : Quadrature
        Rule in ln f over ``road.speed * [n_min, n_max]``.
    coherence : float or callable n -> rho(n)
        Real correlation coefficient of the two tracks (default 0: independent).
    limits : Limits
        Constraint limits and alpha (see the module docstring for which apply).
    mode : label stored in the result (default "active" if K is given, else "passive")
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

    if not isinstance(road, ISO8608Road):
        raise ParameterError(f"spectral metrics need an ISO8608Road, got {type(road).__name__}")
    if method not in ("auto", "numba", "numpy"):
        raise ParameterError(f"method must be 'auto', 'numba' or 'numpy', got {method!r}")
    use_numba = method == "numba" or (method == "auto" and HAVE_NUMBA)
    kern = _kernel() if use_numba else None
    Kp = _gains(model, K)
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
        m = _modal(A, B, C, D, eig=eig_p if Kp is None else None)
        stable[sl] = np.all(m.lam.real < 0, axis=1) & ~m.direct
        if kern is not None:
            kern(m.lam, np.ascontiguousarray(m.CV.transpose(0, 2, 1)), m.VB, m.D, s, e, rho, gq, gw, gj, _N_ACC, var[sl], var_w[sl], var_j[sl])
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
            Hd = _direct(A[p], B[p], C[p], D[p], s)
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
