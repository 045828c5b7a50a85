"""NSGA-II (pymoo) for the comfort / road-holding / travel trade-off, with the paper's constraints.

Objectives (all minimised, SI units):

1. ``seat_wrms``: ISO 2631-1 Wk-weighted RMS seat acceleration (m/s^2), the
   paper's f;
2. ``max_i tyre_defl_max[i]``: worst-corner tyre deflection max |Z_i - Q_i| (m),
   road holding;
3. ``max_i travel_max[i]``: worst-corner suspension travel max |z_body,i - Z_i| (m).

Constraints: pymoo inequality constraints G = g (all 17 of the paper's g_i,
feasible when every g_i <= 0; g1 = seat_wrms - 0.315 bounds objective 1 too).
pymoo's constraint domination handles them (a feasible design dominates an
infeasible one; infeasible ones are ranked by the total violation), so no
penalty is needed.  A failed episode (non-finite metrics) gets F = G = 1e9.

Operators as pymoo's defaults for NSGA-II: random initial population, binary
tournament on rank and crowding, SBX (0.9, eta 15), polynomial mutation
(eta 20), duplicate elimination (as in :mod:`.ga`).  One generation = one EvaluateFn call.

The Pareto set returned by the runner is the non-dominated subset of *all*
feasible designs evaluated during the run (not only the final population).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.metrics import FAILED_OBJECTIVE, G_COUNT
from ..errors import EvaluationError
from .ga import _quiet_pymoo, check_options, pymoo_loop
from .session import Session

__all__ = ["NSGA2_DEFAULTS", "OBJECTIVE_NAMES", "ParetoSet", "minimize_nsga2", "objectives_of",
           "non_dominated", "pareto_set"]

NSGA2_DEFAULTS: dict[str, float] = {"crossover_prob": 0.9, "crossover_eta": 15.0, "mutation_eta": 20.0}
#: names of the three objectives, in order
OBJECTIVE_NAMES: tuple[str, str, str] = ("seat_wrms", "tyre_defl_max", "travel_max")


@dataclass
class ParetoSet:
    """Non-dominated feasible designs.

    Attributes
    ----------
    X : (k, n_var) candidates, sorted by the first objective
    F : (k, 3) objectives (:data:`OBJECTIVE_NAMES`: m/s^2, m, m)
    results : k result dicts
    """

    X: np.ndarray
    F: np.ndarray
    results: list[dict[str, Any]] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.X.shape[0])


def _finite(v: float) -> float:
    return float(v) if np.isfinite(v) else FAILED_OBJECTIVE


def objectives_of(r: Mapping[str, Any]) -> np.ndarray:
    """The three NSGA-II objectives of a result dict (non-finite -> 1e9).

    Raises
    ------
    EvaluationError
        The result dict lacks ``seat_wrms``, ``tyre_defl_max`` or ``travel_max``.
    """
    try:
        return np.array([_finite(r["seat_wrms"]), _finite(max(r["tyre_defl_max"])),
                         _finite(max(r["travel_max"]))], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise EvaluationError(f"NSGA-II needs seat_wrms, tyre_defl_max[4] and travel_max[4] in every result: "
                              f"{exc!r}") from None


def constraints_of(r: Mapping[str, Any]) -> np.ndarray:
    """The 17 g_i of a result dict (non-finite -> 1e9)."""
    try:
        g = np.asarray(r["g"], dtype=float).reshape(-1)
    except (KeyError, TypeError, ValueError) as exc:
        raise EvaluationError(f"NSGA-II needs the {G_COUNT} constraint values 'g' in every result: {exc!r}") from None
    if g.size != G_COUNT:
        raise EvaluationError(f"NSGA-II needs {G_COUNT} constraint values 'g', got {g.size}")
    return np.where(np.isfinite(g), g, FAILED_OBJECTIVE)


def non_dominated(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of F (minimisation); of identical rows the first is kept."""
    F = np.asarray(F, dtype=float)
    keep = []
    for i in range(F.shape[0]):
        le = np.all(F <= F[i], axis=1)
        lt = np.any(F < F[i], axis=1)
        dominated = np.any(le & lt)
        dup_before = np.any(np.all(F[:i] == F[i], axis=1))
        if not dominated and not dup_before:
            keep.append(i)
    return np.array(keep, dtype=int)


def pareto_set(X: Sequence[np.ndarray], results: Sequence[Mapping[str, Any]]) -> ParetoSet:
    """Non-dominated subset of the feasible ones among evaluated candidates."""
    idx = [i for i, r in enumerate(results)
           if bool(r.get("feasible", False)) and np.all(constraints_of(r) <= 0.0)]
    n_var = len(X[0]) if len(X) else 0
    if not idx:
        return ParetoSet(X=np.empty((0, n_var)), F=np.empty((0, 3)), results=[])
    F = np.array([objectives_of(results[i]) for i in idx])
    nd = non_dominated(F)
    order = nd[np.lexsort(F[nd].T[::-1])]
    sel = [idx[k] for k in order]
    return ParetoSet(X=np.array([X[i] for i in sel], dtype=float), F=F[order],
                     results=[dict(results[i]) for i in sel])


def minimize_nsga2(session: Session, *, seed: int, pop_size: int = 40,
                   options: Mapping[str, Any] | None = None) -> None:
    """Run NSGA-II on ``session`` until its budget is used (results are in the session)."""
    _quiet_pymoo()
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.core.termination import NoTermination
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.sampling.rnd import FloatRandomSampling

    opt = check_options(options, NSGA2_DEFAULTS, "nsga2")
    sp = session.space
    problem = Problem(n_var=sp.n_var, n_obj=3, n_ieq_constr=G_COUNT, xl=sp.lower.copy(), xu=sp.upper.copy())
    algorithm = NSGA2(pop_size=pop_size, sampling=FloatRandomSampling(),
                      crossover=SBX(prob=opt["crossover_prob"], eta=opt["crossover_eta"]),
                      mutation=PM(eta=opt["mutation_eta"]), eliminate_duplicates=True)
    algorithm.setup(problem, termination=NoTermination(), seed=int(seed), verbose=False)

    def values(results: list[dict[str, Any]]) -> dict[str, np.ndarray]:
        return {"F": np.array([objectives_of(r) for r in results]),
                "G": np.array([constraints_of(r) for r in results])}

    pymoo_loop(session, algorithm, problem, values)
