"""LQR design for the active suspension (python-control).

Full-state feedback ``F = -K X`` minimising ``J = int X^T Q X + F^T R F dt``
on the continuous model ``(A, G)`` (paper eqs. 10-13).  Weights are given as
log10 of the diagonal of Q (one per state, the paper's state order) and R is
a multiple of the identity (forces in N).

Actuator model (``lqr.actuator_model``): ``ideal`` (the paper's, the default) designs on ``(A, G)``,
the actuator delivering the commanded force at once.  ``lag`` designs on the plant augmented with the
first-order lag of :mod:`susp_ros.core.nonlinear` (``F' = (u - F) / tau``, :func:`augmented_plant`):
the states are ``[X; F]`` (the delivered forces, which the nonlinear car's stepper carries), the input
the commanded force u, and ``J = int X^T Q X + u^T R u dt`` (the forces themselves unweighted); the
gain (4 x 20) gives ``u = -K [X; F]``.  As the bandwidth grows it tends to ``[K_ideal, 0]``.
On the lagged plant it costs no more than the ideal-designed gain from any initial state (and for
white-noise disturbances through any input), which is what LQR promises; on a given road it need not
ride better: on the paper's road with a 10 Hz actuator its seat a_w is 0.136 m/s^2 against 0.082 for
the ideal-designed gain (the default weights were fitted with the ideal actuator), while at 5 Hz the
ideal-designed gain destabilises the lagged plant and the lag-designed one does not.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import LQRDesignError, ParameterError
from .model import N_STATE, STATE_NAMES

__all__ = ["ACTUATOR_MODELS", "DEFAULT_LOG_WEIGHTS", "augmented_plant", "log_weights", "lqr_gain", "lqr_gains",
           "WEIGHT_GROUPS"]

#: what the LQR is designed on (``lqr.actuator_model``): the ideal actuator, or the one with its lag
ACTUATOR_MODELS: tuple[str, str] = ("ideal", "lag")

#: Groups of states sharing one weight in the configuration (state indices).
WEIGHT_GROUPS: dict[str, tuple[int, ...]] = {
    "seat_disp": (0,), "seat_vel": (1,), "body_disp": (2,), "body_vel": (3,),
    "roll": (4,), "roll_rate": (5,), "pitch": (6,), "pitch_rate": (7,),
    "wheel_disp": (8, 10, 12, 14), "wheel_vel": (9, 11, 13, 15),
}

#: Default log10 weights, fitted so that the paper's active design roughly
#: reproduces the paper's active column (R = identity, forces in N).
DEFAULT_LOG_WEIGHTS: dict[str, float] = {
    "seat_disp": 11.30, "seat_vel": 9.08, "body_disp": 0.0, "body_vel": 9.48,
    "roll": 12.25, "roll_rate": 9.60, "pitch": 12.25, "pitch_rate": 9.60,
    "wheel_disp": 0.0, "wheel_vel": 0.0,
}


def log_weights(groups: Mapping[str, float] | None = None) -> np.ndarray:
    """Expand grouped log10 weights to the 16-state vector (unknown groups raise)."""
    g = dict(DEFAULT_LOG_WEIGHTS)
    for k, v in (groups or {}).items():
        if k not in WEIGHT_GROUPS:
            raise ParameterError(f"unknown LQR weight {k!r}; valid: {', '.join(WEIGHT_GROUPS)}")
        from .rules import require  # the nodes' words for lqr.log_weight.<group>
        g[k] = require(f"lqr.log_weight.{k}", v)
    w = np.zeros(N_STATE)
    for k, idx in WEIGHT_GROUPS.items():
        w[list(idx)] = g[k]
    return w


def augmented_plant(A: np.ndarray, G: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """The plant with the actuator's first-order lag: ``d/dt [X; F] = Aa [X; F] + Ba u``.

    ``Aa = [[A, G], [0, -I / tau]]``, ``Ba = [0; I / tau]`` (tau in s, > 0), for one design (A (16, 16)).
    """
    n, m = G.shape
    Aa = np.zeros((n + m, n + m))
    Aa[:n, :n] = A
    Aa[:n, n:] = G
    Aa[n:, n:] = -np.eye(m) / tau
    Ba = np.zeros((n + m, m))
    Ba[n:] = np.eye(m) / tau
    return Aa, Ba


def lqr_gain(A: np.ndarray, G: np.ndarray, logw: Sequence[float] | np.ndarray, r: float = 1.0, *,
             tau: float = 0.0) -> np.ndarray:
    """LQR state-feedback gain K (4 x 16, N per state unit) for one design.

    ``tau`` > 0 (s): designed on the plant with the actuator's lag (:func:`augmented_plant`), K is
    4 x 20 (the last four columns on the delivered forces, N/N); 0: the ideal actuator.

    Raises
    ------
    LQRDesignError
        If the Riccati equation has no stabilising solution (or the result is
        not finite or does not stabilise ``A - G K``).
    """
    import control

    logw = np.asarray(logw, dtype=float)
    if logw.shape != (N_STATE,) or not np.all(np.isfinite(logw)):
        raise ParameterError(f"LQR weights must be 16 finite log10 values ({', '.join(STATE_NAMES)}), got {logw!r}")
    if not (np.isfinite(r) and r > 0):
        raise ParameterError(f"LQR control weight r must be finite and positive, got {r!r}")
    if not (np.isfinite(tau) and tau >= 0):
        raise ParameterError(f"the actuator's time constant must be finite and >= 0 s, got {tau!r}")
    Q = np.diag(10.0 ** logw)
    R = r * np.eye(G.shape[1])
    if tau > 0.0:
        A, G = augmented_plant(A, G, tau)
        Q = np.pad(Q, (0, G.shape[1]))  # the delivered forces unweighted
    try:
        K, _, _ = control.lqr(A, G, Q, R)
    except Exception as exc:  # control raises several types (ControlArgument, LinAlgError, ValueError)
        raise LQRDesignError(f"LQR design failed: {exc}") from None
    K = np.asarray(K, dtype=float)
    if not np.all(np.isfinite(K)):
        raise LQRDesignError("LQR design returned a non-finite gain")
    if np.max(np.linalg.eigvals(A - G @ K).real) >= 0:
        raise LQRDesignError("LQR gain does not stabilise the closed loop")
    return K


def lqr_gains(A: np.ndarray, G: np.ndarray, logw: np.ndarray, r: float = 1.0, *,
              tau: float = 0.0) -> tuple[np.ndarray, list[str | None]]:
    """Gains for a population: A (P,16,16), logw (16,) or (P,16); ``tau`` as :func:`lqr_gain`.

    Returns
    -------
    K : (P, 4, 16) gains ((P, 4, 20) with the lag), NaN for candidates whose design failed.
    errors : list of P messages (None where the design succeeded).
    """
    P = A.shape[0]
    logw = np.broadcast_to(np.asarray(logw, dtype=float), (P, N_STATE))
    K = np.full((P, G.shape[1], N_STATE + (G.shape[1] if tau > 0.0 else 0)), np.nan)
    errors: list[str | None] = [None] * P
    for p in range(P):
        try:
            K[p] = lqr_gain(A[p], G, logw[p], r, tau=tau) if tau > 0.0 else lqr_gain(A[p], G, logw[p], r)
        except LQRDesignError as exc:
            errors[p] = str(exc)
    return K, errors
