"""Shared helpers of the optimiser tests: a cheap analytic EvaluateFn with a known optimum."""
from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from susp_ros.optim import SearchSpace

#: optimum of the shifted sphere, as fractions of each variable's range
SPHERE_CENTRE = np.array([0.30, 0.70, 0.55, 0.20, 0.80, 0.45])


class Sphere:
    """Shifted sphere in the unit-scaled space: f = sum(((x - x*) / span)^2), x* inside the bounds.

    Returns dicts like the core's (objective, feasible, g (17), seat_wrms,
    tyre_defl_max, travel_max) so every method can use it; feasible when
    f <= 0.1 (g[0] = f - 0.1), objective = f + 1e4 * max(0, g[0]) like the paper's penalty.
    Counts calls and evaluated candidates; can raise after a number of calls.
    """

    def __init__(self, space: SearchSpace, *, raise_after: int | None = None,
                 exc: type[BaseException] = KeyboardInterrupt, fail_first: int = 0) -> None:
        self.space = space
        self.centre = space.lower + SPHERE_CENTRE[: space.n_var] * space.span if space.n_var <= 6 else None
        self.calls = 0
        self.evaluated = 0
        self.raise_after = raise_after
        self.exc = exc
        self.fail_first = fail_first

    @property
    def optimum(self) -> np.ndarray:
        return self.centre

    def f(self, X: np.ndarray) -> np.ndarray:
        return np.sum(((X - self.centre) / self.space.span) ** 2, axis=1)

    def __call__(self, X: np.ndarray) -> list[dict[str, Any]]:
        from susp_ros.optim import EvaluationError

        if self.raise_after is not None and self.calls >= self.raise_after:
            raise self.exc("simulated kill")
        self.calls += 1
        if self.fail_first > 0:
            self.fail_first -= 1
            raise EvaluationError("simulated evaluator death")
        X = self.space.check(X)
        self.evaluated += X.shape[0]
        f = self.f(X)
        out = []
        for x, v in zip(X, f, strict=True):
            g = np.full(17, -1.0)
            g[0] = v - 0.1
            out.append({"objective": float(v + 1e4 * max(0.0, g[0])), "feasible": bool(g[0] <= 0),
                        "g": g.tolist(), "seat_wrms": float(v),
                        "tyre_defl_max": [float(abs(x[0] - self.centre[0]) / self.space.span[0])] * 4,
                        "travel_max": [float(abs(x[2] - self.centre[2]) / self.space.span[2])] * 4,
                        "design": self.space.as_mapping(x)})
        return out


@pytest.fixture
def space() -> SearchSpace:
    return SearchSpace.default()


@pytest.fixture
def sphere(space: SearchSpace) -> Sphere:
    return Sphere(space)
