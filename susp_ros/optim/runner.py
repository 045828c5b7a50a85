"""One entry point for every method: validate, open the log, run, summarise.

>>> from susp_ros.optim import SearchSpace, batch_evaluate_fn, run
>>> space = SearchSpace.default()
>>> res = run("ga", batch_evaluate_fn("passive", space=space), space, seed=1, budget=2000)
>>> res.best_x, res.best["objective"], res.feasible_any

Everything that can be checked is checked before the first evaluation (and
before the log is created or read for writing): the method, seed, budget,
population size, retries and algorithm options; the space is validated when
it is built.  A resumed log is validated in full before anything is written.
"""
from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from .ga import GA_DEFAULTS, check_options, minimize_ga
from .nsga2 import NSGA2_DEFAULTS, ParetoSet, minimize_nsga2, pareto_set
from .problem import EvaluateFn, SearchSpace
from .sa import SA_DEFAULTS, SA_SCIPY_DEFAULTS, _check_sa, _check_sa_scipy, minimize_sa, minimize_sa_scipy
from .session import ProgressInfo, Session
from .trial_log import TrialLog

__all__ = ["METHODS", "DEFAULT_POP_SIZE", "DEFAULT_BUDGET", "QUICK_BUDGET", "OptResult", "run", "default_options",
           "min_budget", "write_summary"]

METHODS: tuple[str, ...] = ("ga", "sa", "sa-scipy", "nsga2")
#: population (GA, NSGA-II) or number of chains (SA); sa-scipy has none
DEFAULT_POP_SIZE: dict[str, int | None] = {"ga": 40, "sa": 16, "sa-scipy": None, "nsga2": 40}
#: recommended "paper-size" budgets (evaluations)
DEFAULT_BUDGET: dict[str, int] = {"ga": 2000, "sa": 2000, "sa-scipy": 2000, "nsga2": 2000}
#: recommended budgets for a quick demo (evaluations)
QUICK_BUDGET: dict[str, int] = {"ga": 800, "sa": 800, "sa-scipy": 300, "nsga2": 800}

_DEFAULTS: dict[str, dict[str, float]] = {"ga": GA_DEFAULTS, "sa": SA_DEFAULTS, "sa-scipy": SA_SCIPY_DEFAULTS,
                                          "nsga2": NSGA2_DEFAULTS}


def default_options(method: str) -> dict[str, float]:
    """The algorithm options of ``method`` with their defaults."""
    _check_method(method)
    return dict(_DEFAULTS[method])


def min_budget(method: str, pop_size: int | None = None) -> int:
    """Smallest accepted budget: one population (GA, NSGA-II), two batches of chains (SA), 1 (sa-scipy)."""
    _check_method(method)
    p = DEFAULT_POP_SIZE[method] if pop_size is None else pop_size
    if method == "sa":
        return 2 * int(p or 0)
    if method == "sa-scipy":
        return 1
    return int(p or 0)


@dataclass
class OptResult:
    """Outcome of :func:`run`.

    Attributes
    ----------
    method, seed, budget, pop_size : the run's settings
    space : SearchSpace
    best_x : (n_var,) candidate with the lowest penalised objective of all evaluated
    best : its result dict (the ``susp eval --json`` keys for the core back-ends)
    best_objective : float
    feasible_any : bool, whether any evaluated candidate was feasible
    n_evals : int, evaluations in the run (n_new + n_replayed), <= budget
    n_new, n_replayed : evaluated in this process / answered from a resumed log
    wall_time : float, s (this process, replay included)
    history_evals, history_best, history_feasible : per iteration: evaluations so far, best
        objective so far, feasible fraction of the iteration's candidates (convergence plot)
    pareto : ParetoSet for nsga2 (None otherwise)
    options : algorithm options used
    X, objectives : every evaluated candidate (n_evals, n_var) and its objective
    """

    method: str
    seed: int
    budget: int
    pop_size: int | None
    space: SearchSpace
    best_x: np.ndarray
    best: dict[str, Any]
    best_objective: float
    feasible_any: bool
    n_evals: int
    n_new: int
    n_replayed: int
    wall_time: float
    history_evals: np.ndarray
    history_best: np.ndarray
    history_feasible: np.ndarray
    pareto: ParetoSet | None = None
    options: dict[str, float] = field(default_factory=dict)
    X: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    objectives: np.ndarray = field(default_factory=lambda: np.empty(0))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the best result dict under ``best``; Pareto results under ``pareto``)."""
        out: dict[str, Any] = {
            "method": self.method, "seed": self.seed, "budget": self.budget, "pop_size": self.pop_size,
            "n_evals": self.n_evals, "n_new": self.n_new, "n_replayed": self.n_replayed,
            "wall_time_s": self.wall_time, "feasible_any": self.feasible_any,
            "best_objective": self.best_objective, "best_x": self.space.as_mapping(self.best_x),
            "best": self.best, "options": self.options, "space": self.space.to_dict(),
            "history": {"evaluations": self.history_evals.tolist(), "best_objective": self.history_best.tolist(),
                        "feasible_fraction": self.history_feasible.tolist()},
        }
        if self.pareto is not None:
            out["pareto"] = {"objectives": ["seat_wrms", "tyre_defl_max", "travel_max"],
                             "F": self.pareto.F.tolist(), "X": self.pareto.X.tolist(),
                             "results": self.pareto.results}
        return out

    def summary(self, mode: str, backend: str, controller: str | None = None) -> dict[str, Any]:
        """:meth:`as_dict` with the mode, the back-end and, with a ``controller``, the law of the best."""
        out = self.as_dict()
        out.update({"mode": mode, "backend": backend})
        if controller is not None:
            lv = {k: float(v[0]) for k, v in self.space.law_values(self.best_x).items()}
            out["controller"] = {"name": controller, "params": lv}
            if isinstance(out.get("best"), dict):
                out["best"]["controller"] = out["controller"]
        return out


def write_summary(path: str | Path, summary: Mapping[str, Any]) -> None:
    """Write a run's summary as JSON to ``path`` (through a temporary file: never half written)."""
    def jsonable(o: Any) -> Any:
        if isinstance(o, np.ndarray):
            return o.tolist()
        return o.item() if isinstance(o, np.generic) else str(o)

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(summary, indent=1, default=jsonable))
    tmp.replace(path)


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ParameterError(f"unknown optimisation method {method!r}; valid: {', '.join(METHODS)}")


def _check_int(name: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | np.integer):
        raise ParameterError(f"{name} must be an integer, got {v!r}")
    if int(v) < lo:
        raise ParameterError(f"{name} must be >= {lo}, got {v!r}")
    return int(v)


def _check_pop_budget(method: str, pop_size: int | None, budget: int | None) -> tuple[int | None, int]:
    """The population (None for sa-scipy) and the budget of a run, checked."""
    if method == "sa-scipy":
        if pop_size is not None:
            raise ParameterError("sa-scipy evaluates one point at a time: pop_size must not be given")
        ps: int | None = None
    else:
        ps = _check_int("pop_size", DEFAULT_POP_SIZE[method] if pop_size is None else pop_size, 2)
    budget = _check_int("budget", DEFAULT_BUDGET[method] if budget is None else budget, 1)
    need = min_budget(method, ps)
    if budget < need:
        what = {"sa": f"two batches of {ps} chains", "ga": f"one population of {ps}",
                "nsga2": f"one population of {ps}"}.get(method, "one evaluation")
        raise ParameterError(f"budget {budget} is too small for {method}: it needs at least {need} ({what})")
    return ps, budget


def _method_options(method: str, options: Mapping[str, Any] | None) -> dict[str, float]:
    """The algorithm options of ``method``: its defaults updated with ``options``, checked."""
    if method == "sa":
        return _check_sa(options)
    if method == "sa-scipy":
        return _check_sa_scipy(options)
    return check_options(options, _DEFAULTS[method], method)


def _minimize(method: str, session: Session, seed: int, ps: int | None, opts: dict[str, float]) -> None:
    """Run ``method``'s algorithm on ``session`` until it ends or the budget is spent."""
    if method == "ga":
        minimize_ga(session, seed=seed, pop_size=ps or 0, options=opts)
    elif method == "nsga2":
        minimize_nsga2(session, seed=seed, pop_size=ps or 0, options=opts)
    elif method == "sa":
        minimize_sa(session, seed=seed, chains=ps or 0, options=opts)
    else:
        minimize_sa_scipy(session, seed=seed, options=opts)


def run(method: str, evaluate: EvaluateFn, space: SearchSpace | None = None, seed: int = 0,
        budget: int | None = None, *, log: TrialLog | None = None,
        progress: Callable[[ProgressInfo], None] | None = None, pop_size: int | None = None,
        retries: int = 2, options: Mapping[str, Any] | None = None) -> OptResult:
    """Minimise the penalised objective (or, for nsga2, find the Pareto set) within ``budget`` evaluations.

    Parameters
    ----------
    method : "ga", "sa", "sa-scipy" or "nsga2"
    evaluate : EvaluateFn, X (P, n_var) -> P result dicts; called once per generation /
        temperature step (P = 1 per point for sa-scipy)
    space : SearchSpace (default: the six Table 2 variables)
    seed : int >= 0; the same seed (and evaluator) gives the same result
    budget : int, maximum evaluations (default :data:`DEFAULT_BUDGET`)
    log : TrialLog, optional; new (created here) or ``resume=True`` (replayed, then appended)
    progress : called with a :class:`ProgressInfo` after every generation / temperature step
    pop_size : population (ga, nsga2; default 40) or number of chains (sa; default 16);
        must be None for sa-scipy
    retries : extra attempts of a batch whose EvaluateFn call raised EvaluationError (default 2)
    options : algorithm options, see :func:`default_options`

    Returns
    -------
    OptResult

    Raises
    ------
    ParameterError
        Bad method, seed, budget, pop_size, retries or options (before anything starts).
    TrialLogError
        The log exists (new log), or a resumed log is corrupt, foreign or does not match.
    EvaluationError
        A batch failed 1 + retries times (every completed trial is in the log).
    """
    _check_method(method)
    space = space if space is not None else SearchSpace.default()
    if not isinstance(space, SearchSpace):
        raise ParameterError(f"space must be a SearchSpace, got {type(space).__name__}")
    seed = _check_int("seed", seed, 0)
    ps, budget = _check_pop_budget(method, pop_size, budget)
    retries = _check_int("retries", retries, 0)
    opts = _method_options(method, options)
    if not callable(evaluate):
        raise ParameterError(f"evaluate must be callable (an EvaluateFn), got {type(evaluate).__name__}")
    if log is not None and not isinstance(log, TrialLog):
        raise ParameterError(f"log must be a TrialLog, got {type(log).__name__}")

    t0 = time.perf_counter()
    logged = []
    if log is not None:
        logged = log.open({"method": method, "seed": seed, "budget": budget, "pop_size": ps, "options": opts,
                           "space": space.to_dict()})
    required = ("seat_wrms", "tyre_defl_max", "travel_max", "g") if method == "nsga2" else ()
    session = Session(evaluate, space, budget, method=method, log=log, logged=logged, progress=progress,
                      retries=retries, required_keys=required)
    try:
        _minimize(method, session, seed, ps, opts)
        session.end_iteration()
    finally:
        if log is not None:
            log.close()
    wall = time.perf_counter() - t0
    res = session.results
    best = dict(res[session.best_index]) if session.best_index >= 0 else {}
    return OptResult(
        method=method, seed=seed, budget=budget, pop_size=ps, space=space, best_x=session.best_x,
        best=best, best_objective=float(session.best_objective),
        feasible_any=any(bool(r.get("feasible", False)) for r in res), n_evals=session.n_evals,
        n_new=session.n_new, n_replayed=session.n_replayed, wall_time=wall,
        history_evals=np.array(session.history_evals, dtype=int),
        history_best=np.array(session.history_best, dtype=float),
        history_feasible=np.array(session.history_feasible, dtype=float),
        pareto=pareto_set(session.X, res) if method == "nsga2" else None, options=opts,
        X=np.array(session.X, dtype=float).reshape(-1, space.n_var),
        objectives=np.array(session.objectives, dtype=float))
