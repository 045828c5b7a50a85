"""Monte Carlo robustness: the distribution of each output over factors drawn from their distributions, and the
probability that each constraint is violated (no ROS).

Samples are ``U ~ U(0, 1)^d`` from ``numpy.random.default_rng(seed)`` through the factors' quantile functions
(:meth:`~susp_ros.studies.space.FactorSpace.transform`): one seed, one sample.  Per output: mean, standard
deviation, min, max and the 5, 50 and 95 % quantiles over the samples that ran; per constraint ``g_i``:
``P(g_i > 0)`` with the exact (Clopper-Pearson) binomial interval, over the samples where it applies (a
spectral study does not apply g11..g14 and g16: they are NaN and reported as not applied).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ParameterError
from .space import FactorSpace

__all__ = ["mc_design", "mc_summary", "binomial_interval"]


def mc_design(space: FactorSpace, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(U, X)``: ``n`` seeded unit samples and the factors' numeric samples."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError(f"--samples for Monte Carlo is the number of episodes, >= 1; got {n!r}")
    U = np.random.default_rng(int(seed)).random((int(n), len(space)))
    return U, space.transform(U)


def binomial_interval(k: int, n: int, conf_level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) ``conf_level`` interval of a probability from ``k`` of ``n``."""
    from scipy import stats

    if n == 0:
        return float("nan"), float("nan")
    a = 1.0 - conf_level
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


def mc_summary(Y: np.ndarray, errors: list[str | None], outputs: tuple[str, ...], *,
               conf_level: float = 0.95) -> dict[str, Any]:
    """The distribution of every output and ``P(g_i > 0)`` of every ``g`` output."""
    Y = np.asarray(Y, dtype=float)
    ran = np.array([e is None for e in errors], dtype=bool)
    out: dict[str, Any] = {"samples": int(Y.shape[0]), "failed": int((~ran).sum()), "outputs": {},
                           "violation": {}, "conf_level": conf_level}
    for k, name in enumerate(outputs):
        y = Y[ran, k]
        y = y[np.isfinite(y)]
        is_g = name[:1] == "g" and name[1:].isdigit()
        if is_g:
            n = int(y.size)
            hits = int((y > 0).sum())
            lo, hi = binomial_interval(hits, n, conf_level)
            out["violation"][name] = {"applied": n > 0, "n": n, "violated": hits,
                                      "p": hits / n if n else float("nan"), "lo": lo, "hi": hi}
            continue
        if y.size == 0:
            out["outputs"][name] = {"n": 0}
            continue
        q5, q50, q95 = np.quantile(y, [0.05, 0.5, 0.95])
        out["outputs"][name] = {"n": int(y.size), "mean": float(y.mean()),
                                "std": float(y.std(ddof=1)) if y.size > 1 else 0.0,
                                "min": float(y.min()), "q05": float(q5), "median": float(q50), "q95": float(q95),
                                "max": float(y.max())}
    if not math.isfinite(conf_level) or not 0 < conf_level < 1:
        raise ParameterError(f"conf_level must be in (0, 1), got {conf_level!r}")
    return out
