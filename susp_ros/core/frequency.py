"""Frequency domain: frequency response functions (transmissibility) of the 8-DOF model.

Pure numpy (no ROS, no time simulation).  Everything is vectorised over a
leading population axis P, like :mod:`susp_ros.core.model`.

Frequency response functions
----------------------------
The model ``x' = A x + B Q + Bd Q' + G F`` (:func:`~susp_ros.core.model.build_model`;
``Bd Q'`` is the tyre damper's road rate, ``ct`` on each wheel, zero in the paper)
with any linear state feedback ``F = -K x`` (``K`` of shape (4, 16) or
(P, 4, 16), N per state unit; ``K = None`` is the passive car) is the closed
loop ``x' = (A - G K) x + B Q + Bd Q'`` with outputs ``y = (Cx - Df K) x + Dq Q``
(:func:`~susp_ros.core.model.output_matrices`; no output row depends on ``Q'``).
Its FRF from the road displacement ``Q_j`` (m) of corner j to output i is::

    H_ij(f) = [C (j w I - A_cl)^-1 (B + j w Bd) + D]_ij,   w = 2 pi f

:func:`closed_loop` realises it as a proper state space with the state
``z = x - Bd Q``: ``z' = A_cl z + (B + A_cl Bd) Q``, ``y = C z + (D + C Bd) Q``
(the same H; with ``ct = 0`` these are ``B`` and ``D``, untouched).  Every
function here takes either a model (and ``K``) or an
:class:`~susp_ros.core.plan.EpisodePlan`, whose linear law gives ``K``.

in SI units per metre of road: m/s^2/m for accelerations, rad/s^2/m for
pitch and roll accelerations, m/m for travel and tyre deflection, N/m for the
dynamic tyre load.  It is evaluated in modal form,
``H = (C V) diag(1 / (j w - lambda)) (V^-1 B) + D`` with ``A_cl = V diag(lambda) V^-1``
(one eigendecomposition per design, then a few multiplications per
frequency); a design whose eigenvector matrix is ill-conditioned
(``cond(V) > 1e8``: nearly defective) is evaluated by a direct solve of
``(j w I - A_cl) X = B`` at every frequency instead.  Both are tested against
``control.frequency_response`` and a direct solve with scipy's LU.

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

Spectral ride comfort on ISO 8608 roads (mean squares integrated over these
FRFs, the constraints on random roads) is :mod:`susp_ros.core.spectral_comfort`,
built on the modal form of this module (:func:`modal_form`, :func:`direct_response`).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..errors import ParameterError
from . import iso2631  # noqa: F401 - re-exported (``frequency.iso2631.analog_response``), as before the split
from .model import N_STATE, OUT, FullCarModel, output_matrices

__all__ = [
    "CORNERS",
    "FRF_INPUTS",
    "FRF_OUTPUTS",
    "EXTRA_OUTPUTS",
    "FRF",
    "closed_loop",
    "system",
    "feedback_gains",
    "ModalForm",
    "modal_form",
    "direct_response",
    "log_grid",
    "frequency_response",
    "track_response",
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
_MODEL_NAME = {**{f"{q}_{c}": f"{q}_{i + 1}" for q in ("travel", "tyre_defl", "wheel_disp", "force")
                  for i, c in enumerate(CORNERS)},
               **{n: n for n in ("seat_acc", "body_acc", "pitch_acc", "roll_acc", "seat_disp", "body_disp",
                                 "pitch", "roll")}}
_COND_MAX = 1e8


class Planned(Protocol):
    """What the frequency domain needs of an :class:`~susp_ros.core.plan.EpisodePlan` (no import of it here)."""

    @property
    def model(self) -> FullCarModel: ...

    def linear_gain(self) -> np.ndarray | None: ...


def system(source: FullCarModel | Planned, K: Any = None) -> tuple[FullCarModel, Any]:
    """``(model, K)`` of a model with its gain, or of a plan (its linear law's gain; ``K`` must be None)."""
    if isinstance(source, FullCarModel):
        return source, K
    if K is not None:
        raise ParameterError("the gain of a plan is its law's: give K only with a model")
    return source.model, source.linear_gain()


# --------------------------------------------------------------------------
# state space of the closed loop
# --------------------------------------------------------------------------
def feedback_gains(model: FullCarModel, K: Any) -> np.ndarray | None:
    """``K`` as (P, 4, 16) for the model's P designs (None stays None); raises on a bad shape or value."""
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


def closed_loop(model: FullCarModel | Planned, K: Any = None, outputs: Sequence[str] = FRF_OUTPUTS
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State space from road displacement to ``outputs`` under ``F = -K x``, road rate included.

    Parameters
    ----------
    model : FullCarModel (P designs) or EpisodePlan (its model and linear law)
    K : None, (4, 16) or (P, 4, 16)
        Linear state-feedback gain (N per state unit); None = passive (with a model only).
    outputs : sequence of str
        Names from :data:`FRF_OUTPUTS` and :data:`EXTRA_OUTPUTS`.

    Returns
    -------
    A : (P, 16, 16), B : (P, 16, 4), C : (P, r, 16), D : (P, r, 4)
        ``z' = A z + B Q``, ``y = C z + D Q`` (Q in m, y in SI units), whose transfer function is
        ``C (sI - A)^-1 (B_q + s B_d) + D`` of the model's: with a tyre damper (``Bd`` not zero)
        the state is ``z = x - Bd Q``, so ``B = B_q + A Bd`` and ``D = D_q + C Bd``.
    """
    model, K = system(model, K)
    outs = _check_outputs(outputs)
    Kp = feedback_gains(model, K)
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
        # dynamic tyre load -Kt (Z_i - Q_i): the tyre spring's force on the wheel, as the time domain's
        # tyre_load_ratio_max takes it (a tyre damper's ct (Z_i' - Q_i') is not part of it)
        C[:, load] *= -model.vehicle.kt
        D[:, load] *= -model.vehicle.kt
    B = np.broadcast_to(model.B, (P, N_STATE, 4)).copy()
    if np.any(model.Bd):
        # the road rate: (sI - A)^-1 s Bd = Bd + (sI - A)^-1 A Bd, so z = x - Bd Q is a proper realisation
        B += A @ model.Bd
        D = D + C @ model.Bd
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
class ModalForm:
    """Modal form of P systems: H(s) = CV diag(1/(s - lam)) VB + D."""

    lam: np.ndarray   # (P, n)
    CV: np.ndarray    # (P, r, n)
    VB: np.ndarray    # (P, n, m)
    D: np.ndarray     # (P, r, m)
    direct: np.ndarray  # (P,) bool: evaluate by direct solve instead


def modal_form(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
               eig: tuple[np.ndarray, np.ndarray] | None = None) -> ModalForm:
    """The modal form of P state spaces (``eig``: their eigendecomposition if known); a design whose
    eigenvector matrix is ill-conditioned (1-norm condition >= 1e8) is marked ``direct``."""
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
    return ModalForm(lam=np.where(direct[:, None], -1.0, lam), CV=C @ Vs, VB=Vi @ B, D=D.astype(complex),
                  direct=direct)


def _safe_inv(v: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.inv(v)
    except np.linalg.LinAlgError:
        return np.full(v.shape, np.inf, dtype=complex)


def direct_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, s: np.ndarray) -> np.ndarray:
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


def frequency_response(model: FullCarModel | Planned, freqs: Any = None, K: Any = None,
                       outputs: Sequence[str] = FRF_OUTPUTS, method: str = "modal") -> FRF:
    """FRFs from each wheel's road displacement to ``outputs``, passive or under ``F = -K x``.

    Parameters
    ----------
    model : FullCarModel (P designs) or EpisodePlan (its model and linear law; then no ``K``)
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
    model, K = system(model, K)
    A, B, C, D = closed_loop(model, K, outs)
    P = model.size
    s = 2j * np.pi * f
    H = np.empty((P, len(outs), 4, f.size), dtype=complex)
    if method == "modal":
        m = modal_form(A, B, C, D)
        R = 1.0 / (s[None, None, :] - m.lam[:, :, None])  # (P, n, nf)
        # H[p, r, j, f] = sum_k CV[p, r, k] R[p, k, f] VB[p, k, j] + D
        H[:] = np.einsum("prk,pkf,pkj->prjf", m.CV, R, m.VB, optimize=True) + m.D[..., None]
        todo = np.where(m.direct)[0]
    else:
        todo = np.arange(P)
    for p in todo:
        H[p] = direct_response(A[p], B[p], C[p], D[p], s)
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
