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
from dataclasses import dataclass, field
from typing import Any, TypedDict, cast

import numpy as np

from ..errors import ParameterError, SuspError
from . import lqr as lqr_mod
from .control import ControlLaw, LawDescription, law_params, make_law
from .discretize import discretize_model
from .metrics import CORNER_KEYS, DIVERGED, FAILED_OBJECTIVE, METRIC_KEYS, NEEDED_OUTPUTS, EpisodeAccumulator, Limits
from .model import FullCarModel, build_model, output_matrices, outputs
from .params import DESIGN_BOUNDS, DESIGN_NAMES, Design, Vehicle, design_matrix, design_reasons, out_of_bounds
from .road import PaperDoubleDepression, Road, sample_road
from .rules import LOG_WEIGHT_RULE, WK_RATE_OK_HZ, require
from .simulate import HAVE_FUSED, Controller, fused_modal_metrics, modal_response, stepper_response

__all__ = ["EpisodeConfig", "BatchResult", "DesignResult", "evaluate", "evaluate_one", "result_to_json",
           "RESULT_KEYS"]

MODES = ("passive", "active")


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything but the design that defines an episode.

    Attributes
    ----------
    vehicle : Vehicle
    road : Road (default: the paper's double depression)
    duration : float, episode length (s), default 10
    fs : float, plant rate (Hz), default 1000
    mode : "passive" or "active" (every law of :mod:`~susp_ros.core.control`, semi-active included)
    controller : str, the control law of an active episode (:data:`~susp_ros.core.control.LAWS`), default "lqr"
    controller_params : ((name, value), ...) the law's parameters (others take their defaults)
    controller_rate : float, controller update rate (Hz), must divide fs; default 1000
    force_limit : float or None, actuator force limit (N), default None
    lqr_log_weights : (16,) log10 diagonal of the LQR state weight
    lqr_r : float, control weight (1/N^2 scale), default 1
    limits : Limits, constraint limits and alpha
    """

    vehicle: Vehicle = field(default_factory=Vehicle)
    road: Road | None = None
    duration: float = 10.0
    fs: float = 1000.0
    mode: str = "passive"
    controller: str = "lqr"
    controller_params: tuple[tuple[str, float], ...] = ()
    controller_rate: float = 1000.0
    force_limit: float | None = None
    lqr_log_weights: tuple[float, ...] = tuple(lqr_mod.log_weights())
    lqr_r: float = 1.0
    limits: Limits = field(default_factory=Limits)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ParameterError(f"mode = {self.mode!r} must be one of {', '.join(MODES)}")
        # the rules of the nodes' parameters of the same names (core.rules: one validator)
        for field_name, param in (("duration", "duration"), ("fs", "rate"), ("controller_rate", "controller_rate"),
                                  ("lqr_r", "lqr.r")):
            object.__setattr__(self, field_name, require(param, getattr(self, field_name)))
        if self.force_limit is not None:
            object.__setattr__(self, "force_limit", require("force_limit", self.force_limit))
        w = np.asarray(self.lqr_log_weights, dtype=object).reshape(-1)
        for i, v in enumerate(w):
            why = LOG_WEIGHT_RULE.reason(f"lqr_log_weights[{i}]", v)
            if why:
                raise ParameterError(why)
        ratio = self.fs / self.controller_rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ParameterError(
                f"controller_rate = {self.controller_rate!r} Hz must divide the plant rate {self.fs!r} Hz")
        if self.road is None:
            object.__setattr__(self, "road", PaperDoubleDepression(a=self.vehicle.a, b=self.vehicle.b))
        params = law_params(self.controller, dict(self.controller_params))  # raises on a bad law or value
        given = {k for k, _ in self.controller_params}
        object.__setattr__(self, "controller_params", tuple((k, params[k]) for k in params if k in given))

    @property
    def law_params(self) -> dict[str, float]:
        """Every parameter of the law (defaults filled in)."""
        return law_params(self.controller, dict(self.controller_params))

    def warnings(self) -> list[str]:
        """What the user should know about this episode although it runs (one line each).

        * the road never reaches the car within the episode (every wheel input is zero);
        * the plant rate is below :data:`~susp_ros.core.rules.WK_RATE_OK_HZ`, where the digital
          Wk filter is a best effort: its measured gain error up to 80 Hz is stated.
        """
        out = []
        _, q, _ = sample_road(_road(self), self.duration, self.fs)
        if not np.any(q):
            start = getattr(self.road, "start_time", None)
            when = f"; it starts at {start:g} s" if start is not None else ""
            out.append(f"the road never reaches the car within the {self.duration:g} s episode (every wheel input is "
                       f"0{when}): every metric is that of a car at rest")
        if self.fs < WK_RATE_OK_HZ:
            from .iso2631 import weighting_gain_error
            err, f_hi = weighting_gain_error("Wk", self.fs)
            out.append(f"rate = {self.fs:g} Hz is below {WK_RATE_OK_HZ:g} Hz, where the digital Wk filter is a best "
                       f"effort: its gain is off by up to {100 * err:.2g} % over 0.1-{f_hi:g} Hz "
                       "(< 1 % from 270 Hz)")
        return out

    @property
    def controller_every(self) -> int:
        """Plant steps per controller update."""
        return int(round(self.fs / self.controller_rate))

    def replace(self, **kw: Any) -> EpisodeConfig:
        """Copy with fields replaced."""
        from dataclasses import replace
        return replace(self, **kw)


RESULT_KEYS: tuple[str, ...] = METRIC_KEYS + CORNER_KEYS + ("g", "objective", "feasible")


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
    ``out_of_bounds``, ``mode``, ``error`` and, in an active episode whose law is
    known, ``controller`` (a test keeps them equal).  (``total=False`` rather than
    ``NotRequired``: Python 3.11 does not see ``NotRequired`` in a postponed annotation.)
    """

    #: the control law of an active episode (absent when passive or unknown)
    controller: LawDescription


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
        out["design"] = {n: float(self.designs[p, j]) for j, n in enumerate(DESIGN_NAMES)}
        out["out_of_bounds"] = out_of_bounds(self.designs[p])[0]
        out["mode"] = self.mode
        if self.controllers is not None and self.controllers[p] is not None:
            out["controller"] = self.controllers[p]
        out["error"] = self.errors[p]
        return cast(DesignResult, out)

    def to_dicts(self) -> list[DesignResult]:
        return [self.one(p) for p in range(len(self))]


def _road(cfg: EpisodeConfig) -> Road:
    """The episode's road (``EpisodeConfig.__post_init__`` has replaced a ``None`` by the paper's)."""
    assert cfg.road is not None
    return cfg.road


def _road_samples(cfg: EpisodeConfig) -> np.ndarray:
    _, q, _ = sample_road(_road(cfg), cfg.duration, cfg.fs)
    return q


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

    parallel : the fused kernel runs the designs of a chunk on all numba threads
        (``NUMBA_NUM_THREADS``); results do not depend on it

    Returns
    -------
    BatchResult
    """
    cfg = cfg or EpisodeConfig()
    x = design_matrix(designs if not isinstance(designs, Design) else [designs])
    P = x.shape[0]
    if method not in ("auto", "modal", "modal-numpy", "stepper"):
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
        vals: dict[str, Any] | None = None
        sim = xs[sl]
        if cfg.mode == "active":
            vals = dict(cfg.controller_params)
            vals.update({k: v[sl] for k, v in lv.items()})
            law = _law_without_gain(cfg, sl.stop - sl.start, vals)
            plant[sl] = law.plant_designs(x[sl])
            sim = law.plant_designs(xs[sl])
            assert controllers is not None
            controllers += [law.describe(p) for p in range(law.size)] if law.params else \
                [{"name": law.name, "params": {}}] * (sl.stop - sl.start)
        r, errs = _evaluate_isolated(sim, cfg, q, lw, method, parallel, vals)
        parts.append(r)
        errors[sl] = errs
    for k in parts[0]:
        metrics[k] = np.concatenate([p[k] for p in parts])
    for p in np.where(bad)[0]:
        errors[p] = refused[p]
        metrics["objective"][p] = FAILED_OBJECTIVE
        metrics["feasible"][p] = False
        metrics["ok"][p] = False
    return BatchResult(designs=plant, mode=cfg.mode, metrics=metrics, errors=errors, controllers=controllers)


def _law_without_gain(cfg: EpisodeConfig, P: int, vals: Mapping[str, Any]) -> ControlLaw:
    """The episode's law for P designs; for lqr a placeholder whose gain the chunk designs."""
    if cfg.controller == "lqr":
        return make_law("lqr", cfg.vehicle, P, vals, lqr_gain=np.zeros((P, 4, 16)))
    return make_law(cfg.controller, cfg.vehicle, P, vals)


#: the design simulated in place of one that cannot be (the middle of the Table 2 box)
_STAND_IN = np.array([0.5 * (DESIGN_BOUNDS[n][0] + DESIGN_BOUNDS[n][1]) for n in DESIGN_NAMES])


def _evaluate_isolated(x: np.ndarray, cfg: EpisodeConfig, q: np.ndarray, lw: np.ndarray | None,
                       method: str, parallel: bool, vals: Mapping[str, Any] | None = None,
                       ) -> tuple[dict[str, np.ndarray], list[str | None]]:
    """:func:`_evaluate_chunk`, and if linear algebra fails on the chunk, design by design.

    ``vals``: the control law's parameters (scalars or one value per design), None when passive.
    """
    law = None if vals is None else _law_without_gain(cfg, len(x), vals)
    try:
        return _evaluate_chunk(x, cfg, q, lw, method, parallel, law)
    except (np.linalg.LinAlgError, ValueError, OverflowError, FloatingPointError) as exc:
        if isinstance(exc, SuspError):
            raise
        if len(x) == 1:
            r, _ = _evaluate_chunk(_STAND_IN[None], cfg, q, lw, method, parallel, law)
            r["objective"][:] = FAILED_OBJECTIVE
            r["feasible"][:] = False
            r["ok"][:] = False
            return r, [f"the model of this design cannot be simulated ({type(exc).__name__}: {exc})"]

        def one(v: Any, i: int) -> Any:
            return np.asarray(v)[i:i + 1] if np.ndim(v) else v

        parts = [_evaluate_isolated(x[i:i + 1], cfg, q, None if lw is None else lw[i:i + 1], method, parallel,
                                    None if vals is None else {k: one(v, i) for k, v in vals.items()})
                 for i in range(len(x))]
        return ({k: np.concatenate([p[0][k] for p in parts]) for k in parts[0][0]},
                [p[1][0] for p in parts])


def _feedback(cfg: EpisodeConfig, model: FullCarModel, lw: np.ndarray | None,
              law: ControlLaw | None) -> tuple[np.ndarray | None, list[str | None], Any]:
    """The episode's control: (gains K (P, 4, n) or None, per design the LQR failure or None,
    the nonlinear force law or None)."""
    errors: list[str | None] = [None] * model.size
    if cfg.mode != "active":
        return None, errors, None
    if law is None or law.name == "lqr":
        weights = np.asarray(cfg.lqr_log_weights) if lw is None else lw
        K, errors = lqr_mod.lqr_gains(model.A, model.G, weights, cfg.lqr_r)
        return K, errors, None
    if law.linear:
        return law.K, errors, None
    return None, errors, law.force


def _evaluate_chunk(x: np.ndarray, cfg: EpisodeConfig, q: np.ndarray, lw: np.ndarray | None,
                    method: str, parallel: bool = True,
                    law: ControlLaw | None = None) -> tuple[dict[str, np.ndarray], list[str | None]]:
    model = build_model(cfg.vehicle, x)
    P = model.size
    dt = 1.0 / cfg.fs
    disc = discretize_model(model, dt)
    Cx, Dq, Df = output_matrices(model)
    rows = list(NEEDED_OUTPUTS)
    Cx, Dq, Df = Cx[:, rows], Dq[:, rows], Df[:, rows]
    K, errors, nonlinear = _feedback(cfg, model, lw, law)
    failed = np.array([e is not None for e in errors])
    if K is not None:
        K = np.where(failed[:, None, None], 0.0, K)
    acc = EpisodeAccumulator(P, cfg.fs)
    lti = cfg.controller_every == 1 and cfg.force_limit is None and nonlinear is None
    if method not in ("auto", "modal", "modal-numpy", "stepper"):
        raise ParameterError(f"method must be auto, modal, modal-numpy or stepper, got {method!r}")
    use_modal = method in ("modal", "modal-numpy") or (method == "auto" and lti)
    if method in ("modal", "modal-numpy") and not lti:
        raise ParameterError("the modal method needs a linear law (not semi_skyhook) at the plant rate "
                             "and no force limit")
    redo = np.ones(P, dtype=bool)
    if use_modal and HAVE_FUSED and method != "modal-numpy":
        ok, ymax, stats, fin, fstats = fused_modal_metrics(
            disc, q, K, Cx, Dq, Df, force_rows=acc.force_rows, skip_rows=acc.jerk_rows,
            acc_rows=acc.acc_rows, jerk_rows=acc.jerk_rows, sos=acc.filter_sos, fs=cfg.fs, nt=acc.window,
            diverged=DIVERGED, parallel=parallel, rate_rows=acc.rate_rows)
        acc.set_totals(ymax, stats, fin, samples=q.shape[0], force=fstats)
        redo = ~ok
    elif use_modal:
        Cprev = None if K is None else -(Df @ K)
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging candidate must not warn or stop
            ok = modal_response(disc, q, K, Cx, Dq, lambda k0, Y: acc.update(Y), Cprev=Cprev)
        redo = ~ok
    if redo.any():
        idx = np.where(redo)[0]
        sub = _subset(disc, idx)
        sub_law = None
        if nonlinear is not None:
            assert law is not None
            lsub = _law_subset(law, idx)
            sub_law = lsub.force
        ctrl = Controller(K=None if K is None else K[idx], every=cfg.controller_every, limit=cfg.force_limit,
                          law=sub_law)
        sub_acc = EpisodeAccumulator(len(idx), cfg.fs)
        with np.errstate(over="ignore", invalid="ignore"):
            for k0, X, F in stepper_response(sub, q, ctrl):
                sub_acc.update(outputs(Cx[idx], Dq[idx], Df[idx], X, q[k0:k0 + X.shape[2]].T, F))
        if use_modal:
            _merge(acc, sub_acc, idx)
        else:
            acc = sub_acc
    with np.errstate(over="ignore", invalid="ignore"):
        res = acc.result(model, cfg.limits)
    bad = failed | ~res["ok"]
    res["objective"] = np.where(bad, FAILED_OBJECTIVE, res["objective"])
    res["feasible"] = res["feasible"] & ~bad
    for p in np.where(bad & ~failed)[0]:
        errors[p] = "response diverged or is not finite"
    return res, errors


def _subset(disc: Any, idx: np.ndarray) -> Any:
    from .discretize import DiscreteModel
    return DiscreteModel(Phi=disc.Phi[idx], Bq0=disc.Bq0[idx], Bq1=disc.Bq1[idx], Gd=disc.Gd[idx], dt=disc.dt)


def _merge(acc: EpisodeAccumulator, sub: EpisodeAccumulator, idx: np.ndarray) -> None:
    acc.take(sub, idx)


def _law_subset(law: ControlLaw, idx: np.ndarray) -> ControlLaw:
    from dataclasses import replace
    return replace(law, params={k: v[idx] for k, v in law.params.items()},
                   K=None if law.K is None else law.K[idx])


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
    """
    from .model import OUTPUT_NAMES

    cfg = cfg or EpisodeConfig()
    x = design_matrix([design])
    law = None
    if cfg.mode == "active":
        law = _law_without_gain(cfg, 1, dict(cfg.controller_params))
        x = law.plant_designs(x)
    model = build_model(cfg.vehicle, x)
    disc = discretize_model(model, 1.0 / cfg.fs)
    Cx, Dq, Df = output_matrices(model)
    t, q, _ = sample_road(_road(cfg), cfg.duration, cfg.fs)
    ctrl = Controller(every=cfg.controller_every, limit=cfg.force_limit)
    if law is not None and law.name == "lqr":
        K = lqr_mod.lqr_gain(model.A[0], model.G, np.asarray(cfg.lqr_log_weights), cfg.lqr_r)[None]
        ctrl = Controller(K=K, every=cfg.controller_every, limit=cfg.force_limit)
    elif law is not None:
        ctrl = Controller(K=law.K, every=cfg.controller_every, limit=cfg.force_limit,
                          law=None if law.linear else law.force)
    xs, fs_ = [], []
    for _, X, F in stepper_response(disc, q, ctrl):
        xs.append(X[0])
        fs_.append(F[0])
    X = np.concatenate(xs, axis=1)
    F = np.concatenate(fs_, axis=1)
    Y = outputs(Cx[0], Dq[0], Df[0], X, q.T, F)
    out = {n: Y[i] for i, n in enumerate(OUTPUT_NAMES)}
    from .metrics import backward_jerk
    out["seat_jerk"] = backward_jerk(out["seat_acc"], cfg.fs)
    out["body_jerk"] = backward_jerk(out["body_acc"], cfg.fs)
    out["x"] = X.T
    return t, out


__all__ += ["time_histories"]


def metrics_from_states(design: Design, cfg: EpisodeConfig, x: np.ndarray, q: np.ndarray,
                        f: np.ndarray) -> DesignResult:
    """Recompute every metric of one episode from its recorded samples.

    Parameters
    ----------
    design : Design simulated
    cfg : EpisodeConfig (vehicle, fs, mode, limits are used)
    x : (N+1, 16) states at t_k;  q : (N+1, 4) road elevations (m);  f : (N+1, 4) forces (N)

    Returns
    -------
    dict with the ``susp eval --json`` keys but ``controller`` (the forces are recorded; which
    law produced them is not known here).
    """
    model = build_model(cfg.vehicle, [design])
    Cx, Dq, Df = output_matrices(model)
    rows = list(NEEDED_OUTPUTS)
    x, q, f = (np.asarray(a, dtype=float) for a in (x, q, f))
    Y = outputs(Cx[0, rows], Dq[0, rows], Df[0, rows], x.T, q.T, f.T)
    acc = EpisodeAccumulator(1, cfg.fs)
    acc.update(Y[None])
    with np.errstate(over="ignore", invalid="ignore"):
        res = acc.result(model, cfg.limits)
    br = BatchResult(designs=model.designs, mode=cfg.mode, metrics=res,
                     errors=[None if bool(res["ok"][0]) else "response diverged or is not finite"])
    return br.one(0)


__all__ += ["metrics_from_states"]
