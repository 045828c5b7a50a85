"""The evaluation session shared by every algorithm: budget, replay, retries, log, progress.

An algorithm asks a :class:`Session` to evaluate a whole population at once
(:meth:`Session.evaluate`) and marks the end of each generation or
temperature step (:meth:`Session.end_iteration`).  The session

* enforces the evaluation budget (a request beyond it raises
  :class:`BudgetExhausted`; algorithms size their last batch with
  :attr:`Session.remaining`);
* answers candidates from a resumed trial log while the logged ``x`` equals
  the requested one, and evaluates only the rest;
* calls the :data:`~susp_ros.optim.problem.EvaluateFn` once per batch, retrying a
  batch that raised :class:`~susp_ros.errors.EvaluationError`;
* appends every new trial to the log as its batch completes;
* keeps the best candidate, the convergence history and reports
  :class:`ProgressInfo` per iteration.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.metrics import FAILED_OBJECTIVE
from ..errors import EvaluationError, TrialLogError
from .problem import REQUIRED_RESULT_KEYS, EvaluateFn, SearchSpace
from .trial_log import Trial, TrialLog

__all__ = ["ProgressInfo", "Session", "BudgetExhausted", "objective_of"]


@dataclass(frozen=True)
class ProgressInfo:
    """Progress after one generation (GA, NSGA-II) or temperature step (SA).

    Attributes
    ----------
    method : str
    iteration : int, 1-based generation / temperature step
    evaluations : int, evaluations so far (including those answered from a resumed log)
    budget : int
    best_objective : float, best penalised objective so far
    feasible_fraction : float, fraction of this iteration's candidates that are feasible
    evaluations_per_second : float, new evaluations (not replayed) per wall-clock second since the start
    best_x : (n_var,) best candidate so far
    replayed : int, evaluations answered from the resumed log so far
    elapsed : float, wall time since the start (s)
    """

    method: str
    iteration: int
    evaluations: int
    budget: int
    best_objective: float
    feasible_fraction: float
    evaluations_per_second: float
    best_x: np.ndarray
    replayed: int
    elapsed: float


class BudgetExhausted(Exception):
    """Internal: an algorithm asked for more evaluations than the budget allows."""


def objective_of(r: Mapping[str, Any]) -> float:
    """The penalised objective of a result dict; non-finite -> the core's failed value (1e9)."""
    v = float(r["objective"])
    return v if math.isfinite(v) else FAILED_OBJECTIVE


class Session:
    """Evaluation bookkeeping of one optimisation run (see the module docstring).

    Parameters
    ----------
    evaluate : EvaluateFn
    space : SearchSpace
    budget : int, maximum number of evaluations
    method : str, for progress reports
    log : TrialLog, optional, already opened
    logged : trials read from a resumed log
    progress : callback per iteration
    retries : int, extra attempts for a batch that raised EvaluationError
    required_keys : keys every result dict must hold (a batch missing one is an EvaluationError)
    """

    def __init__(self, evaluate: EvaluateFn, space: SearchSpace, budget: int, *, method: str = "",
                 log: TrialLog | None = None, logged: Sequence[Trial] = (),
                 progress: Callable[[ProgressInfo], None] | None = None, retries: int = 2,
                 required_keys: Sequence[str] = REQUIRED_RESULT_KEYS) -> None:
        self._fn = evaluate
        self.required_keys = tuple(dict.fromkeys((*REQUIRED_RESULT_KEYS, *required_keys)))
        self.space = space
        self.budget = int(budget)
        self.method = method
        self.log = log
        self._logged = list(logged)
        self._progress = progress
        self.retries = int(retries)
        self.X: list[np.ndarray] = []
        self.results: list[dict[str, Any]] = []
        self.objectives: list[float] = []
        self.n_batches = 0
        self.n_replayed = 0
        self.n_new = 0
        self.iteration = 0
        self.best_index = -1
        self.best_objective = math.inf
        self.history_evals: list[int] = []
        self.history_best: list[float] = []
        self.history_feasible: list[float] = []
        self._iter_start = 0
        self.t_start = time.perf_counter()

    # -- queries ------------------------------------------------------------------------------
    @property
    def n_evals(self) -> int:
        """Evaluations so far (new plus replayed)."""
        return len(self.results)

    @property
    def remaining(self) -> int:
        """Evaluations left in the budget."""
        return self.budget - self.n_evals

    @property
    def best_x(self) -> np.ndarray:
        return self.X[self.best_index].copy() if self.best_index >= 0 else np.full(self.space.n_var, np.nan)

    @property
    def pending(self) -> int:
        """Evaluations since the last :meth:`end_iteration`."""
        return self.n_evals - self._iter_start

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, X: np.ndarray) -> list[dict[str, Any]]:
        """Evaluate a population (P, n_var); returns P result dicts.

        Raises
        ------
        BudgetExhausted
            P exceeds :attr:`remaining`.
        EvaluationError
            The batch failed ``1 + retries`` times, or the EvaluateFn answered
            with the wrong number of results or malformed ones.
        TrialLogError
            A replayed candidate differs from the logged one (not the same run).
        """
        X = np.array(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.space.n_var:
            raise ValueError(f"internal: population must be (P, {self.space.n_var}), got {X.shape}")
        P = X.shape[0]
        if P == 0:
            return []
        if P > self.remaining:
            raise BudgetExhausted(f"{P} evaluations requested, {self.remaining} left")
        start = self.n_evals
        results: list[dict[str, Any] | None] = [None] * P
        n_rep = 0
        for j in range(P):
            i = start + j
            if i >= len(self._logged):
                break
            t = self._logged[i]
            if not _same_x(t.x, X[j]):
                raise TrialLogError(
                    f"trial log {str(self.log.path) if self.log else '?'!r}: line {t.line}: trial {i} has "
                    f"x = {t.x.tolist()} but the resumed run asks for x = {X[j].tolist()}; the log is not a "
                    "prefix of this run (different code, options or evaluator); nothing was written")
            results[j] = t.result
            n_rep += 1
        if n_rep < P:
            todo = X[n_rep:]
            new = self._call(todo)
            if self.log is not None:
                self.log.append(self.n_batches, start + n_rep, todo, new)
            results[n_rep:] = new
            self.n_new += len(new)
        self.n_replayed += n_rep
        self.n_batches += 1
        out: list[dict[str, Any]] = [r for r in results if r is not None]
        for j, r in enumerate(out):
            f = objective_of(r)
            self.X.append(X[j].copy())
            self.results.append(r)
            self.objectives.append(f)
            if f < self.best_objective:
                self.best_objective = f
                self.best_index = len(self.results) - 1
        return out

    def _call(self, X: np.ndarray) -> list[dict[str, Any]]:
        last: Exception | None = None
        attempts = 1 + max(0, self.retries)
        for _ in range(attempts):
            try:
                res = self._fn(X.copy())
                return _check_results(res, X.shape[0], self.required_keys)
            except EvaluationError as exc:
                last = exc
        raise EvaluationError(
            f"batch {self.n_batches} ({X.shape[0]} candidates, evaluations {self.n_evals}..."
            f"{self.n_evals + X.shape[0] - 1}) failed {attempts} times, stopping: {last}"
            + ("; every completed trial is in the log, resume it to continue" if self.log is not None else ""))

    def end_iteration(self) -> None:
        """Close a generation / temperature step: record history and report progress."""
        if self.pending == 0:
            return
        self.iteration += 1
        sl = self.results[self._iter_start:]
        feas = sum(bool(r.get("feasible", False)) for r in sl) / len(sl)
        self._iter_start = self.n_evals
        self.history_evals.append(self.n_evals)
        self.history_best.append(self.best_objective)
        self.history_feasible.append(feas)
        if self._progress is not None:
            el = time.perf_counter() - self.t_start
            self._progress(ProgressInfo(
                method=self.method, iteration=self.iteration, evaluations=self.n_evals, budget=self.budget,
                best_objective=self.best_objective, feasible_fraction=feas,
                evaluations_per_second=self.n_new / el if el > 0 else 0.0, best_x=self.best_x,
                replayed=self.n_replayed, elapsed=el))


def _same_x(a: np.ndarray, b: np.ndarray) -> bool:
    """Exact match up to 1e-12 relative (JSON round-trips floats exactly, so this is equality)."""
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 1e-12 * np.maximum(np.abs(a), np.abs(b))))


def _check_results(res: Any, P: int, required: Sequence[str]) -> list[dict[str, Any]]:
    if not isinstance(res, Sequence) or isinstance(res, str | bytes):
        raise EvaluationError(f"the evaluator returned {type(res).__name__}, expected a list of {P} result dicts")
    if len(res) != P:
        raise EvaluationError(f"the evaluator returned {len(res)} results for {P} candidates")
    out = []
    for k, r in enumerate(res):
        if not isinstance(r, Mapping):
            raise EvaluationError(f"result {k} is a {type(r).__name__}, expected a dict")
        missing = [key for key in required if key not in r]
        if missing:
            raise EvaluationError(f"result {k} lacks {', '.join(map(repr, missing))}")
        try:
            float(r["objective"])
        except (TypeError, ValueError):
            raise EvaluationError(f"result {k}: objective {r['objective']!r} is not a number") from None
        out.append(r if isinstance(r, dict) else dict(r))
    return out
