"""Real-coded genetic algorithm (pymoo ``GA``) through the ask/tell interface.

The paper's GA minimises the penalised objective Y = f + alpha sum max(0, g_i)
(eqs. 16-17) over the six Table 2 variables.  Here that is pymoo's
single-objective :class:`~pymoo.algorithms.soo.nonconvex.ga.GA`: uniform
random initial population, binary tournament selection, simulated binary
crossover (SBX: a pair crosses with probability 0.9, each variable with
probability 0.5, distribution index 15), polynomial mutation (an offspring
mutates with probability 0.9, each variable with probability 1/n_var,
distribution index 20), duplicate elimination and (mu + lambda) fitness
survival, on the raw bounds.  The objective is the result dict's
``objective`` (the penalty is already in it, so pymoo sees an unconstrained
problem).

Each generation is one ``ask()`` (a population of ``pop_size`` offspring), one
:meth:`Session.evaluate` (one EvaluateFn call for the whole population) and
one ``tell()``.  The last generation is cut to the remaining budget, so the
number of evaluations never exceeds it.  All randomness comes from pymoo's
``numpy.random.Generator`` seeded with ``seed``: one seed, one result.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import ParameterError
from .session import Session, objective_of

__all__ = ["GA_DEFAULTS", "minimize_ga", "check_options"]

#: Algorithm options (``options=`` of :func:`susp_ros.optim.runner.run`) and their defaults.
GA_DEFAULTS: dict[str, float] = {"crossover_prob": 0.9, "crossover_eta": 15.0, "mutation_eta": 20.0}


def check_options(options: Mapping[str, Any] | None, defaults: Mapping[str, float], method: str) -> dict[str, float]:
    """Merge ``options`` over ``defaults``; unknown keys or non-finite values raise ParameterError.

    Ranges common to the pymoo methods are checked here too: ``crossover_prob``
    within [0, 1], ``crossover_eta`` and ``mutation_eta`` positive.
    """
    out = dict(defaults)
    for k, v in (options or {}).items():
        if k not in defaults:
            raise ParameterError(f"unknown option {k!r} for method {method!r}; valid: {', '.join(defaults)}")
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise ParameterError(f"option {k!r} of {method!r} must be a number, got {v!r}") from None
        if not np.isfinite(fv):
            raise ParameterError(f"option {k!r} of {method!r} must be finite, got {v!r}")
        out[k] = fv
    if "crossover_prob" in out and not 0.0 <= out["crossover_prob"] <= 1.0:
        raise ParameterError(f"option 'crossover_prob' of {method!r} must be within [0, 1], "
                             f"got {out['crossover_prob']!r}")
    for k in ("crossover_eta", "mutation_eta"):
        if k in out and not out[k] > 0:
            raise ParameterError(f"option {k!r} of {method!r} must be positive, got {out[k]!r}")
    return out


def _quiet_pymoo() -> None:
    # pymoo prints a hint to stdout when its compiled modules are missing; keep stdout clean (--json)
    from pymoo.config import Config
    Config.warnings["not_compiled"] = False


def pymoo_loop(session: Session, algorithm: Any, problem: Any,
               values: Any) -> None:
    """Drive a pymoo algorithm with ask/tell until the budget is used.

    ``values(results) -> dict`` maps the result dicts of a batch to pymoo's
    ``F`` (and ``G``) arrays.
    """
    from pymoo.core.evaluator import Evaluator
    from pymoo.problems.static import StaticProblem

    evaluator = Evaluator()
    while session.remaining > 0:
        pop = algorithm.ask()
        if pop is None or len(pop) == 0:
            break   # no new non-duplicate offspring could be produced
        if len(pop) > session.remaining:
            pop = pop[:session.remaining]
        X = np.asarray(pop.get("X"), dtype=float)
        results = session.evaluate(X)
        evaluator.eval(StaticProblem(problem, **values(results)), pop)
        algorithm.tell(infills=pop)
        session.end_iteration()


def minimize_ga(session: Session, *, seed: int, pop_size: int = 40,
                options: Mapping[str, Any] | None = None) -> None:
    """Run the GA on ``session`` until its budget is used (results are in the session).

    Parameters
    ----------
    session : Session
    seed : int
    pop_size : int, population (and offspring per generation)
    options : crossover_prob, crossover_eta, mutation_eta (see :data:`GA_DEFAULTS`)
    """
    _quiet_pymoo()
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.core.problem import Problem
    from pymoo.core.termination import NoTermination
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.sampling.rnd import FloatRandomSampling

    opt = check_options(options, GA_DEFAULTS, "ga")
    sp = session.space
    problem = Problem(n_var=sp.n_var, n_obj=1, n_ieq_constr=0, xl=sp.lower.copy(), xu=sp.upper.copy())
    algorithm = GA(pop_size=pop_size, sampling=FloatRandomSampling(),
                   crossover=SBX(prob=opt["crossover_prob"], eta=opt["crossover_eta"]),
                   mutation=PM(eta=opt["mutation_eta"]), eliminate_duplicates=True)
    algorithm.setup(problem, termination=NoTermination(), seed=int(seed), verbose=False)

    def values(results: list[dict[str, Any]]) -> dict[str, np.ndarray]:
        return {"F": np.array([[objective_of(r)] for r in results], dtype=float)}

    pymoo_loop(session, algorithm, problem, values)
