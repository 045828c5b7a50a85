"""Exact discretisation of the full-car state space at the plant step.

The road input is treated as piecewise linear between samples (first-order
hold, exact for a road that is linear between samples) and the actuator force
as piecewise constant (zero-order hold, as a digital controller applies it):

    x[k+1] = Phi x[k] + Bq0 Q[k] + Bq1 Q[k+1] + Gd F[k]

with every matrix taken from one matrix exponential of an augmented system
(Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, sec. 6.3.2).

A road-rate input ``Bd Q'`` (tyre damping) fits the same hold: with Q linear
between samples, Q' is the constant (Q[k+1] - Q[k]) / dt over the step, so it
adds ``Gamma0 Bd (Q[k+1] - Q[k]) / dt`` with ``Gamma0 = int_0^dt e^{A s} ds``,
the zero-order-hold integral that ``Gd`` already uses.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError

__all__ = ["DiscreteModel", "discretize", "discretize_model"]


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


def discretize(A: np.ndarray, B: np.ndarray, G: np.ndarray, dt: float,
               Bd: np.ndarray | None = None) -> DiscreteModel:
    """Discretise ``x' = A x + B Q + Bd Q' + G F`` exactly (FOH on Q, ZOH on F).

    Parameters
    ----------
    A : (P, n, n) or (n, n) state matrices.
    B : (n, m) road input matrix.
    G : (n, mf) actuator matrix.
    dt : float
        Plant step (s), finite and positive.
    Bd : (n, m), optional
        Road-rate input matrix (:attr:`FullCarModel.Bd`, tyre damping); None or zero: none.
        Callers with a model pass ``Bd=model.Bd`` (or use :func:`discretize_model`).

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
    rate = Bd is not None and bool(np.any(Bd))
    if rate:  # Q' is held over the step like F: one more set of held inputs
        G = np.concatenate([G, np.asarray(Bd, dtype=float)], axis=-1)
    mf = G.shape[-1]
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
    Bq0, Bq1 = G1 - G2, G2
    if rate:
        Gd, Gr = Gd[:, :, :mf - m], Gd[:, :, mf - m:] / dt
        Bq0, Bq1 = Bq0 - Gr, Bq1 + Gr
    return DiscreteModel(Phi=np.ascontiguousarray(Phi), Bq0=np.ascontiguousarray(Bq0),
                         Bq1=np.ascontiguousarray(Bq1), Gd=np.ascontiguousarray(Gd), dt=float(dt))


def discretize_model(model: Any, dt: float) -> DiscreteModel:
    """:func:`discretize` of a :class:`~susp_ros.core.model.FullCarModel`, road rate (tyre damping) included."""
    return discretize(model.A, model.B, model.G, dt, Bd=model.Bd)
