"""The search space and the evaluation interface shared by every optimiser.

A :class:`SearchSpace` is the ordered list of optimised variables with their
bounds: always the paper's six design variables (Table 2, SI units), and,
with ``with_lqr=True``, the log10 LQR state weights of the groups in
:data:`LQR_GROUPS` appended as ``lqr.<group>`` (dimensionless, log10 of the
diagonal entries of Q; see :mod:`susp_ros.core.lqr`), or, with
``controller=<law>``, that law's parameters appended as ``ctrl.<name>``
(bounds :data:`susp_ros.core.control.OPT_BOUNDS`, N s/m or -).

An :data:`EvaluateFn` takes a population ``X`` of shape (P, n_var) in the
space's order and returns P result dicts with (at least) the keys
``objective`` (the penalised objective Y = f + alpha sum max(0, g_i) of the
paper's eqs. 16-17), ``feasible``, ``g`` (17 values), ``seat_wrms``,
``tyre_defl_max`` (4) and ``travel_max`` (4); the core's evaluator returns
all the ``susp eval --json`` keys.  :func:`batch_evaluate_fn` builds one on
the in-process core evaluator; the ROS optimiser node supplies its own for the
graph and evaluator-node back-ends.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.control import LAW_PARAMS, OPT_BOUNDS
from ..core.lqr import WEIGHT_GROUPS, log_weights
from ..core.params import DESIGN_BOUNDS, DESIGN_NAMES
from ..core.rules import LOG_WEIGHT_RULE
from ..errors import DesignError, ParameterError

__all__ = [
    "EvaluateFn",
    "SearchSpace",
    "BatchEvaluator",
    "batch_evaluate_fn",
    "LQR_GROUPS",
    "LQR_BOUNDS",
    "LQR_PREFIX",
    "LQR_LOG_RANGE",
    "REQUIRED_RESULT_KEYS",
    "CTRL_PREFIX",
]

#: Name prefix of control-law parameters in a space.
CTRL_PREFIX = "ctrl."
_LAW_PARAM = {p.name: p for ps in LAW_PARAMS.values() for p in ps}

#: A population evaluator: X (P, n_var) -> P result dicts (see the module docstring).
EvaluateFn = Callable[[np.ndarray], list[dict[str, Any]]]

#: Keys every result dict must hold for every method.
REQUIRED_RESULT_KEYS: tuple[str, ...] = ("objective", "feasible")

#: LQR weight groups optimised with ``with_lqr=True`` (the others keep the episode's values).
LQR_GROUPS: tuple[str, ...] = ("seat_disp", "seat_vel", "body_vel", "roll", "roll_rate", "pitch", "pitch_rate")
#: Default bounds of each optimised log10 LQR weight.
LQR_BOUNDS: tuple[float, float] = (6.0, 13.0)
#: Name prefix of LQR variables in a space.
LQR_PREFIX = "lqr."
#: Range of a log10 LQR weight accepted by the core (:data:`susp_ros.core.rules.LOG_WEIGHT_RULE`).
LQR_LOG_RANGE: tuple[float, float] = (float(LOG_WEIGHT_RULE.lo), float(LOG_WEIGHT_RULE.hi))  # type: ignore[arg-type]


@dataclass(frozen=True)
class SearchSpace:
    """Ordered optimisation variables with box bounds.

    Parameters
    ----------
    names : sequence of str
        Exactly :data:`~susp_ros.core.params.DESIGN_NAMES` in order, optionally
        followed by LQR weights named ``lqr.<group>`` (group from
        :data:`~susp_ros.core.lqr.WEIGHT_GROUPS`, each at most once).
    lower, upper : array-like (n_var,)
        Bounds in SI units (N/m, N s/m) for the design variables, log10 for
        the LQR weights.  Must be finite with ``lower < upper``; design
        bounds must be positive, LQR bounds within :data:`LQR_LOG_RANGE`.

    Raises
    ------
    DesignError
        A design variable's bounds are non-finite, inverted or not positive,
        or the names are not the six design variables in order.
    ParameterError
        An LQR weight's bounds are non-finite, inverted or outside [-6, 16],
        or its group is unknown or repeated.
    """

    names: tuple[str, ...]
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.names)
        object.__setattr__(self, "names", names)
        self._check_names(names)
        lo = self._vector("lower", self.lower, len(names))
        hi = self._vector("upper", self.upper, len(names))
        for j, n in enumerate(names):
            self._check_bounds(j, n, lo[j], hi[j])
        lo.setflags(write=False)
        hi.setflags(write=False)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @staticmethod
    def _check_names(names: tuple[str, ...]) -> None:
        if names[:len(DESIGN_NAMES)] != DESIGN_NAMES:
            raise DesignError(
                f"a search space starts with the six design variables {DESIGN_NAMES} in this order, got {names}")
        extra = names[len(DESIGN_NAMES):]
        groups = [n[len(LQR_PREFIX):] for n in extra if n.startswith(LQR_PREFIX)]
        ctrl = [n[len(CTRL_PREFIX):] for n in extra if n.startswith(CTRL_PREFIX)]
        for n in extra:
            ok = (n.startswith(LQR_PREFIX) and n[len(LQR_PREFIX):] in WEIGHT_GROUPS) or \
                 (n.startswith(CTRL_PREFIX) and n[len(CTRL_PREFIX):] in _LAW_PARAM)
            if not ok:
                raise ParameterError(
                    f"unknown search variable {n!r}; after the design variables only "
                    f"{', '.join(LQR_PREFIX + g for g in WEIGHT_GROUPS)} or "
                    f"{', '.join(CTRL_PREFIX + c for c in _LAW_PARAM)} are allowed")
        if len(set(groups)) != len(groups):
            raise ParameterError(f"search variables repeat an LQR group: {names}")
        if len(set(ctrl)) != len(ctrl):
            raise ParameterError(f"search variables repeat a controller parameter: {names}")
        if groups and ctrl:
            raise ParameterError("a search space optimises either LQR weights or a law's parameters, not both")

    @staticmethod
    def _check_bounds(j: int, n: str, a: float, b: float) -> None:
        """Bounds [a, b] of variable ``n``, the ``j``-th of the space."""
        err = DesignError if j < len(DESIGN_NAMES) else ParameterError
        if not (math.isfinite(a) and math.isfinite(b)):
            raise err(f"bounds of {n!r} must be finite, got [{a!r}, {b!r}]")
        if not a < b:
            raise err(f"bounds of {n!r} are inverted or empty: lower {a:g} must be < upper {b:g}")
        if j < len(DESIGN_NAMES):
            if a <= 0:
                raise err(f"bounds of {n!r} must be positive (a physical stiffness or damping), "
                          f"got lower {a:g}")
        elif n.startswith(CTRL_PREFIX):
            lp = _LAW_PARAM[n[len(CTRL_PREFIX):]]
            if a < lp.lo or b > lp.hi:
                raise err(f"bounds of {n!r} must lie within [{lp.lo:g}, {lp.hi:g}] {lp.unit}, got [{a:g}, {b:g}]")
        elif a < LQR_LOG_RANGE[0] or b > LQR_LOG_RANGE[1]:
            raise err(f"bounds of {n!r} must lie within the log10 weight range "
                      f"[{LQR_LOG_RANGE[0]:g}, {LQR_LOG_RANGE[1]:g}], got [{a:g}, {b:g}]")

    @staticmethod
    def _vector(what: str, v: Any, n: int) -> np.ndarray:
        try:
            a = np.array(v, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise DesignError(f"{what} bounds must be {n} numbers, got {v!r}") from None
        if a.size != n:
            raise DesignError(f"{what} bounds must have {n} entries (one per variable), got {a.size}")
        return a

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def default(cls, *, with_lqr: bool = False, lqr_groups: Sequence[str] = LQR_GROUPS,
                lqr_bounds: tuple[float, float] | Mapping[str, tuple[float, float]] = LQR_BOUNDS,
                design_bounds: Mapping[str, tuple[float, float]] | None = None,
                controller: str | None = None) -> SearchSpace:
        """The paper's space: Table 2 bounds, optionally followed by LQR log10 weights.

        Parameters
        ----------
        with_lqr : bool
            Append ``lqr.<group>`` for each group in ``lqr_groups``.
        lqr_groups : sequence of str
            Groups of :data:`~susp_ros.core.lqr.WEIGHT_GROUPS` to optimise.
        lqr_bounds : (lo, hi) or mapping group -> (lo, hi)
            log10 bounds, default [6, 13] for every group.
        design_bounds : mapping name -> (lo, hi), optional
            Overrides of the Table 2 bounds for some design variables.
        controller : str, optional
            A law of :data:`~susp_ros.core.control.LAWS` other than lqr: append its
            parameters as ``ctrl.<name>`` with :data:`~susp_ros.core.control.OPT_BOUNDS`.
        """
        if controller is not None and controller != "lqr":
            if with_lqr:
                raise ParameterError("LQR weights are optimised only with the lqr law")
            if controller not in OPT_BOUNDS:
                raise ParameterError(f"unknown controller law {controller!r}; valid: lqr, {', '.join(OPT_BOUNDS)}")
        db = dict(DESIGN_BOUNDS)
        for k, v in (design_bounds or {}).items():
            if k not in db:
                raise DesignError(f"unknown design variable {k!r}; valid: {', '.join(DESIGN_NAMES)}")
            db[k] = v
        names = list(DESIGN_NAMES)
        bounds = [tuple(db[n]) for n in DESIGN_NAMES]
        if with_lqr:
            for g in lqr_groups:
                b = lqr_bounds[g] if isinstance(lqr_bounds, Mapping) else lqr_bounds
                names.append(LQR_PREFIX + str(g))
                bounds.append(tuple(b))
        if controller is not None and controller != "lqr":
            for k, b in OPT_BOUNDS[controller].items():
                names.append(CTRL_PREFIX + k)
                bounds.append(tuple(b))
        try:
            lo = [float(b[0]) for b in bounds]
            hi = [float(b[1]) for b in bounds]
        except (TypeError, ValueError, IndexError):
            raise DesignError(f"bounds must be (lower, upper) pairs of numbers, got {bounds!r}") from None
        return cls(tuple(names), np.array(lo), np.array(hi))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SearchSpace:
        """Inverse of :meth:`to_dict` (``{"names": [...], "lower": [...], "upper": [...]}``)."""
        try:
            return cls(tuple(d["names"]), np.asarray(d["lower"], dtype=float), np.asarray(d["upper"], dtype=float))
        except KeyError as exc:
            raise DesignError(f"a search space mapping needs 'names', 'lower' and 'upper', missing {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (names, lower, upper)."""
        return {"names": list(self.names), "lower": [float(v) for v in self.lower],
                "upper": [float(v) for v in self.upper]}

    # -- properties ---------------------------------------------------------------------------
    @property
    def n_var(self) -> int:
        """Number of optimised variables."""
        return len(self.names)

    @property
    def with_lqr(self) -> bool:
        """True if LQR weights are optimised."""
        return bool(self.lqr_groups)

    @property
    def lqr_groups(self) -> tuple[str, ...]:
        """LQR weight groups in the space, in order."""
        return tuple(n[len(LQR_PREFIX):] for n in self.names[len(DESIGN_NAMES):] if n.startswith(LQR_PREFIX))

    @property
    def law_names(self) -> tuple[str, ...]:
        """Control-law parameters in the space (``ctrl.<name>`` without the prefix), in order."""
        return tuple(n[len(CTRL_PREFIX):] for n in self.names if n.startswith(CTRL_PREFIX))

    def law_values(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Name -> (P,) values of the control-law parameters of a population."""
        X = np.asarray(X, dtype=float).reshape(-1, self.n_var)
        return {k: X[:, self.names.index(CTRL_PREFIX + k)].copy() for k in self.law_names}

    @property
    def span(self) -> np.ndarray:
        """upper - lower."""
        return self.upper - self.lower

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SearchSpace):
            return NotImplemented
        return (self.names == other.names and np.array_equal(self.lower, other.lower)
                and np.array_equal(self.upper, other.upper))

    def __hash__(self) -> int:
        return hash((self.names, self.lower.tobytes(), self.upper.tobytes()))

    def __repr__(self) -> str:
        b = ", ".join(f"{n}=[{a:g}, {c:g}]" for n, a, c in zip(self.names, self.lower, self.upper, strict=True))
        return f"SearchSpace({b})"

    # -- vectors ------------------------------------------------------------------------------
    def check(self, X: np.ndarray) -> np.ndarray:
        """Return ``X`` as a float array (P, n_var); raise :class:`DesignError` if malformed or out of bounds."""
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.n_var:
            raise DesignError(f"candidates must have shape (P, {self.n_var}) ordered {self.names}, got {X.shape}")
        bad = ~np.isfinite(X) | (X < self.lower) | (X > self.upper)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise DesignError(f"candidate {i}: {self.names[j]} = {X[i, j]!r} is outside the bounds "
                              f"[{self.lower[j]:g}, {self.upper[j]:g}]")
        return X

    def to_unit(self, X: np.ndarray) -> np.ndarray:
        """Map to the unit cube: (X - lower) / span."""
        return (np.asarray(X, dtype=float) - self.lower) / self.span

    def from_unit(self, U: np.ndarray) -> np.ndarray:
        """Map from the unit cube, clipped into the bounds."""
        return np.clip(self.lower + np.asarray(U, dtype=float) * self.span, self.lower, self.upper)

    def split(self, x: np.ndarray, base_log_weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Split one vector into (design (6,), LQR log10 weights (16,)).

        The LQR vector starts from ``base_log_weights`` (default: the core's
        :data:`~susp_ros.core.lqr.DEFAULT_LOG_WEIGHTS` expanded) and has the
        optimised groups replaced.
        """
        d, w = self.split_batch(np.asarray(x, dtype=float).reshape(1, -1), base_log_weights)
        return d[0], w[0]

    def split_batch(self, X: np.ndarray,
                    base_log_weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Split a population (P, n_var) into designs (P, 6) and LQR log10 weights (P, 16)."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.n_var:
            raise DesignError(f"candidates must have shape (P, {self.n_var}) ordered {self.names}, got {X.shape}")
        nd = len(DESIGN_NAMES)
        base = log_weights() if base_log_weights is None else np.asarray(base_log_weights, dtype=float)
        if base.shape != (16,):
            raise ParameterError(f"base LQR log weights must have 16 entries, got shape {base.shape}")
        W = np.tile(base, (X.shape[0], 1))
        for g in self.lqr_groups:
            W[:, list(WEIGHT_GROUPS[g])] = X[:, self.names.index(LQR_PREFIX + g), None]
        return X[:, :nd].copy(), W

    def as_mapping(self, x: np.ndarray) -> dict[str, float]:
        """Name -> value of one vector."""
        x = np.asarray(x, dtype=float).reshape(-1)
        return {n: float(v) for n, v in zip(self.names, x, strict=True)}


class BatchEvaluator:
    """An :data:`EvaluateFn` on the in-process core evaluator (the ``batch`` back-end run locally).

    Call it with X (P, n_var); it returns ``BatchResult.to_dicts()`` of the
    core, plus ``lqr_log_weights`` (group -> log10 value) when the space
    optimises LQR weights.

    Attributes
    ----------
    mode : str
    cfg : EpisodeConfig
    space : SearchSpace
    meta : dict
        JSON-ready description of the episode (for a trial log header).
    """

    def __init__(self, mode: str, cfg: Any = None, space: SearchSpace | None = None) -> None:
        from ..core.evaluate import MODES, EpisodeConfig

        if mode not in MODES:
            raise ParameterError(f"mode must be one of {MODES}, got {mode!r}")
        self.space = space if space is not None else SearchSpace.default()
        if self.space.with_lqr and mode != "active":
            raise ParameterError("LQR weights can only be optimised in the active mode")
        base = cfg if cfg is not None else EpisodeConfig()
        if self.space.law_names and (mode != "active" or base.controller == "lqr"):
            raise ParameterError("control-law parameters are optimised only in the active mode with a law "
                                 "other than lqr (EpisodeConfig.controller)")
        self.cfg = base.replace(mode=mode) if base.mode != mode else base
        self.mode = mode
        c = self.cfg
        self.meta: dict[str, Any] = {
            "mode": mode, "duration": float(c.duration), "fs": float(c.fs),
            "controller_rate": float(c.controller_rate),
            "force_limit": None if c.force_limit is None else float(c.force_limit),
            "lqr_r": float(c.lqr_r), "road": type(c.road).__name__,
            "controller": c.controller if mode == "active" else None,
        }

    def __call__(self, X: np.ndarray) -> list[dict[str, Any]]:
        from ..core.evaluate import evaluate

        X = self.space.check(X)
        if self.space.with_lqr:
            D, W = self.space.split_batch(X, np.asarray(self.cfg.lqr_log_weights, dtype=float))
            nd = len(DESIGN_NAMES)
            # a trial's record: the design's result and the LQR weights it was evaluated with
            return [{**r, "lqr_log_weights": {g: float(x[nd + k]) for k, g in enumerate(self.space.lqr_groups)}}
                    for r, x in zip(evaluate(D, self.cfg, lqr_log_weights=W).to_dicts(), X, strict=True)]
        if self.space.law_names:
            res = evaluate(X[:, :len(DESIGN_NAMES)], self.cfg, law_values=self.space.law_values(X))
        else:
            res = evaluate(X, self.cfg)
        return [dict(r) for r in res.to_dicts()]  # EvaluateFn's plain dicts (DesignResult is a TypedDict)


def batch_evaluate_fn(mode: str = "passive", cfg: Any = None, space: SearchSpace | None = None) -> BatchEvaluator:
    """Build an :data:`EvaluateFn` on the core's vectorised evaluator.

    Parameters
    ----------
    mode : "passive" or "active"
        Overrides ``cfg.mode``.
    cfg : EpisodeConfig, optional
        Episode (vehicle, road, duration, rates, limits); default the paper's.
    space : SearchSpace, optional
        Default :meth:`SearchSpace.default`; with LQR weights only in the active mode.

    Raises
    ------
    ParameterError
        Unknown mode, or LQR weights in the passive mode.
    """
    return BatchEvaluator(mode, cfg, space)
