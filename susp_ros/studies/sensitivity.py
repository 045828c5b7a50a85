"""Global sensitivity: Sobol first and total order indices with confidence intervals, Morris screening (SALib).

Both sample the unit cube with SALib (Saltelli's scheme with a scrambled Sobol sequence; Morris
trajectories) and map it through the factors' quantile functions
(:meth:`~susp_ros.studies.space.FactorSpace.transform`), so any distribution may be a factor's.  The model
(the car, :class:`~susp_ros.studies.evaluate.CarModel`, or an analytic one,
:mod:`~susp_ros.studies.functions`) runs through :func:`~susp_ros.studies.evaluate.run_samples` on an engine.
Seeded: one seed gives one sample and one set of bootstrap intervals.

Morris: a normal or lognormal factor's levels are taken at the centred quantiles ``(l + 1/2) / L`` (its
levels 0 and 1 would be infinite); a uniform factor's at ``l / (L - 1)``, SALib's.  ``mu_star`` is in the
output's unit per unit of the unit cube (SALib's unscaled elementary effects).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from .space import FactorSpace

__all__ = ["sobol_design", "sobol_indices", "morris_design", "morris_indices", "SobolDesign", "MorrisDesign",
           "problem"]


def problem(space: FactorSpace) -> dict[str, Any]:
    """SALib's problem of the unit cube of ``space``."""
    return {"num_vars": len(space), "names": list(space.names), "bounds": [[0.0, 1.0]] * len(space)}


@dataclass(frozen=True)
class SobolDesign:
    """Saltelli's samples: ``U`` in the unit cube, ``X`` the factors' numeric samples, N (d + 2) rows."""

    U: np.ndarray
    X: np.ndarray
    n: int


def sobol_design(space: FactorSpace, n: int, seed: int) -> SobolDesign:
    """``n`` base samples (a power of 2) of Saltelli's scheme, first and total order (N (d + 2) model runs)."""
    from SALib.sample import sobol

    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2 or n & (n - 1):
        raise ParameterError(f"--samples for Sobol indices is the base sample count N, a power of 2 >= 2 "
                             f"(N (d + 2) episodes); got {n!r}")
    U = sobol.sample(problem(space), int(n), calc_second_order=False, scramble=True, seed=int(seed))
    return SobolDesign(U=U, X=space.transform(U), n=int(n))


def sobol_indices(space: FactorSpace, Y: np.ndarray, outputs: tuple[str, ...], *, seed: int,
                  conf_level: float = 0.95, num_resamples: int = 100) -> dict[str, dict[str, list[float]]]:
    """Per output: ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (half widths of the ``conf_level`` bootstrap
    intervals), one per factor.  An output with a failed sample (NaN) or no variance gets NaN indices."""
    from SALib.analyze import sobol

    out: dict[str, dict[str, list[float]]] = {}
    for k, name in enumerate(outputs):
        y = np.asarray(Y[:, k], dtype=float)
        if not np.all(np.isfinite(y)) or np.var(y) == 0.0:
            nan = [float("nan")] * len(space)
            out[name] = {"S1": nan, "S1_conf": nan, "ST": nan, "ST_conf": nan}
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = sobol.analyze(problem(space), y, calc_second_order=False, num_resamples=num_resamples,
                              conf_level=conf_level, seed=int(seed))
        out[name] = {key: [float(v) for v in r[key]] for key in ("S1", "S1_conf", "ST", "ST_conf")}
    return out


@dataclass(frozen=True)
class MorrisDesign:
    """Morris trajectories: ``U`` (SALib's levels in the unit cube), ``X`` the numeric samples, ``levels``."""

    U: np.ndarray
    X: np.ndarray
    n: int
    levels: int


def morris_design(space: FactorSpace, n: int, seed: int, levels: int = 4) -> MorrisDesign:
    """``n`` trajectories of ``levels`` levels (n (d + 1) model runs)."""
    from SALib.sample import morris

    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ParameterError(f"--samples for Morris is the number of trajectories, >= 2; got {n!r}")
    if levels < 2 or levels % 2:
        raise ParameterError(f"Morris levels must be an even number >= 2, got {levels!r}")
    U = morris.sample(problem(space), int(n), num_levels=levels, seed=int(seed))
    V = U.copy()
    for j, f in enumerate(space.factors):
        if f.dist in ("normal", "lognormal"):
            V[:, j] = (U[:, j] * (levels - 1) + 0.5) / levels
    return MorrisDesign(U=U, X=space.transform(V), n=int(n), levels=levels)


def morris_indices(space: FactorSpace, design: MorrisDesign, Y: np.ndarray, outputs: tuple[str, ...], *,
                   seed: int, conf_level: float = 0.95,
                   num_resamples: int = 100) -> dict[str, dict[str, list[float]]]:
    """Per output: ``mu``, ``mu_star``, ``mu_star_conf``, ``sigma`` per factor (NaN with a failed sample)."""
    from SALib.analyze import morris

    out: dict[str, dict[str, list[float]]] = {}
    for k, name in enumerate(outputs):
        y = np.asarray(Y[:, k], dtype=float)
        if not np.all(np.isfinite(y)):
            nan = [float("nan")] * len(space)
            out[name] = {"mu": nan, "mu_star": nan, "mu_star_conf": nan, "sigma": nan}
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = morris.analyze(problem(space), design.U, y, num_resamples=num_resamples, conf_level=conf_level,
                               num_levels=design.levels, seed=int(seed))
        out[name] = {key: [float(v) for v in r[key]] for key in ("mu", "mu_star", "mu_star_conf", "sigma")}
    return out

