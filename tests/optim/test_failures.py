"""Failure tolerance: EvaluationError retries, malformed answers, and an evaluator that never recovers."""
from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from conftest import Sphere

from susp_ros.errors import SuspError
from susp_ros.optim import EvaluationError, SearchSpace, TrialLog, read_trial_log, run


def test_evaluation_error_is_a_susp_error() -> None:
    assert issubclass(EvaluationError, SuspError)


@pytest.mark.parametrize("method", ["ga", "sa", "nsga2"])
def test_retries_recover_same_result(space: SearchSpace, method: str) -> None:
    ref = run(method, Sphere(space), space, 4, 160, pop_size=16)
    flaky = Sphere(space, fail_first=2)          # the first batch fails twice, then succeeds
    r = run(method, flaky, space, 4, 160, pop_size=16)
    assert r.best_x.tobytes() == ref.best_x.tobytes() and r.n_evals == ref.n_evals
    assert flaky.calls == len(r.history_evals) + 2


def test_gives_up_after_retries_with_clear_error(space: SearchSpace, tmp_path: Any) -> None:
    class DiesAt(Sphere):
        def __call__(self, X):  # type: ignore[override]
            if self.calls >= 3:
                self.calls += 1
                raise EvaluationError("evaluator node 'evaluator_1' did not answer within 30 s")
            return super().__call__(X)

    fn = DiesAt(space)
    log = tmp_path / "trials.jsonl"
    with pytest.raises(EvaluationError, match=r"batch 3 .*failed 3 times.*evaluator_1.*resume") as ei:
        run("ga", fn, space, 0, 200, pop_size=20, log=TrialLog(log), retries=2)
    assert fn.calls == 3 + 3
    assert "evaluations 60...79" in str(ei.value)
    _, trials, _ = read_trial_log(log)
    assert len(trials) == 60                      # every completed batch is logged


def test_retries_zero(space: SearchSpace) -> None:
    fn = Sphere(space, fail_first=1)
    with pytest.raises(EvaluationError, match="failed 1 times"):
        run("sa", fn, space, 0, 64, pop_size=8, retries=0)


def test_malformed_answers_are_evaluation_errors(space: SearchSpace) -> None:
    def short(X: np.ndarray) -> list[dict[str, Any]]:
        return Sphere(space)(X)[:-1]

    with pytest.raises(EvaluationError, match="returned 19 results for 20"):
        run("ga", short, space, 0, 40, pop_size=20)

    def no_objective(X: np.ndarray) -> list[dict[str, Any]]:
        return [{"feasible": True} for _ in X]

    with pytest.raises(EvaluationError, match="lacks 'objective'"):
        run("ga", no_objective, space, 0, 40, pop_size=20)

    def no_metrics(X: np.ndarray) -> list[dict[str, Any]]:
        return [{"objective": 1.0, "feasible": True} for _ in X]

    with pytest.raises(EvaluationError, match="seat_wrms"):
        run("nsga2", no_metrics, space, 0, 40, pop_size=20)


def test_other_exceptions_are_not_retried(space: SearchSpace) -> None:
    fn = Sphere(space, raise_after=0, exc=RuntimeError)
    with pytest.raises(RuntimeError):
        run("ga", fn, space, 0, 40, pop_size=20)
