"""A population as work items of an :class:`~susp_ros.optim.engine.Engine` (in process, or on Dask).

Two kinds of item, each evaluated by a module-level function a Dask worker can import (no ROS):

* rows of a population in a search space's coordinates, evaluated by an
  :data:`~susp_ros.optim.problem.EvaluateFn` that is the engine's shared argument
  (:func:`evaluate_rows`; :class:`EngineEvaluateFn` is the EvaluateFn of ``susp optimize --dask``);
* designs with their per-design LQR weights and law values, evaluated on an
  :class:`~susp_ros.core.plan.EpisodeConfig` that is the shared argument (:func:`evaluate_designs`;
  :func:`evaluate_on_engine`, the ``evaluator`` node's path when ``dask_scheduler`` is set).

The shared argument (the episode) crosses the network once; then only the items (designs) and
their results do.  A design's result depends only on the design, so the results are the same
whatever the engine, the number of workers or the split (``tests/optim/test_dask_engine.py``).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .engine import Engine, map_ordered
from .problem import EvaluateFn

__all__ = ["ITEMS_PER_WORKER", "split_rows", "evaluate_rows", "EngineEvaluateFn", "DesignItem",
           "evaluate_designs", "evaluate_on_engine"]

#: work items per worker of the engine a population is split into (some slack for a slow worker)
ITEMS_PER_WORKER = 2


def split_rows(n: int, workers: int, per_worker: int = ITEMS_PER_WORKER) -> list[slice]:
    """Contiguous row ranges of ``n`` rows: ``workers * per_worker`` of them at most, none empty."""
    k = max(1, min(n, int(workers) * int(per_worker)))
    edges = np.linspace(0, n, k + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


def evaluate_rows(rows: np.ndarray, evaluate: EvaluateFn) -> list[dict[str, Any]]:
    """A work item of :class:`EngineEvaluateFn`: the rows' results."""
    return [dict(r) for r in evaluate(rows)]


class EngineEvaluateFn:
    """An :data:`~susp_ros.optim.problem.EvaluateFn` that splits each population over an engine.

    ``evaluate`` (picklable: :class:`~susp_ros.optim.problem.BatchEvaluator`,
    :class:`~susp_ros.optim.spectral.SpectralEvaluator`) is scattered to the workers once; a
    population becomes contiguous work items (:func:`split_rows`), and the results come back in the
    population's order.  ``meta`` is ``evaluate``'s (the trial log's header).
    """

    def __init__(self, evaluate: EvaluateFn, engine: Engine, per_worker: int = ITEMS_PER_WORKER) -> None:
        self.evaluate, self.engine, self.per_worker = evaluate, engine, int(per_worker)
        self.meta: dict[str, Any] = dict(getattr(evaluate, "meta", {}))

    def __call__(self, X: np.ndarray) -> list[dict[str, Any]]:
        X = np.asarray(X, dtype=float)
        items = [X[s] for s in split_rows(X.shape[0], self.engine.workers, self.per_worker)]
        return [r for part in map_ordered(self.engine, evaluate_rows, items, self.evaluate) for r in part]


#: one work item of :func:`evaluate_designs`: designs (n, 6), their LQR log10 weights (n, 16) or None,
#: their law values (name -> (n,)) or None, and the core's chunk
DesignItem = tuple[np.ndarray, "np.ndarray | None", "dict[str, np.ndarray] | None", int]


def evaluate_designs(item: DesignItem, cfg: Any) -> list[dict[str, Any]]:
    """A work item of :func:`evaluate_on_engine`: :func:`susp_ros.core.evaluate.evaluate` of its designs."""
    from ..core.evaluate import evaluate

    x, lw, law, chunk = item
    return [dict(r) for r in evaluate(x, cfg, lqr_log_weights=lw, law_values=law, chunk=chunk).to_dicts()]


def evaluate_on_engine(engine: Engine, x: np.ndarray, cfg: Any, *, lqr_log_weights: np.ndarray | None = None,
                       law_values: Mapping[str, np.ndarray] | None = None, chunk: int = 256,
                       per_worker: int = ITEMS_PER_WORKER) -> list[dict[str, Any]]:
    """The result dicts of ``evaluate(x, cfg, ...)``, its designs split over ``engine`` (``cfg`` shared)."""
    x = np.asarray(x, dtype=float)
    items: list[DesignItem] = []
    for s in split_rows(x.shape[0], engine.workers, per_worker):
        lw = None if lqr_log_weights is None else np.asarray(lqr_log_weights, dtype=float)[s]
        law = None if law_values is None else {
            k: np.broadcast_to(np.asarray(v, dtype=float), x.shape[:1])[s].copy() for k, v in law_values.items()}
        items.append((x[s], lw, law, int(chunk)))
    return [r for part in map_ordered(engine, evaluate_designs, items, cfg) for r in part]
