"""Analytic models with known sensitivity indices: the oracles of the sweep machinery (no ROS).

They are models as :class:`~susp_ros.studies.evaluate.CarModel` is (numeric samples -> outputs, errors), so
a test runs them through the same sampling, engine, checkpoint and analysis as the car.

* :class:`Ishigami`: ``y = sin x1 + a sin^2 x2 + b x3^4 sin x1``, ``x_i ~ U(-pi, pi)`` (Ishigami and Homma
  1990; the indices as in Saltelli et al. 2010, Sobol' and Levitan 1999): with ``D = a^2/8 + b pi^4/5 +
  b^2 pi^8/18 + 1/2``, ``D1 = 1/2 (1 + b pi^4/5)^2``, ``D2 = a^2/8``, ``D13 = 8 b^2 pi^8/225``:
  ``S1 = (D1, D2, 0)/D`` and ``ST = (D1 + D13, D2, D13)/D``.
* :class:`Linear`: ``y = c0 + sum c_i x_i`` with independent inputs of variances ``v_i``:
  ``S1_i = ST_i = c_i^2 v_i / sum_j c_j^2 v_j``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .space import Factor, FactorSpace

__all__ = ["Ishigami", "Linear"]


@dataclass(frozen=True)
class Ishigami:
    """The Ishigami function of three inputs ``x1, x2, x3 ~ U(-pi, pi)``."""

    a: float = 7.0
    b: float = 0.1
    outputs: tuple[str, ...] = ("y",)

    def space(self) -> FactorSpace:
        return FactorSpace(tuple(Factor(f"x{i}", "uniform", (-math.pi, math.pi), table=False) for i in (1, 2, 3)))

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, list[str | None]]:
        X = np.asarray(X, dtype=float)
        y = np.sin(X[:, 0]) + self.a * np.sin(X[:, 1]) ** 2 + self.b * X[:, 2] ** 4 * np.sin(X[:, 0])
        return y[:, None], [None] * X.shape[0]

    def indices(self) -> tuple[np.ndarray, np.ndarray]:
        """The exact (S1, ST)."""
        a, b, pi = self.a, self.b, math.pi
        d = a ** 2 / 8 + b * pi ** 4 / 5 + b ** 2 * pi ** 8 / 18 + 0.5
        d1 = 0.5 * (1 + b * pi ** 4 / 5) ** 2
        d2 = a ** 2 / 8
        d13 = 8 * b ** 2 * pi ** 8 / 225
        return np.array([d1, d2, 0.0]) / d, np.array([d1 + d13, d2, d13]) / d


@dataclass(frozen=True)
class Linear:
    """``y = c0 + sum c_i x_i`` over the factors of ``factors`` (independent)."""

    coefficients: tuple[float, ...]
    c0: float = 0.0
    outputs: tuple[str, ...] = ("y",)

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, list[str | None]]:
        X = np.asarray(X, dtype=float)
        return (self.c0 + X @ np.asarray(self.coefficients))[:, None], [None] * X.shape[0]

    def indices(self, variances: np.ndarray) -> np.ndarray:
        """``S1 = ST`` for inputs of these variances."""
        w = np.asarray(self.coefficients) ** 2 * np.asarray(variances, dtype=float)
        return w / w.sum()
