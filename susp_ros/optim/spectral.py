"""Optimisation for ride comfort on ISO 8608 random roads, with the frequency-domain evaluator.

:class:`SpectralEvaluator` is an :data:`~susp_ros.optim.problem.EvaluateFn` on
:func:`susp_ros.core.spectral_comfort.spectral_metrics`: the objective is the
spectral ``seat_wrms`` (ISO 2631-1 Wk) on the road, penalised with the
paper's constraints that apply on random roads (g1..g10 with 3 sigma values,
g15, g17; see :mod:`susp_ros.core.spectral_comfort`).  Passive: the six design
variables; active: the design with the LQR of the configured weights, or with
``with_lqr`` also the LQR log10 weights of the search space (an LQR is
designed per candidate, which then dominates the cost).

:func:`optimize_spectral` runs it in this process (no ROS graph: one
evaluation is a fraction of a millisecond, so node round trips would
dominate).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core import lqr as lqr_mod
from ..core.metrics import FAILED_OBJECTIVE, Limits
from ..core.params import DESIGN_NAMES, Vehicle
from ..core.plan import EpisodePlan
from ..core.road import ISO8608Road
from ..core.spectral_comfort import Quadrature, spectral_metrics
from ..errors import ParameterError
from .problem import SearchSpace

__all__ = ["SpectralEvaluator", "optimize_spectral", "SPECTRAL_METHODS"]

#: methods that can use the spectral objective (NSGA-II needs time-domain max values)
SPECTRAL_METHODS: tuple[str, ...] = ("ga", "sa", "sa-scipy")


class SpectralEvaluator:
    """EvaluateFn: X (P, n_var) -> P spectral result dicts (``susp eval --method spectral`` keys).

    Parameters
    ----------
    mode : "passive" or "active"
    road : ISO8608Road (class, speed, band)
    vehicle : Vehicle
    space : SearchSpace (default: the six Table 2 variables; LQR weights only when active)
    lqr_log_weights : (16,) base LQR log10 weights (active); lqr_r : control weight
    limits : Limits;  quadrature : Quadrature
    """

    def __init__(self, mode: str, road: ISO8608Road, vehicle: Vehicle | None = None,
                 space: SearchSpace | None = None, lqr_log_weights: Any = None, lqr_r: float = 1.0,
                 limits: Limits = Limits(), quadrature: Quadrature = Quadrature()) -> None:
        if mode not in ("passive", "active"):
            raise ParameterError(f"mode must be passive or active, got {mode!r}")
        if not isinstance(road, ISO8608Road):
            raise ParameterError(f"the spectral objective needs an ISO 8608 road, got {type(road).__name__}")
        self.mode, self.road = mode, road
        self.vehicle = vehicle or Vehicle()
        self.space = space if space is not None else SearchSpace.default()
        if self.space.with_lqr and mode != "active":
            raise ParameterError("LQR weights can only be optimised in the active mode")
        self.base_w = np.asarray(lqr_mod.log_weights() if lqr_log_weights is None else lqr_log_weights, dtype=float)
        self.lqr_r, self.limits, self.quadrature = float(lqr_r), limits, quadrature
        self.meta: dict[str, Any] = {"objective": "spectral", "mode": mode, "road": {
            "type": "iso8608", "road_class": road.road_class, "speed": road.speed, "n_min": road.n_min,
            "n_max": road.n_max, "waviness": road.waviness}, "lqr_r": self.lqr_r}

    def __call__(self, X: np.ndarray) -> list[dict[str, Any]]:
        X = self.space.check(X)
        D, W = self.space.split_batch(X, self.base_w)
        # the frequency domain needs no discretisation: the plan's is built only when asked for
        plan = EpisodePlan.build(self.vehicle, D, mode=self.mode, law="lqr", lqr_log_weights=W, lqr_r=self.lqr_r,
                                 limits=self.limits)
        res = spectral_metrics(plan, self.road, quadrature=self.quadrature)
        out = res.to_dicts()
        nd = len(DESIGN_NAMES)
        for r, x, err in zip(out, X, plan.lqr_errors, strict=True):
            if err is not None:
                r.update(objective=FAILED_OBJECTIVE, feasible=False, error=err)
            if self.space.with_lqr:
                r["lqr_log_weights"] = {g: float(x[nd + k]) for k, g in enumerate(self.space.lqr_groups)}
        return out


def optimize_spectral(method: str, mode: str, seed: int, budget: int | None, road: ISO8608Road, *,
                      vehicle: Vehicle | None = None, with_lqr: bool = False, pop_size: int | None = None,
                      log: str | Path | None = None, resume: str | Path | None = None,
                      lqr_log_weights: Any = None, lqr_r: float = 1.0, progress: Any = None,
                      engine: Any = None) -> dict[str, Any]:
    """Optimise for the spectral comfort on ``road``; returns :meth:`OptResult.as_dict` (plus ``trial_log``).

    With an ``engine`` (:mod:`~susp_ros.optim.engine`), each population is split into work items
    evaluated on it (:class:`~susp_ros.optim.work_items.EngineEvaluateFn`): the same numbers."""
    from .runner import run
    from .trial_log import TrialLog

    if method not in SPECTRAL_METHODS:
        raise ParameterError(f"the spectral objective supports the methods {', '.join(SPECTRAL_METHODS)}, "
                             f"not {method!r} (NSGA-II ranks time-domain max values)")
    if with_lqr and mode != "active":
        raise ParameterError("--with-lqr optimises LQR weights: it needs --mode active")
    space = SearchSpace.default(with_lqr=with_lqr)
    ev = SpectralEvaluator(mode, road, vehicle, space, lqr_log_weights, lqr_r)
    tl = None
    log_path = resume or log
    if log_path:
        tl = TrialLog(log_path, resume=bool(resume), meta=ev.meta)
    if engine is not None:
        from .work_items import EngineEvaluateFn
        fn: Any = EngineEvaluateFn(ev, engine)
    else:
        fn = ev
    res = run(method, fn, space, seed=seed, budget=budget, log=tl, progress=progress,
              pop_size=None if method == "sa-scipy" else (pop_size or None))
    out = res.as_dict()
    out["objective_kind"] = "spectral"
    out["road"] = ev.meta["road"]
    out["trial_log"] = None if tl is None else str(Path(tl.path).resolve())
    return out
