"""Fast batch evaluator: a whole population of designs on one road, every metric.

``evaluate(designs, config)`` builds the model of every design, designs the
LQR of each (active mode), simulates the episode, and accumulates the metrics
with :class:`~susp_ros.core.metrics.EpisodeAccumulator`, returning one
:class:`BatchResult`.  A failed candidate (LQR impossible, diverging response)
gets a large finite objective and ``feasible = False``; it never stops the
population.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypedDict, cast

import numpy as np

from ..errors import ParameterError, SuspError
from .control import LawDescription
from .metrics import (
    CORNER_KEYS,
    DIVERGED,
    FAILED_OBJECTIVE,
    METRIC_KEYS,
    NEEDED_OUTPUTS,
    EpisodeAccumulator,
    Limits,
)
from .model import outputs
from .nonlinear import corrected_outputs, nonlinear_metrics, nonlinear_response
from .params import DESIGN_BOUNDS, DESIGN_NAMES, Design, design_matrix, design_reasons, out_of_bounds
from .plan import MODES, WHEELS, EpisodeConfig, EpisodePlan
from .road import sample_road
from .simulate import HAVE_FUSED, fused_modal_metrics, modal_response, stepper_response

__all__ = ["MODES", "METHODS", "EpisodeConfig", "EpisodePlan", "BatchResult", "evaluate_plan", "DesignResult",
           "evaluate", "evaluate_one", "result_to_json", "RESULT_KEYS", "CONTACT_RESULT_KEYS", "EPISODE_KEYS",
           "validity_lines", "EpisodeWatch", "may_be_invalid", "travel_beyond_stops"]

RESULT_KEYS: tuple[str, ...] = METRIC_KEYS + CORNER_KEYS + ("g", "objective", "feasible")
#: the per-wheel contact keys of a simulated episode's result (:class:`~susp_ros.core.nonlinear.Contact`)
CONTACT_RESULT_KEYS: tuple[str, ...] = ("time_airborne", "liftoffs", "gap_max", "first_liftoff_t")
#: the keys a simulated or recorded episode's result has beyond :data:`RESULT_KEYS` (not a spectral one's)
EPISODE_KEYS: tuple[str, ...] = (*CONTACT_RESULT_KEYS, "travel_beyond_stops", "validity")


class _DesignResultKeys(TypedDict):
    """The keys every :class:`DesignResult` has."""

    seat_wrms: float
    body_wrms: float
    seat_acc_max: float
    body_acc_max: float
    seat_disp_max: float
    body_disp_max: float
    pitch_max_rad: float
    pitch_max_deg: float
    pitch_acc_max: float
    roll_max_rad: float
    roll_max_deg: float
    roll_acc_max: float
    seat_jerk_max: float
    body_jerk_max: float
    natural_freq_hz: float
    front_ride_freq_hz: float
    rear_ride_freq_hz: float
    seat_mtvv: float
    seat_vdv: float
    seat_crest_factor: float
    body_mtvv: float
    body_vdv: float
    travel_max: list[float]
    wheel_disp_max: list[float]
    tyre_defl_max: list[float]
    tyre_load_ratio_max: list[float]
    actuator_force_max: list[float]
    actuator_force_rms: list[float]
    actuator_power_mean: list[float]
    actuator_power_max: list[float]
    g: list[float]
    objective: float
    feasible: bool
    #: design variable name -> value (:data:`~susp_ros.core.params.DESIGN_NAMES`)
    design: dict[str, float]
    #: names of the design variables outside the paper's Table 2 bounds
    out_of_bounds: list[str]
    mode: str
    #: why the design failed (None when it did not)
    error: str | None


class DesignResult(_DesignResultKeys, total=False):
    """Every metric of one design on one episode: the ``susp eval --json`` keys (a plain dict at run time).

    Units as in :mod:`~susp_ros.core.metrics`; the per-corner lists in corner
    order FL, RL, FR, RR.  The keys are :data:`RESULT_KEYS`, ``design``,
    ``out_of_bounds``, ``mode``, ``error``, in an active episode whose law is
    known, ``controller`` (a test keeps them equal), and from a simulated or recorded episode
    (:func:`metrics_from_states`) the keys of :data:`EPISODE_KEYS`.  (``total=False`` rather than
    ``NotRequired``: Python 3.11 does not see ``NotRequired`` in a postponed annotation.)
    """

    #: the control law of an active episode (absent when passive or unknown)
    controller: LawDescription
    #: per wheel (FL, RL, FR, RR): time in the air (s), lift-offs, largest gap (m), first lift-off (s, None:
    #: never); with ``vehicle.tyre_liftoff`` off they say when the linear tyre pulled the wheel down
    time_airborne: list[float]
    liftoffs: list[float]
    gap_max: list[float]
    first_liftoff_t: list[float | None]
    #: per wheel the largest travel beyond its bump or rebound stop clearance (m; 0: within both)
    travel_beyond_stops: list[float]
    #: one line per way the model was not true to the car (empty: valid), each naming the option that models it
    validity: list[str]


@dataclass
class BatchResult:
    """Metrics of P designs: ``metrics[key]`` arrays with leading axis P."""

    designs: np.ndarray
    mode: str
    metrics: dict[str, np.ndarray]
    errors: list[str | None]
    #: per design {"name": law, "params": {...}} of an active episode, else None
    controllers: list[LawDescription | None] | None = None

    def __len__(self) -> int:
        return int(self.designs.shape[0])

    def one(self, p: int) -> DesignResult:
        """Plain JSON-ready dict of design p (the ``susp eval --json`` keys)."""
        m = self.metrics
        out: dict[str, Any] = {}
        for k in METRIC_KEYS:
            out[k] = float(m[k][p])
        for k in CORNER_KEYS:
            out[k] = [float(v) for v in m[k][p]]
        out["g"] = [float(v) for v in m["g"][p]]
        out["objective"] = float(m["objective"][p])
        out["feasible"] = bool(m["feasible"][p])
        if "validity" in m:
            for k in CONTACT_RESULT_KEYS:
                out[k] = [None if np.isnan(v) else float(v) for v in m[k][p]]
            out["travel_beyond_stops"] = [float(v) for v in m["travel_beyond_stops"][p]]
            out["validity"] = list(m["validity"][p])
        out["design"] = {n: float(self.designs[p, j]) for j, n in enumerate(DESIGN_NAMES)}
        out["out_of_bounds"] = out_of_bounds(self.designs[p])[0]
        out["mode"] = self.mode
        if self.controllers is not None and self.controllers[p] is not None:
            out["controller"] = self.controllers[p]
        out["error"] = self.errors[p]
        return cast(DesignResult, out)

    def to_dicts(self) -> list[DesignResult]:
        return [self.one(p) for p in range(len(self))]


def _road_samples(cfg: EpisodeConfig) -> np.ndarray:
    _, q, _ = sample_road(cfg.the_road, cfg.duration, cfg.fs)
    return q


METHODS = ("auto", "modal", "modal-numpy", "stepper")


def evaluate(designs: Design | Sequence[Design] | np.ndarray, cfg: EpisodeConfig | None = None, *,
             lqr_log_weights: np.ndarray | None = None, law_values: Mapping[str, Any] | None = None,
             chunk: int = 256, method: str = "auto", parallel: bool = True) -> BatchResult:
    """Evaluate a population of designs on one episode configuration.

    Parameters
    ----------
    designs : Design, sequence of Design, or array (P, 6)
    cfg : EpisodeConfig (default: the paper's passive episode)
    lqr_log_weights : optional (P, 16) per-design LQR log10 weights (active, law lqr)
    law_values : optional name -> (P,) per-design parameters of ``cfg.controller`` (they override
        ``cfg.controller_params``); a semi-active law replaces the designs' ``cf``, ``cr`` by ``c_min``
        (:meth:`~susp_ros.core.control.ControlLaw.plant_designs`) and the result reports the replaced design
    chunk : designs simulated together (memory ~ chunk * 40 outputs * 2000 samples on the numpy path)
    method : "auto" (modal where exact, stepper otherwise), "modal", "modal-numpy" or "stepper".
        "modal" uses the fused compiled kernel (:func:`~susp_ros.core.simulate.fused_modal_metrics`)
        when numba is installed, else the numpy path; "modal-numpy" always takes the numpy path
        (:func:`~susp_ros.core.simulate.modal_response` feeding the accumulator), the reference.
        With an element of the car on (``cfg.options``) every method but the modal ones (which refuse it)
        runs the nonlinear car's compiled stepper (:mod:`~susp_ros.core.nonlinear`); so does ``semi_skyhook``
        under "auto" ("stepper": the numpy reference stepper, agreeing to ~1e-11 relative).

    parallel : the fused kernel runs the designs of a chunk on all numba threads
        (``NUMBA_NUM_THREADS``); results do not depend on it

    Each chunk of designs is one :class:`~susp_ros.core.plan.EpisodePlan` (model, discretisation,
    gain or law, hold, limit), which :func:`evaluate_plan` runs.

    Returns
    -------
    BatchResult
    """
    cfg = cfg or EpisodeConfig()
    x = design_matrix(designs if not isinstance(designs, Design) else [designs])
    P = x.shape[0]
    if method not in METHODS:
        raise ParameterError(f"method must be auto, modal, modal-numpy or stepper, got {method!r}")
    q = _road_samples(cfg)
    metrics: dict[str, np.ndarray] = {}
    errors: list[str | None] = [None] * P
    # a design beyond the hard limits of core.rules (kp = 1e40: the numbers overflow) fails alone:
    # it is simulated as a harmless stand-in and reported failed, the others are untouched
    refused = design_reasons(x)
    bad = np.array([r is not None for r in refused])
    xs = np.where(bad[:, None], _STAND_IN, x)
    parts: list[dict[str, np.ndarray]] = []
    lv = {k: np.broadcast_to(np.asarray(v, dtype=float), (P,)) for k, v in (law_values or {}).items()}
    controllers: list[LawDescription | None] | None = None if cfg.mode != "active" else []
    plant = x.copy()
    for c0 in range(0, P, chunk):
        sl = slice(c0, min(P, c0 + chunk))
        lw = None if lqr_log_weights is None else np.asarray(lqr_log_weights, dtype=float)[sl]
        plan = EpisodePlan.from_config(cfg, xs[sl], lqr_log_weights=lw, law_values={k: v[sl] for k, v in lv.items()})
        plant[sl] = plan.plant_designs(x[sl])
        if controllers is not None:
            controllers += plan.controllers() or []
        r, errs = _evaluate_isolated(plan, q, method, parallel)
        parts.append(r)
        errors[sl] = errs
    for k in parts[0]:
        metrics[k] = np.concatenate([p[k] for p in parts])
    for p in np.where(bad)[0]:
        errors[p] = refused[p]
        metrics["validity"][p] = []
        for k in (*CONTACT_RESULT_KEYS, "travel_beyond_stops"):  # the stand-in's: this design was not simulated
            metrics[k][p] = np.nan if k == "first_liftoff_t" else 0.0
        metrics["objective"][p] = FAILED_OBJECTIVE
        metrics["feasible"][p] = False
        metrics["ok"][p] = False
    return BatchResult(designs=plant, mode=cfg.mode, metrics=metrics, errors=errors, controllers=controllers)


#: the design simulated in place of one that cannot be (the middle of the Table 2 box)
_STAND_IN = np.array([0.5 * (DESIGN_BOUNDS[n][0] + DESIGN_BOUNDS[n][1]) for n in DESIGN_NAMES])


def _evaluate_isolated(plan: EpisodePlan, q: np.ndarray, method: str, parallel: bool,
                       ) -> tuple[dict[str, np.ndarray], list[str | None]]:
    """:func:`evaluate_plan`, and if linear algebra fails on the chunk, design by design."""
    try:
        return evaluate_plan(plan, q, method, parallel)
    except (np.linalg.LinAlgError, ValueError, OverflowError, FloatingPointError) as exc:
        if isinstance(exc, SuspError):
            raise
        if plan.size == 1:
            r, _ = evaluate_plan(plan.rebuilt(designs=_STAND_IN[None]), q, method, parallel)
            r["objective"][:] = FAILED_OBJECTIVE
            r["feasible"][:] = False
            r["ok"][:] = False
            return r, [f"the model of this design cannot be simulated ({type(exc).__name__}: {exc})"]
        parts = [_evaluate_isolated(plan.rebuilt([i]), q, method, parallel) for i in range(plan.size)]
        return ({k: np.concatenate([p[0][k] for p in parts]) for k in parts[0][0]},
                [p[1][0] for p in parts])


def evaluate_plan(plan: EpisodePlan, q: np.ndarray, method: str = "auto",  # noqa: C901 - the engines in order
                  parallel: bool = True) -> tuple[dict[str, np.ndarray], list[str | None]]:
    """Every metric of the plan's P designs on the road samples ``q`` (N+1, 4): (metrics, errors).

    ``method`` as :func:`evaluate`: the fused kernel or the numpy modal path where the plan is
    linear time-invariant (:attr:`~susp_ros.core.plan.EpisodePlan.lti`), the stepper otherwise and
    for the designs the modal paths could not finish.
    """
    P = plan.size
    Cx, Dq, Df = plan.output_rows(NEEDED_OUTPUTS)
    K = plan.K
    errors = list(plan.lqr_errors)
    failed = plan.lqr_failed
    acc = EpisodeAccumulator(P, plan.fs)
    lti = plan.lti
    if method not in METHODS:
        raise ParameterError(f"method must be auto, modal, modal-numpy or stepper, got {method!r}")
    use_modal = method in ("modal", "modal-numpy") or (method == "auto" and lti)
    if method in ("modal", "modal-numpy") and not lti:
        raise ParameterError("the modal method needs a linear law (not semi_skyhook) at the plant rate "
                             "and no force limit")
    redo = np.ones(P, dtype=bool)
    watch: EpisodeWatch | None = None
    if not plan.options.linear or (plan.nonlinear is not None and method == "auto"):
        # the nonlinear car (an element on) and a nonlinear law: the compiled stepper of core.nonlinear
        watch = EpisodeWatch(plan, q)
        acc, watch.contact = nonlinear_metrics(plan.car, q, _car_law(plan), every=plan.every,
                                               limit=plan.force_limit, fs=plan.fs, parallel=parallel, watch=watch)
        redo[:] = False
    elif use_modal and HAVE_FUSED and method != "modal-numpy":
        ok, ymax, stats, fin, fstats = fused_modal_metrics(
            plan.disc, q, K, Cx, Dq, Df, force_rows=acc.force_rows, skip_rows=acc.jerk_rows,
            acc_rows=acc.acc_rows, jerk_rows=acc.jerk_rows, sos=acc.filter_sos, fs=plan.fs, nt=acc.window,
            diverged=DIVERGED, parallel=parallel, rate_rows=acc.rate_rows)
        acc.set_totals(ymax, stats, fin, samples=q.shape[0], force=fstats)
        redo = ~ok
    elif use_modal:
        Cprev = None if K is None else -(Df @ K)
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging candidate must not warn or stop
            ok = modal_response(plan.disc, q, K, Cx, Dq, lambda k0, Y: acc.update(Y), Cprev=Cprev)
        redo = ~ok
    if redo.any():
        idx = np.where(redo)[0]
        sub = plan.subset(idx)
        sub_acc = EpisodeAccumulator(len(idx), plan.fs)
        with np.errstate(over="ignore", invalid="ignore"):
            for k0, X, F in stepper_response(sub.disc, q, sub.controller()):
                sub_acc.update(outputs(Cx[idx], Dq[idx], Df[idx], X, q[k0:k0 + X.shape[2]].T, F))
        if use_modal:
            acc.take(sub_acc, idx)
        else:
            acc = sub_acc
    with np.errstate(over="ignore", invalid="ignore"):
        res = acc.result(plan.model, plan.limits)
    # refused designs and growing responses (decided from the episode itself, not from a threshold)
    refused, grows = plan.static_load_reasons(), plan.growth_reasons()
    for p in range(P):
        if errors[p] is None:
            errors[p] = refused[p] or grows[p]
    failed = failed | np.array([e is not None for e in errors], dtype=bool)
    bad = failed | ~res["ok"]
    res["objective"] = np.where(bad, FAILED_OBJECTIVE, res["objective"])
    res["feasible"] = res["feasible"] & ~bad
    for p in np.where(bad & ~failed)[0]:
        errors[p] = "the response is not finite (it overflowed: the episode diverged)"
    if watch is None:  # a linear car: what the linear tyre and the missing stops did, where they may have acted
        watch = _linear_watch(plan, q, res, ~bad, parallel)
    res.update(watch.results(res, ~bad))
    return res, errors


def _car_law(plan: EpisodePlan) -> Any:
    """What :func:`~susp_ros.core.nonlinear.nonlinear_metrics` takes as the law: the gain, the nonlinear law, None."""
    return plan.K if plan.K is not None else plan.law




class EpisodeWatch:
    """What the blocks of a car episode show beyond the metrics: signed travel extremes, the contact force.

    ``travel`` (P, 4, 2): min and max suspension extension (m); ``load_ratio`` (P, 4): max
    ``|N - W| / W`` of the tyre's contact force N (0 while airborne) against the static load W;
    ``contact``: :class:`~susp_ros.core.nonlinear.Contact` (the stepper's, or with ``track_contact``
    the :class:`~susp_ros.core.nonlinear.ContactTracker`'s of the states seen).

    The batch evaluator calls it with the blocks of the road ``q`` (N+1, 4) given here; the
    ``iso_metrics`` node, which sees the samples as they come, feeds them with :meth:`stream` and
    :meth:`end` (the road rate of a sample needs the next sample: the last one seen is held until then).
    """

    def __init__(self, plan: EpisodePlan, q: np.ndarray | None = None, idx: np.ndarray | None = None, *,
                 track_contact: bool = False) -> None:
        self.plan = plan
        self.idx = np.arange(plan.size) if idx is None else idx
        self.q = q
        n = len(self.idx)
        self.travel = np.zeros((n, 4, 2))
        self.load_ratio = np.zeros((n, 4))
        self.contact: Any = None
        self._tracker: Any = None
        if track_contact:
            from .nonlinear import ContactTracker
            self._tracker = ContactTracker(plan.car)
        self._held: tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._last_rate: np.ndarray | None = None

    def __call__(self, k0: int, X: np.ndarray, F: np.ndarray, Fc: np.ndarray) -> None:
        """Samples ``k0 .. k0 + nb - 1`` of the road given at construction (states ``X`` (P, 16, nb))."""
        q = self.q
        assert q is not None
        nb = X.shape[2]
        self._block(k0, X, q[k0:k0 + nb], q[k0 + nb] if k0 + nb < q.shape[0] else None)

    def stream(self, k0: int, X: np.ndarray, q: np.ndarray, F: np.ndarray, Fc: np.ndarray) -> None:
        """The next samples ``k0 ..`` in order: states ``X`` (P, 16, nb), road ``q`` (nb, 4) (m), forces (P, 4, nb)."""
        if self._held is not None:
            h0, hX, hq, hF, hFc = self._held
            k0, X, q = h0, np.concatenate([hX, X], axis=2), np.concatenate([hq, q])
            F, Fc = np.concatenate([hF, F], axis=2), np.concatenate([hFc, Fc], axis=2)
        nb = X.shape[2]
        if nb > 1:
            self._block(k0, X[:, :, :-1], q[:-1], q[-1])
        self._held = (k0 + nb - 1, X[:, :, -1:].copy(), q[-1:].copy(), F[:, :, -1:].copy(), Fc[:, :, -1:].copy())

    def end(self) -> None:
        """The episode's samples are all in: the held last one is taken (its road rate is the one before)."""
        if self._held is not None:
            k0, X, q, _, _ = self._held
            self._held = None
            self._block(k0, X, q, None)

    def _block(self, k0: int, X: np.ndarray, q: np.ndarray, q_next: np.ndarray | None) -> None:
        car = self.car
        nb = X.shape[2]
        if self._tracker is not None:
            self._tracker.update(k0, X, q)
        s = np.einsum("ij,pjk->pik", car.Cs, X)
        self.travel[:, :, 0] = np.minimum(self.travel[:, :, 0], s.min(axis=2))
        self.travel[:, :, 1] = np.maximum(self.travel[:, :, 1], s.max(axis=2))
        if car.options.tyre_liftoff:
            v = car.model.vehicle
            # the road rate of sample k is (Q[k+1] - Q[k]) fs; the last sample's repeats the one before
            diff = np.diff(q if q_next is None else np.vstack([q, q_next[None]]), axis=0) * self.plan.fs
            if q_next is None:
                last = diff[-1:] if len(diff) else self._last_rate
                diff = np.vstack([diff, last if last is not None else np.zeros((1, 4))])
            self._last_rate = diff[-1:]
            d = X[:, car.iw, :] - q.T
            rate = X[:, car.ivw, :] - diff[:nb].T
            W = car.wgap[:, :, None] * v.kt
            n = W - v.kt * d - v.ct * rate
            n = np.where((d > car.wgap[:, :, None]) | (n < 0.0), 0.0, n)
            np.maximum(self.load_ratio, (np.abs(n - W) / W).max(axis=2), out=self.load_ratio)

    @property
    def car(self) -> Any:
        return self.plan.car

    def results(self, res: dict[str, np.ndarray], ok: np.ndarray) -> dict[str, np.ndarray]:
        """The contact keys, the travel beyond the stops, the tyre load ratio of the contact force
        (lift-off on) and ``validity``."""
        P = len(res["seat_wrms"])
        if self._tracker is not None:
            self.contact = self._tracker.contact()
            if self.plan.options.linear:  # as the batch evaluator reports a linear car: where it may be invalid
                keep = np.zeros(P, dtype=bool)
                keep[self.idx] = True
                keep &= may_be_invalid(self.plan, res, ok)
                for k in CONTACT_RESULT_KEYS:
                    a = getattr(self.contact, k)
                    a[~keep[self.idx]] = np.nan if k == "first_liftoff_t" else 0.0
                self.travel[~keep[self.idx]] = 0.0
        out: dict[str, np.ndarray] = {k: np.zeros((P, 4)) for k in CONTACT_RESULT_KEYS}
        out["first_liftoff_t"][:] = np.nan
        travel = np.zeros((P, 4, 2))
        if self.contact is not None:
            for k in CONTACT_RESULT_KEYS:
                out[k][self.idx] = getattr(self.contact, k)
            travel[self.idx] = self.travel
        o = self.plan.options
        if o.tyre_liftoff and self.contact is not None:
            out["tyre_load_ratio_max"] = res["tyre_load_ratio_max"].copy()
            out["tyre_load_ratio_max"][self.idx] = self.load_ratio
        stops = o.stops()
        out["travel_beyond_stops"] = travel_beyond_stops(stops, travel)
        val = np.empty(P, dtype=object)
        for p in range(P):
            val[p] = validity_lines(o.linear, o.tyre_liftoff, stops, out["first_liftoff_t"][p], travel[p]) \
                if ok[p] else []
        out["validity"] = val
        return out


def travel_beyond_stops(stops: np.ndarray, travel: np.ndarray) -> np.ndarray:
    """(P, 4) per wheel the largest travel beyond its bump or rebound stop's clearance (m; 0: within both).

    ``stops`` (4, 6) as :meth:`~susp_ros.core.nonlinear.CarOptions.stops`, ``travel`` (P, 4, 2) min and max
    extension (m).
    """
    bump = -travel[:, :, 0] - stops[None, :, 0]
    rebound = travel[:, :, 1] - stops[None, :, 3]
    return np.maximum(np.maximum(bump, rebound), 0.0)


def validity_lines(linear: bool, liftoff_on: bool, stops: np.ndarray, first_liftoff: np.ndarray,
                   travel: np.ndarray) -> list[str]:
    """One line per way the episode's model was not true to the car, each naming the option that models it.

    ``first_liftoff`` (4,) s (NaN: never), ``travel`` (4, 2) min and max extension (m), ``stops`` (4, 6) as
    :meth:`~susp_ros.core.nonlinear.CarOptions.stops`.
    """
    what = "linear model invalid" if linear else "model invalid"
    out = []
    axle = ("front", "rear", "front", "rear")
    if not liftoff_on:
        off = [i for i in range(4) if np.isfinite(first_liftoff[i])]
        if off:
            wheels = ", ".join(f"{'wheel ' if j == 0 else ''}{WHEELS[i]} would lift off at t = {first_liftoff[i]:.3g} s"
                               for j, i in enumerate(off))
            out.append(f"{what}: {wheels} (the tyre pulled the wheel down; vehicle.tyre_liftoff models lift-off)")
    for end, col, sign in (("bump", 0, -1.0), ("rebound", 3, 1.0)):
        beyond = []
        for i in range(4):
            reach = sign * travel[i, 0 if sign < 0 else 1]
            if reach > stops[i, col] and stops[i, col + 1] == 0.0 and stops[i, col + 2] == 0.0:
                beyond.append(i)
        if beyond:
            txt = ", ".join(f"{WHEELS[i]} {sign * travel[i, 0 if sign < 0 else 1]:.3g} m" for i in beyond)
            keys = sorted({f"vehicle.{end}_stop_k_{axle[i]}" for i in beyond})
            out.append(f"{what}: {end} travel beyond the {end} stop clearance "
                       f"({', '.join(f'{stops[i, col]:g} m' for i in beyond[:1])}) at {txt}, with no stop "
                       f"({' / '.join(keys)} models it)")
    return out


def may_be_invalid(plan: EpisodePlan, res: dict[str, np.ndarray], ok: np.ndarray) -> np.ndarray:
    """(P,) the designs of a linear episode whose metrics say a wheel may have lifted off
    (``tyre_load_ratio_max > 1``) or the travel passed a stop clearance (and ``ok``)."""
    stops = plan.options.stops()
    lim = np.minimum(stops[:, 0], stops[:, 3])
    return ok & (np.any(res["tyre_load_ratio_max"] > 1.0, axis=1) | np.any(res["travel_max"] > lim, axis=1))


def _linear_watch(plan: EpisodePlan, q: np.ndarray, res: dict[str, np.ndarray], ok: np.ndarray,
                  parallel: bool) -> EpisodeWatch:
    """The contact and travel of a linear episode: zero unless :func:`may_be_invalid`; those designs are run
    again through the car's stepper with every element off (the linear car) to find when and how far."""
    idx = np.where(may_be_invalid(plan, res, ok))[0]
    if len(idx) == 0:
        return EpisodeWatch(plan, q, idx)
    sub = plan.subset(idx)
    w = EpisodeWatch(sub, q)
    w.idx = idx
    with np.errstate(over="ignore", invalid="ignore"):
        _, w.contact = nonlinear_metrics(sub.car, q, _car_law(sub), every=plan.every, limit=plan.force_limit,
                                         fs=plan.fs, parallel=parallel, watch=w)
    return w


def evaluate_one(design: Design, cfg: EpisodeConfig | None = None, **kw: Any) -> DesignResult:
    """Evaluate a single design; returns the JSON-ready dict."""
    return evaluate([design], cfg, **kw).one(0)


def result_to_json(r: Mapping[str, Any]) -> str:
    """Serialise one result dict as indented JSON."""
    import json
    return json.dumps(r, indent=2, sort_keys=False)


def time_histories(design: Design, cfg: EpisodeConfig | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Full time histories of every output signal of one design.

    Returns
    -------
    t : (N+1,) sample times (s)
    y : mapping output name (see :data:`~susp_ros.core.model.OUTPUT_NAMES`) -> (N+1,) array,
        plus ``"x"`` -> (N+1, 16) states.  Units: m, m/s, m/s^2, m/s^3, rad, rad/s, rad/s^2, N.

    Raises
    ------
    LQRDesignError
        The design's LQR cannot be designed (an active LQR episode).
    """
    from .metrics import backward_jerk
    from .model import OUTPUT_NAMES

    cfg = cfg or EpisodeConfig()
    plan = EpisodePlan.from_config(cfg, [design])
    plan.require_gains()
    Cx, Dq, Df = plan.output_rows()
    t, q, _ = sample_road(cfg.the_road, cfg.duration, cfg.fs)
    xs, fs_, fcs = [], [], []
    if plan.options.linear:
        for _, X, F in stepper_response(plan.disc, q, plan.controller()):
            xs.append(X[0])
            fs_.append(F[0])
    else:  # the nonlinear car: its compiled stepper, and the elements' forces in the output equation
        def take(k0: int, X: np.ndarray, F: np.ndarray, Fc: np.ndarray) -> None:
            xs.append(X[0].copy())
            fs_.append(F[0].copy())
            fcs.append(Fc[0].copy())

        nonlinear_response(plan.car, q, take, _car_law(plan), every=plan.every, limit=plan.force_limit)
    X = np.concatenate(xs, axis=1)
    F = np.concatenate(fs_, axis=1)
    if fcs:
        frows = [OUTPUT_NAMES.index(f"force_{i}") for i in range(1, 5)]
        Y = corrected_outputs(Cx, Dq, Df, np.array(frows), X[None], q.T, F[None], np.concatenate(fcs, axis=1)[None])[0]
    else:
        Y = outputs(Cx[0], Dq[0], Df[0], X, q.T, F)
    out = {n: Y[i] for i, n in enumerate(OUTPUT_NAMES)}
    out["seat_jerk"] = backward_jerk(out["seat_acc"], cfg.fs)
    out["body_jerk"] = backward_jerk(out["body_acc"], cfg.fs)
    out["x"] = X.T
    return t, out


__all__ += ["time_histories"]


class RecordedEpisode:
    """Every metric of one episode from its samples, block by block as they come: the states, road elevations,
    delivered actuator forces and suspension elements' forces a plant recorded.

    The one implementation of a recorded episode's result: the ``iso_metrics`` node feeds it the
    ``/vehicle_state`` samples as they arrive, :func:`metrics_from_states` (``susp bag metrics``) a whole
    recording.  The outputs are the batch evaluator's (the linear output equation, or with an element of the
    car on :func:`~susp_ros.core.nonlinear.corrected_outputs`), the metrics its
    :class:`~susp_ros.core.metrics.EpisodeAccumulator`'s, and the contact, the travel beyond the stops and the
    validity lines those of :class:`EpisodeWatch` with the contact rule applied to the states
    (:class:`~susp_ros.core.nonlinear.ContactTracker`).

    Parameters
    ----------
    plan : the plant's plan of one design (:meth:`EpisodePlan.for_plant`, the car's options with it)
    limits : constraint limits (default the plan's)
    """

    def __init__(self, plan: EpisodePlan, limits: Limits | None = None) -> None:
        if plan.size != 1:
            raise ParameterError(f"a recorded episode is one design's, the plan has {plan.size}")
        self.plan = plan
        self.limits = plan.limits if limits is None else limits
        self._cx, self._dq, self._df = plan.output_rows(NEEDED_OUTPUTS)
        # its contact tracker loads numba: so does its Wk filter, rather than scipy.signal (same numbers)
        self.acc = EpisodeAccumulator(1, plan.fs, compiled_filter=True)
        self._frows = np.array(self.acc.force_rows)
        self.watch = EpisodeWatch(plan, track_contact=True)
        self.samples = 0

    def update(self, x: np.ndarray, q: np.ndarray, f: np.ndarray, fc: np.ndarray | None = None) -> None:
        """The next ``nb`` samples in order: states ``x`` (nb, 16), road ``q`` (nb, 4) (m), the delivered
        actuator forces ``f`` (nb, 4) and the elements' forces ``fc`` (nb, 4) (N; None: zero, the linear car)."""
        x, q, f = (np.asarray(a, dtype=float) for a in (x, q, f))
        X, F = x.T[None], f.T[None]
        Fc = np.zeros_like(F) if fc is None else np.asarray(fc, dtype=float).T[None]
        if self.plan.options.linear:  # the linear car's output equation, as the batch evaluator's modal paths
            y = outputs(self._cx[0], self._dq[0], self._df[0], X[0], q.T, F[0])[None]
        else:  # with the suspension elements' forces, as the nonlinear car's stepper
            y = corrected_outputs(self._cx, self._dq, self._df, self._frows, X, q.T, F, Fc)
        self.acc.update(y)
        with np.errstate(over="ignore", invalid="ignore"):
            self.watch.stream(self.samples, X, q, F, Fc)
        self.samples += x.shape[0]

    @classmethod
    def load_kernels(cls) -> None:
        """Load the compiled kernels a recorded episode runs (the contact rule, the Wk cascade) from numba's
        cache, or compile them on a fresh machine: a node calls it at start-up, so that its first episode's
        first block does not wait for numba (~0.5 s).  Three samples of a car at rest, thrown away."""
        from .params import PAPER_DESIGNS, Vehicle

        rec = cls(EpisodePlan.for_plant(Vehicle(), PAPER_DESIGNS["paper-ga-passive"], "passive", 1000.0, 0.002))
        rec.update(np.zeros((3, 16)), np.zeros((3, 4)), np.zeros((3, 4)), np.zeros((3, 4)))
        rec.result()

    def running(self) -> dict[str, np.ndarray]:
        """The running values of the samples so far (:meth:`~susp_ros.core.metrics.EpisodeAccumulator.running`)."""
        return self.acc.running()

    def result(self) -> DesignResult:
        """Every metric of the samples given (the episode's end): the ``susp eval --json`` keys but ``controller``
        (the forces are recorded; which law produced them is not known here), contact and validity included."""
        with np.errstate(over="ignore", invalid="ignore"):
            res = self.acc.result(self.plan.model, self.limits)
            self.watch.end()
            res.update(self.watch.results(res, res["ok"]))
        br = BatchResult(designs=self.plan.model.designs, mode=self.plan.mode, metrics=res,
                         errors=[None if bool(res["ok"][0]) else "response diverged or is not finite"])
        return br.one(0)


def metrics_from_states(design: Design, cfg: EpisodeConfig, x: np.ndarray, q: np.ndarray,
                        f: np.ndarray, fc: np.ndarray | None = None) -> DesignResult:
    """Recompute every metric of one episode from its recorded samples (:class:`RecordedEpisode`).

    Parameters
    ----------
    design : Design simulated
    cfg : EpisodeConfig (vehicle, fs, mode, limits and the car's options are used)
    x : (N+1, 16) states at t_k;  q : (N+1, 4) road elevations (m);  f : (N+1, 4) delivered forces (N)
    fc : (N+1, 4) the suspension elements' forces at t_k (N); needed when a curve or a stop is on

    Returns
    -------
    dict with the ``susp eval --json`` keys but ``controller`` (the forces are recorded; which
    law produced them is not known here), the contact and validity keys included.
    """
    plan = EpisodePlan.build(cfg.vehicle, [design], mode=cfg.mode, law=None, fs=cfg.fs, duration=cfg.duration,
                             limits=cfg.limits, options=cfg.options)  # the recorded forces stand for the law
    if fc is None and (plan.options.has_stops or plan.options.has_curves):
        raise ParameterError("the car has curves or stops: give the elements' recorded forces (fc)")
    rec = RecordedEpisode(plan)
    rec.update(x, q, f, fc)
    return rec.result()


__all__ += ["metrics_from_states", "RecordedEpisode"]
