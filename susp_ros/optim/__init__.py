"""Pure-Python optimisation layer of susp_ros (no ROS imports): GA, SA, NSGA-II and the trial log.

The ROS ``optimizer`` node and ``susp optimize`` wrap :func:`run`, supplying
their own :data:`EvaluateFn` for the graph and evaluator-node back-ends;
:func:`batch_evaluate_fn` is the in-process ``batch`` back-end on the core.

Modules: :mod:`.problem` (search space, evaluation interface),
:mod:`.ga`, :mod:`.sa`, :mod:`.nsga2` (algorithms), :mod:`.session`
(budget, replay, retries, progress), :mod:`.trial_log`, :mod:`.runner`,
:mod:`.errors`.
"""
from __future__ import annotations

from ..errors import EvaluationError, TrialLogError
from .nsga2 import OBJECTIVE_NAMES, ParetoSet, non_dominated
from .problem import LQR_BOUNDS, LQR_GROUPS, BatchEvaluator, EvaluateFn, SearchSpace, batch_evaluate_fn
from .runner import DEFAULT_BUDGET, DEFAULT_POP_SIZE, METHODS, QUICK_BUDGET, OptResult, default_options, min_budget, run
from .session import ProgressInfo
from .trial_log import TRIAL_LOG_FORMAT, TRIAL_LOG_VERSION, Trial, TrialLog, read_trial_log

__all__ = [
    "run", "OptResult", "ProgressInfo", "METHODS", "DEFAULT_BUDGET", "QUICK_BUDGET", "DEFAULT_POP_SIZE",
    "default_options", "min_budget",
    "SearchSpace", "EvaluateFn", "BatchEvaluator", "batch_evaluate_fn", "LQR_GROUPS", "LQR_BOUNDS",
    "TrialLog", "Trial", "read_trial_log", "TRIAL_LOG_FORMAT", "TRIAL_LOG_VERSION",
    "ParetoSet", "OBJECTIVE_NAMES", "non_dominated",
    "EvaluationError", "TrialLogError",
]
