"""Exact discretisation of the full-car state space at the plant step.

The road input is treated as piecewise linear between samples (first-order
hold, exact for a road that is linear between samples) and the actuator force
as piecewise constant (zero-order hold, as a digital controller applies it):

    x[k+1] = Phi x[k] + Bq0 Q[k] + Bq1 Q[k+1] + Gd F[k]

with every matrix taken from one matrix exponential of an augmented system
(Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, sec. 6.3.2).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

__all__ = ["DiscreteModel", "discretize"]


@dataclass(frozen=True)
class DiscreteModel:
    """Discrete-time matrices for a population of P designs (step ``dt`` in s).

    Attributes
    ----------
    Phi : (P, 16, 16) state transition over one step (-).
    Bq0, Bq1 : (P, 16, 4) weights of the road samples Q[k] and Q[k+1] (1/m units of x).
    Gd : (P, 16, 4) zero-order-hold actuator input matrix (units of x per N).
    dt : float, step (s).
    """

    Phi: np.ndarray
    Bq0: np.ndarray
    Bq1: np.ndarray
    Gd: np.ndarray
    dt: float


def discretize(A: np.ndarray, B: np.ndarray, G: np.ndarray, dt: float) -> DiscreteModel:
    """Discretise ``x' = A x + B Q + G F`` exactly (FOH on Q, ZOH on F).

    Parameters
    ----------
    A : (P, n, n) or (n, n) state matrices.
    B : (n, m) road input matrix.
    G : (n, mf) actuator matrix.
    dt : float
        Plant step (s), finite and positive.

    Returns
    -------
    DiscreteModel
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ParameterError(f"plant step dt must be finite and positive, got {dt!r} s")
    A = np.asarray(A, dtype=float)
    if A.ndim == 2:
        A = A[None]
    P, n, _ = A.shape
    m = B.shape[1]
    mf = G.shape[1]
    N = n + 2 * m + mf
    Mbig = np.zeros((P, N, N))
    Mbig[:, :n, :n] = A * dt
    Mbig[:, :n, n:n + m] = B * dt
    Mbig[:, n:n + m, n + m:n + 2 * m] = np.eye(m)
    Mbig[:, :n, n + 2 * m:] = G * dt
    import scipy.linalg  # on first use: ~0.3 s, not needed by the nodes that import DiscreteModel only

    E = scipy.linalg.expm(Mbig)
    Phi = E[:, :n, :n]
    G1 = E[:, :n, n:n + m]  # integral of the held part
    G2 = E[:, :n, n + m:n + 2 * m]  # integral of the ramp part
    Gd = E[:, :n, n + 2 * m:]
    return DiscreteModel(Phi=np.ascontiguousarray(Phi), Bq0=np.ascontiguousarray(G1 - G2),
                         Bq1=np.ascontiguousarray(G2), Gd=np.ascontiguousarray(Gd), dt=float(dt))
