"""The plant's one-step update, and a time-domain simulation built on it.

:class:`Stepper` advances x[k+1] = Phi x[k] + Bq0 Q[k] + Bq1 Q[k+1] + Gd F[k]
one step at a time for a population.  The plant node uses it (P = 1) and so
does the evaluator whenever the loop is not linear time-invariant at the plant
rate (controller slower than the plant, a force limit, a nonlinear law):
:func:`stepper_response` with a :class:`Controller`.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from ..control import clip_forces, state_feedback
from ..discretize import DiscreteModel

__all__ = ["Controller", "Stepper", "stepper_response"]


@dataclass(frozen=True)
class Controller:
    """A control law held for ``every`` plant steps, clipped to +-limit.

    Either full-state feedback F = -K x (``K``), or any law ``law(x) -> F``
    (P, 16) -> (P, 4) (the semi-active dampers of :mod:`susp_ros.core.control`).

    Attributes
    ----------
    K : (P, 4, 16) gains (N per state unit); None for passive or a law.
    every : int
        Controller period in plant steps (plant rate / controller rate).
    limit : float or None
        Force limit per actuator (N), None = unlimited.
    law : callable or None
        Unclipped forces (P, 4) of states (P, 16); used instead of ``K``.
    """

    K: np.ndarray | None = None
    every: int = 1
    limit: float | None = None
    law: Callable[[np.ndarray], np.ndarray] | None = None

    @property
    def active(self) -> bool:
        return self.K is not None or self.law is not None

    def force(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces (P, 4) for states x (P, 16) and whether each design saturated (P,)."""
        if self.law is not None:
            f = self.law(x)
        elif self.K is None:
            return np.zeros((x.shape[0], 4)), np.zeros(x.shape[0], dtype=bool)
        else:
            f = state_feedback(self.K, x)
        return clip_forces(f, self.limit)


class Stepper:
    """One-step exact update of the discretised plant for P designs.

    Parameters
    ----------
    disc : DiscreteModel
        Discrete matrices (P designs).
    x0 : (P, 16) array, optional
        Initial state (default: rest).
    """

    def __init__(self, disc: DiscreteModel, x0: np.ndarray | None = None) -> None:
        self.disc = disc
        P, n, _ = disc.Phi.shape
        self.x = np.zeros((P, n)) if x0 is None else np.array(x0, dtype=float)
        # one matrix [Phi | Bq0 | Bq1 | Gd] so a step is one batched product
        self._M = np.concatenate([disc.Phi, disc.Bq0, disc.Bq1, disc.Gd], axis=2)
        self._u = np.zeros((P, self._M.shape[2], 1))

    def step(self, q_k: np.ndarray, q_k1: np.ndarray, f_k: np.ndarray) -> np.ndarray:
        """Advance one plant step.

        Parameters
        ----------
        q_k, q_k1 : (4,) or (P, 4) road elevations at t_k and t_k+1 (m).
        f_k : (P, 4) or (4,) actuator forces held over the step (N).

        Returns
        -------
        (P, 16) the new state x[k+1] (also stored in ``self.x``).
        """
        u = self._u
        n = self.x.shape[1]
        u[:, :n, 0] = self.x
        u[:, n:n + 4, 0] = q_k
        u[:, n + 4:n + 8, 0] = q_k1
        u[:, n + 8:n + 12, 0] = f_k
        self.x = np.matmul(self._M, u)[:, :, 0]
        return self.x


def stepper_response(disc: DiscreteModel, q: np.ndarray, ctrl: Controller,
                     block: int = 1000) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
    """Simulate with :class:`Stepper`, yielding time blocks.

    Parameters
    ----------
    disc : DiscreteModel
    q : (N+1, 4) road samples at t_k = k dt (m).
    ctrl : Controller
    block : int
        Samples per yielded block.

    Yields
    ------
    (k0, X, F) : start index, states (P, 16, nb) at samples k0..k0+nb-1 and
        the forces (P, 4, nb) that acted over the step ending at each sample
        (zero at k = 0): the value a sensor sampled at t_k sees before the
        controller updates (left limit).
    """
    n1 = q.shape[0]
    st = Stepper(disc)
    P = disc.Phi.shape[0]
    f = np.zeros((P, 4))
    for k0 in range(0, n1, block):
        nb = min(block, n1 - k0)
        X = np.empty((P, 16, nb))
        F = np.empty((P, 4, nb))
        for j in range(nb):
            k = k0 + j
            X[:, :, j] = st.x
            F[:, :, j] = f
            if k + 1 < n1:
                if ctrl.active and k % ctrl.every == 0:
                    f, _ = ctrl.force(st.x)
                st.step(q[k], q[k + 1], f)
        yield k0, X, F

