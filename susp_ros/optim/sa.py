"""Simulated annealing: a population-parallel classic annealer and scipy's dual annealing.

Two methods minimise the penalised objective Y = f + alpha sum max(0, g_i)
(the paper's eqs. 16-17) within the bounds:

``sa`` (default): M independent Metropolis chains, annealed together
    The evaluator is vectorised across designs and a batch can be spread over
    evaluator processes, so the M chains run in lock step: one proposal per
    chain per temperature step, the M proposals evaluated in ONE EvaluateFn
    call (``dual_annealing`` asks for one point at a time).  Why, with the
    measured costs, and how the defaults were chosen: ``docs/annealing.md``.

    The algorithm (in the unit cube u = (x - lower) / (upper - lower)):

    1. M start points drawn uniformly (one batch).
    2. K = (budget - M) // M temperature steps k = 0..K-1, with
       s = k / (K - 1):  T_k = T0 * t_ratio**s (geometric cooling) and a move
       scale sigma_k = step0 * (step_end / step0)**s that shrinks with the
       temperature.  Each chain proposes u' = u + sigma_k z, folded back
       into [0, 1] by reflection at the bounds, where z is N(0, 1) in each
       variable that moves: every variable moves with probability
       ``move_prob`` (0, the default, means 1/n_var; at least one always
       moves), as in Corana et al.'s one-variable-at-a-time annealer.  All M
       proposals form one batch.
    3. Metropolis acceptance per chain: accept if dE <= 0, else with
       probability exp(-dE / T_k).
    4. The result is the best candidate ever evaluated (any chain, any step).

    Energy: with ``log_energy = 1`` (default) the chains anneal
    E = ln(Y) (Y > 0 always holds for our objective: the RMS plus a
    non-negative penalty), so acceptance depends on the *ratio* of
    objectives.  The penalised objective spans many decades (about 0.03 to
    0.3 m/s^2 for feasible designs, hundreds or 1e9 for infeasible or failed
    ones), and a linear energy would make one temperature either freeze the
    feasible region or let chains wander through the penalty wall.  If a
    non-positive objective is seen the energy is clamped (ln(1e-300)).  With
    ``log_energy = 0`` the raw Y is used.

    T0 (``t0 = 0``, default: automatic) is set after the first proposals so
    that their median uphill step dE would be accepted with probability
    ``accept0`` (0.8), the usual initial-acceptance rule (Kirkpatrick 1984;
    Johnson et al. 1989).  Defaults: t_ratio 1e-6, step0 0.25, step_end 0.03
    (fractions of each variable's range), move_prob 1/n_var (chosen on the
    paper problem, whose optimum lies on the bounds of a very flat landscape;
    the comparison runs are in ``docs/annealing.md``).

``sa-scipy``: :func:`scipy.optimize.dual_annealing` with ``no_local_search=True``
    Kept for comparison, one EvaluateFn call of P = 1 per point (slow).  A
    "temperature step" of the progress report is one dual-annealing
    iteration (2 n_var points).  Seeded through its ``rng`` argument;
    ``maxfun`` = the budget, and the session stops it hard at the budget.

Both are deterministic: one ``numpy.random.Generator`` seeded with ``seed``
(``sa``), scipy's own seeded generator (``sa-scipy``).
"""
from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .ga import check_options
from .session import BudgetExhausted, Session, objective_of

__all__ = ["SA_DEFAULTS", "SA_SCIPY_DEFAULTS", "minimize_sa", "minimize_sa_scipy", "reflect"]

#: options of ``sa``; t0 = 0 means automatic
SA_DEFAULTS: dict[str, float] = {"t0": 0.0, "t_ratio": 1e-6, "step0": 0.25, "step_end": 0.03,
                                 "accept0": 0.8, "log_energy": 1.0, "move_prob": 0.0}
#: options of ``sa-scipy`` (scipy's defaults)
SA_SCIPY_DEFAULTS: dict[str, float] = {"initial_temp": 5230.0, "restart_temp_ratio": 2e-5, "visit": 2.62,
                                       "accept": -5.0}

_TINY = 1e-300


def reflect(u: np.ndarray) -> np.ndarray:
    """Fold values into [0, 1] by repeated reflection at 0 and 1."""
    u = np.abs(np.asarray(u, dtype=float)) % 2.0
    return np.where(u > 1.0, 2.0 - u, u)


def _check_sa(options: Mapping[str, Any] | None) -> dict[str, float]:
    from ..errors import ParameterError

    o = check_options(options, SA_DEFAULTS, "sa")
    if not 0.0 < o["t_ratio"] <= 1.0:
        raise ParameterError(f"option 't_ratio' of 'sa' must be within (0, 1], got {o['t_ratio']!r}")
    for k in ("step0", "step_end"):
        if not 0.0 < o[k] <= 1.0:
            raise ParameterError(f"option {k!r} of 'sa' must be within (0, 1] (a fraction of the range), got {o[k]!r}")
    if not 0.0 < o["accept0"] < 1.0:
        raise ParameterError(f"option 'accept0' of 'sa' must be within (0, 1), got {o['accept0']!r}")
    if not 0.0 <= o["move_prob"] <= 1.0:
        raise ParameterError(f"option 'move_prob' of 'sa' must be within [0, 1], got {o['move_prob']!r}")
    if o["log_energy"] not in (0.0, 1.0):
        raise ParameterError(f"option 'log_energy' of 'sa' must be 0 or 1, got {o['log_energy']!r}")
    return o


def minimize_sa(session: Session, *, seed: int, chains: int = 16,
                options: Mapping[str, Any] | None = None) -> None:
    """Run the population-parallel annealer (see the module docstring) until the budget is used.

    Parameters
    ----------
    session : Session
    seed : int
    chains : int, number M of Metropolis chains (one batch = M candidates)
    options : t0, t_ratio, step0, step_end, accept0, log_energy (:data:`SA_DEFAULTS`)
    """
    o = _check_sa(options)
    sp = session.space
    M, n = int(chains), sp.n_var
    rng = np.random.default_rng(int(seed))
    K = (session.remaining - M) // M
    use_log = o["log_energy"] == 1.0
    pm = o["move_prob"] if o["move_prob"] > 0 else 1.0 / n

    def energy(results: list[dict[str, Any]]) -> np.ndarray:
        y = np.array([objective_of(r) for r in results], dtype=float)
        return np.log(np.maximum(y, _TINY)) if use_log else y

    u = rng.random((M, n))
    E = energy(session.evaluate(sp.from_unit(u)))
    session.end_iteration()
    T0 = o["t0"] if o["t0"] > 0 else math.nan
    for k in range(K):
        s = k / (K - 1) if K > 1 else 1.0
        sigma = o["step0"] * (o["step_end"] / o["step0"]) ** s
        step = sigma * rng.standard_normal((M, n))
        if o["move_prob"] < 1.0:
            mask = rng.random((M, n)) < pm
            mask[np.arange(M), rng.integers(0, n, M)] = True     # at least one variable moves
            step = np.where(mask, step, 0.0)
        prop = reflect(u + step)
        draw = rng.random(M)
        Ep = energy(session.evaluate(sp.from_unit(prop)))
        dE = Ep - E
        if not T0 > 0:
            up = dE[np.isfinite(dE) & (dE > 0)]
            if up.size:
                T0 = float(np.median(up)) / math.log(1.0 / o["accept0"])
            else:   # every proposal improved: fall back to the spread of the energies
                spread = float(np.ptp(np.concatenate([E, Ep])))
                T0 = spread if spread > 0 else 1.0
        T = T0 * o["t_ratio"] ** s
        with np.errstate(over="ignore"):
            accept = (dE <= 0) | (draw < np.exp(-np.maximum(dE, 0.0) / T))
        u[accept] = prop[accept]
        E[accept] = Ep[accept]
        session.end_iteration()


class _Stop(Exception):
    pass


def _check_sa_scipy(options: Mapping[str, Any] | None) -> dict[str, float]:
    from ..errors import ParameterError

    o = check_options(options, SA_SCIPY_DEFAULTS, "sa-scipy")
    # scipy's documented ranges, checked here so that a bad value fails before the run starts
    ranges = {"initial_temp": (0.01, 5.0e4, "(0.01, 5e4]"), "restart_temp_ratio": (0.0, 1.0, "(0, 1)"),
              "visit": (1.0, 3.0, "(1, 3]"), "accept": (-1.0e4, -5.0, "(-1e4, -5]")}
    for k, (lo, hi, text) in ranges.items():
        v = o[k]
        ok = lo < v <= hi and not (k == "restart_temp_ratio" and v >= 1.0)
        if not ok:
            raise ParameterError(f"option {k!r} of 'sa-scipy' must be within {text}, got {v!r}")
    return o


def minimize_sa_scipy(session: Session, *, seed: int, options: Mapping[str, Any] | None = None) -> None:
    """Run :func:`scipy.optimize.dual_annealing` without local search, one point per EvaluateFn call."""
    from scipy.optimize import dual_annealing

    o = _check_sa_scipy(options)
    sp = session.space
    per_iter = 2 * sp.n_var
    lo, hi = sp.lower.copy(), sp.upper.copy()

    def f(x: np.ndarray) -> float:
        if session.remaining <= 0:
            raise _Stop
        try:
            r = session.evaluate(np.clip(np.asarray(x, dtype=float), lo, hi)[None, :])[0]
        except BudgetExhausted:
            raise _Stop from None
        if session.pending >= per_iter:
            session.end_iteration()
        return objective_of(r)

    with contextlib.suppress(_Stop):  # the budget is spent: the session stops dual_annealing hard
        dual_annealing(f, bounds=list(zip(lo.tolist(), hi.tolist(), strict=True)), maxiter=10**9,
                       maxfun=session.budget, no_local_search=True, rng=int(seed),
                       initial_temp=o["initial_temp"], restart_temp_ratio=o["restart_temp_ratio"],
                       visit=o["visit"], accept=o["accept"])
    session.end_iteration()
