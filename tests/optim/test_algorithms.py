"""GA, SA and NSGA-II on a cheap analytic problem: convergence, determinism, budget, progress, validation."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import Sphere

from susp_ros.errors import ParameterError
from susp_ros.optim import METHODS, ProgressInfo, SearchSpace, non_dominated, run

BUDGET = {"ga": 2000, "sa": 2000, "sa-scipy": 600, "nsga2": 400}


@pytest.mark.parametrize("method, tol_x, tol_f", [("ga", 0.02, 1e-3), ("sa", 0.02, 1e-3)])
def test_converges_to_sphere_optimum(space: SearchSpace, method: str, tol_x: float, tol_f: float) -> None:
    for seed in (0, 1, 2):
        sphere = Sphere(space)
        r = run(method, sphere, space, seed, 2000)
        err = np.max(np.abs(r.best_x - sphere.optimum) / space.span)
        assert err < tol_x, (method, seed, err)
        assert r.best_objective < tol_f
        assert r.best["objective"] == r.best_objective
        assert r.feasible_any
        assert sphere.calls == len(r.history_evals)   # one EvaluateFn call per generation / step


def test_sa_scipy_improves_on_sphere(space: SearchSpace) -> None:
    sphere = Sphere(space)
    r = run("sa-scipy", sphere, space, 3, 600)
    assert r.n_evals == 600 and sphere.calls == 600         # one point per call
    assert r.best_objective < 0.05
    assert np.all(np.diff(r.history_best) <= 0)


@pytest.mark.parametrize("method", METHODS)
def test_same_seed_same_result_other_seed_other_trajectory(space: SearchSpace, method: str) -> None:
    b = BUDGET[method] // 2
    r1 = run(method, Sphere(space), space, 7, b)
    np.random.seed(12345)   # global numpy state must not matter
    _ = np.random.random(10)
    r2 = run(method, Sphere(space), space, 7, b)
    r3 = run(method, Sphere(space), space, 8, b)
    assert r1.best_x.tobytes() == r2.best_x.tobytes()
    assert r1.best_objective == r2.best_objective
    assert r1.X.tobytes() == r2.X.tobytes()
    assert r1.X.shape != r3.X.shape or not np.array_equal(r1.X, r3.X)
    assert r1.best_x.tobytes() != r3.best_x.tobytes()


@pytest.mark.parametrize("method, budget, pop", [("ga", 97, 10), ("ga", 40, 40), ("sa", 75, 8),
                                                 ("sa", 16, 8), ("nsga2", 55, 12), ("sa-scipy", 37, None)])
def test_budget_respected(space: SearchSpace, method: str, budget: int, pop: int | None) -> None:
    sphere = Sphere(space)
    r = run(method, sphere, space, 1, budget, pop_size=pop)
    assert r.n_evals <= budget and sphere.evaluated == r.n_evals == r.n_new
    assert r.history_evals[-1] == r.n_evals
    if method in ("ga", "nsga2", "sa-scipy"):
        assert r.n_evals == budget          # the last generation is cut to the budget


def test_progress_reports(space: SearchSpace) -> None:
    seen: list[ProgressInfo] = []
    r = run("ga", Sphere(space), space, 0, 200, pop_size=20, progress=seen.append)
    assert [p.iteration for p in seen] == list(range(1, 11))
    assert [p.evaluations for p in seen] == list(range(20, 201, 20))
    assert all(p.budget == 200 and p.method == "ga" for p in seen)
    best = [p.best_objective for p in seen]
    assert best == sorted(best, reverse=True) and best[-1] == r.best_objective
    assert all(0.0 <= p.feasible_fraction <= 1.0 for p in seen)
    assert seen[-1].evaluations_per_second > 0 and seen[-1].best_x.shape == (6,)
    assert np.array_equal(seen[-1].best_x, r.best_x)
    assert np.array_equal(r.history_feasible, [p.feasible_fraction for p in seen])


def test_reflect_folds_into_unit_interval() -> None:
    from susp_ros.optim.sa import reflect

    u = np.array([-0.25, 0.0, 0.3, 1.0, 1.2, 2.5, -1.75])
    assert np.allclose(reflect(u), [0.25, 0.0, 0.3, 1.0, 0.8, 0.5, 0.25])


def test_sa_steps_are_batches(space: SearchSpace) -> None:
    sphere = Sphere(space)
    r = run("sa", sphere, space, 0, 16 * 11, pop_size=16)
    assert sphere.calls == 11 and r.n_evals == 176   # 1 initial batch + 10 temperature steps


def test_nsga2_returns_non_dominated_feasible_set(space: SearchSpace) -> None:
    r = run("nsga2", Sphere(space), space, 0, 400, pop_size=20)
    P = r.pareto
    assert P is not None and len(P) >= 2
    assert all(x["feasible"] for x in P.results)
    assert len(non_dominated(P.F)) == len(P)


def test_nothing_feasible_continues_on_penalty(space: SearchSpace) -> None:
    class Never(Sphere):
        def __call__(self, X):  # type: ignore[override]
            out = super().__call__(X)
            for r in out:
                r["feasible"] = False
                r["objective"] += 1000.0
            return out

    r = run("ga", Never(space), space, 0, 400, pop_size=20)
    assert not r.feasible_any
    assert r.history_best[-1] < r.history_best[0]        # the penalty still guides the search
    assert np.all(r.history_feasible == 0.0)


def test_bad_run_arguments_fail_before_any_evaluation(space: SearchSpace) -> None:
    sphere = Sphere(space)
    cases = [
        (dict(method="de"), "unknown optimisation method"),
        (dict(method="ga", budget=10), "too small"),
        (dict(method="sa", budget=31), "too small"),
        (dict(method="ga", seed=-1), "seed"),
        (dict(method="ga", seed=1.5), "seed"),
        (dict(method="ga", budget=0), "budget"),
        (dict(method="ga", pop_size=1), "pop_size"),
        (dict(method="sa-scipy", pop_size=10), "pop_size"),
        (dict(method="ga", options={"foo": 1}), "unknown option"),
        (dict(method="ga", options={"crossover_prob": 2}), "crossover_prob"),
        (dict(method="sa", options={"t_ratio": 0}), "t_ratio"),
        (dict(method="sa", options={"move_prob": 1.5}), "move_prob"),
        (dict(method="sa", options={"step0": float("nan")}), "finite"),
        (dict(method="sa-scipy", options={"visit": 5}), "visit"),
        (dict(method="ga", retries=-1), "retries"),
    ]
    for kw, msg in cases:
        args = dict(method="ga", seed=0, budget=100)
        args.update(kw)
        with pytest.raises(ParameterError, match=msg):
            run(args.pop("method"), sphere, space, **args)
    assert sphere.calls == 0
