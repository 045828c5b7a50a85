"""The episode plan: how a vehicle, designs, a control law, rates and a duration become what an engine runs.

An episode is assembled here once, and only here: :class:`EpisodePlan` holds the
model of the plant's designs (:func:`~susp_ros.core.model.build_model`), its exact
discretisation at the plant step (road rate included), the output rows, the
control law with its gain (the LQR designed by :func:`~susp_ros.core.lqr.lqr_gain`
for each design, or the law of :mod:`~susp_ros.core.control`), the hold period
``every`` (plant steps per controller update), the force limit, the constraint
limits and, per design, why its LQR could not be designed.  Every engine takes
the plan: the batch evaluator (:mod:`~susp_ros.core.evaluate`: the fused
kernel, the numpy modal path and the stepper), the frequency domain
(:mod:`~susp_ros.core.frequency`, :mod:`~susp_ros.core.spectral_comfort`), the
reports and commands, and the plant, controller and ``iso_metrics`` nodes.
Nothing else calls ``build_model`` or ``lqr_gain``.

Who builds it
-------------
* :meth:`EpisodePlan.from_config`: an :class:`EpisodeConfig` (the validated
  episode of the command line and the parameter files) and P designs, with
  optional per-design LQR weights and law values (the batch evaluator, the
  optimisers, ``susp freq``, the reports).
* :meth:`EpisodePlan.build`: the same from keyword arguments, without the
  episode rules of :class:`EpisodeConfig` (a node's parameters are already
  checked by their own declarations; a graph episode may be shorter than 1 s).
* :meth:`EpisodePlan.for_plant` ``(vehicle, design, mode, rate, duration)``: the
  plant's (and ``iso_metrics``') view of a graph episode.  The plant does not
  know the law (the controller node owns it): the plan has no law, the design
  is the plant's own (for ``semi_skyhook`` already with ``cf = cr = c_min``), and
  the plant steps :meth:`EpisodePlan.stepper` and publishes
  :meth:`EpisodePlan.output_rows` of its states.
* :meth:`EpisodePlan.for_controller`: the controller node's law for the plant's
  design (LQR designed on the plant's model; ``semi_skyhook`` checks that the
  plant's dampers are ``c_min``).

Semi-active laws replace the plant's dampers: :attr:`EpisodePlan.plant` is the
designs with ``cf = cr = c_min`` (:meth:`~susp_ros.core.control.ControlLaw.plant_designs`),
and the model is built from them.

Adding a term to the car
------------------------
A new term of the model (a parameter of :class:`~susp_ros.core.params.Vehicle`,
a new input matrix of :class:`~susp_ros.core.model.FullCarModel`) is written in
``model.py``; the plan carries it to every engine.  Then the engines that
integrate it take it from the plan: the discretisation (``discretize.py``, as
the tyre damper's road rate ``Bd`` is), the frequency domain's closed loop
(:func:`~susp_ros.core.frequency.closed_loop`, which realises ``B + s Bd``), and,
for a nonlinear term, the stepper (:meth:`EpisodePlan.stepper`).  A term that
makes the plant nonlinear must also make :attr:`EpisodePlan.lti` false, so the
modal paths refuse it and ``method="auto"`` takes the stepper.
"""
from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import LQRDesignError, ParameterError
from . import lqr as lqr_mod
from .control import ControlLaw, LawDescription, law_params, make_law
from .discretize import DiscreteModel, discretize_model
from .metrics import Limits, static_wheel_loads
from .model import OUT, FullCarModel, build_model, output_matrices
from .nonlinear import CarOptions, NonlinearCar
from .params import Design, Vehicle, design_matrix
from .road import PaperDoubleDepression, Road, sample_road
from .rules import LOG_WEIGHT_RULE, WK_RATE_OK_HZ, require
from .simulate import Controller, Stepper

__all__ = ["MODES", "EpisodeConfig", "EpisodePlan", "rate_divides"]

MODES = ("passive", "active")
#: wheel names in the model's corner order
WHEELS: tuple[str, ...] = ("FL", "RL", "FR", "RR")
_G = 9.80665  # m/s^2, as core.metrics' static loads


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
    lqr_actuator_model : "ideal" (default) or "lag": the LQR designed on the ideal actuator or on the plant
        with the actuator's lag (``vehicle.actuator_bandwidth_hz`` > 0; :mod:`~susp_ros.core.lqr`)
    limits : Limits, constraint limits and alpha
    options : CarOptions, the nonlinear car's elements (:mod:`~susp_ros.core.nonlinear`; default: every one
        off, the linear car bit for bit)
    substeps : int, integration steps per plant step of the nonlinear car (>= 1), default 1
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
    options: CarOptions = field(default_factory=CarOptions)
    substeps: int = 1
    lqr_actuator_model: str = "ideal"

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
        _hold(self.fs, self.controller_rate)
        _substeps(self.substeps)
        if not isinstance(self.options, CarOptions):
            raise ParameterError(f"options = {self.options!r} must be a CarOptions")
        _actuator_tau(self.lqr_actuator_model, self.options)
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
        _, q, _ = sample_road(self.the_road, self.duration, self.fs)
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
    def the_road(self) -> Road:
        """The episode's road (``__post_init__`` has replaced a ``None`` by the paper's)."""
        assert self.road is not None
        return self.road

    @property
    def controller_every(self) -> int:
        """Plant steps per controller update."""
        return int(round(self.fs / self.controller_rate))

    def replace(self, **kw: Any) -> EpisodeConfig:
        """Copy with fields replaced."""
        return replace(self, **kw)


def _actuator_tau(model: Any, options: CarOptions) -> float:
    """The time constant the LQR is designed with (s): 0 for ``ideal``, the lag's for ``lag``; else raise."""
    if model not in lqr_mod.ACTUATOR_MODELS:
        raise ParameterError(f"lqr.actuator_model = {model!r} must be one of {', '.join(lqr_mod.ACTUATOR_MODELS)}")
    if model == "ideal":
        return 0.0
    if options.actuator_tau == 0.0:
        raise ParameterError("lqr.actuator_model = lag designs the LQR on the actuator's lag: it needs "
                             "vehicle.actuator_bandwidth_hz > 0")
    return options.actuator_tau


def _substeps(n: Any) -> int:
    """``n`` if it is an integer >= 1 (the nonlinear car's integration steps per plant step), else raise."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError(f"substeps = {n!r} must be an integer >= 1 (integration steps per plant step)")
    return int(n)


def rate_divides(fs: float, controller_rate: float) -> bool:
    """The controller rate divides the plant rate ``fs`` (both in Hz): a whole number >= 1 of plant steps per update."""
    ratio = fs / controller_rate
    return not (abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1)


def _hold(fs: float, controller_rate: float) -> int:
    """Plant steps per controller update; raises unless the controller rate divides the plant rate."""
    for name, v in (("plant rate", fs), ("controller_rate", controller_rate)):
        if not (np.isfinite(v) and v > 0):
            raise ParameterError(f"{name} = {v!r} Hz must be finite and > 0")
    if not rate_divides(fs, controller_rate):
        raise ParameterError(f"controller_rate = {controller_rate!r} Hz must divide the plant rate {fs!r} Hz")
    return int(round(fs / controller_rate))


@dataclass(frozen=True)
class EpisodePlan:
    """Everything an engine needs to run one episode of P designs (build it with a classmethod).

    Attributes
    ----------
    vehicle : Vehicle
    mode : "passive" or "active"
    designs : (P, 6) the designs as given (kp, cp, kf, cf, kr, cr)
    plant : (P, 6) the designs the plant simulates (a semi-active law's ``cf = cr = c_min``)
    model : FullCarModel of ``plant``
    law : the control law (its gain K filled in for ``lqr``, zero for a design whose LQR failed),
        None when passive or when the plan does not own the law (the plant's plan)
    lqr_errors : per design, why its LQR could not be designed (None: it could, or no LQR)
    fs : plant rate (Hz);  every : plant steps per controller update (zero-order hold)
    duration : episode length (s);  force_limit : actuator limit (N) or None
    limits : constraint limits and alpha of the metrics
    lqr_weights : (16,) or (P, 16) log10 LQR state weights, None without an LQR;  lqr_r : its control weight;
        lqr_actuator_model : "ideal" or "lag" (the gain then (P, 4, 20), on the states and the delivered forces)
    options : the nonlinear car's elements (every one off: the linear car);  substeps : its integration
        steps per plant step;  ``car`` (built on first use) is its :class:`~susp_ros.core.nonlinear.NonlinearCar`
    """

    vehicle: Vehicle
    mode: str
    designs: np.ndarray
    plant: np.ndarray
    model: FullCarModel
    law: ControlLaw | None
    lqr_errors: list[str | None]
    fs: float
    every: int
    duration: float
    force_limit: float | None
    limits: Limits
    lqr_weights: np.ndarray | None = None
    lqr_r: float = 1.0
    options: CarOptions = field(default_factory=CarOptions)
    substeps: int = 1
    lqr_actuator_model: str = "ideal"

    # ------------------------------------------------------------------ construction
    @classmethod
    def build(cls, vehicle: Vehicle, designs: Design | Sequence[Design] | np.ndarray, *, mode: str = "passive",
              law: str | None = "lqr", law_values: Mapping[str, Any] | None = None,
              lqr_log_weights: Any = None, lqr_r: float = 1.0, fs: float = 1000.0,
              controller_rate: float | None = None, duration: float = 10.0, force_limit: float | None = None,
              limits: Limits | None = None, plant_given: bool = False, options: CarOptions | None = None,
              substeps: int = 1, lqr_actuator_model: str = "ideal") -> EpisodePlan:
        """The plan of P designs.

        Parameters
        ----------
        vehicle : Vehicle
        designs : Design, sequence of Design or (P, 6)
        mode : "passive" or "active"
        law : the control law of an active episode (:data:`~susp_ros.core.control.LAWS`), or None for a
            plan without a law (the plant's: it applies the forces it is sent)
        law_values : the law's parameters, each one value or one per design (the rest: defaults)
        lqr_log_weights : (16,) or (P, 16) log10 LQR state weights (default :func:`~susp_ros.core.lqr.log_weights`)
        lqr_r : LQR control weight
        fs : plant rate (Hz);  controller_rate : controller rate (Hz) dividing ``fs`` (default ``fs``)
        duration : episode length (s);  force_limit : actuator limit (N) or None
        limits : constraint limits (default :class:`~susp_ros.core.metrics.Limits`)
        plant_given : the designs are already the plant's: a semi-active law checks that their
            dampers are its ``c_min`` instead of replacing them (the controller node)
        options : the nonlinear car's elements (default: every one off);  substeps : its integration steps
            per plant step
        lqr_actuator_model : "ideal" or "lag" (the LQR designed on the options' actuator lag)

        Raises
        ------
        ParameterError
            An unknown mode or law, a bad law value, a controller rate that does not divide ``fs``,
            or (``plant_given``) a plant whose dampers are not the semi-active law's ``c_min``.
        """
        if mode not in MODES:
            raise ParameterError(f"mode = {mode!r} must be one of {', '.join(MODES)}")
        every = _hold(float(fs), float(fs if controller_rate is None else controller_rate))
        x = design_matrix(designs if not isinstance(designs, Design) else [designs])
        P = x.shape[0]
        ctl: ControlLaw | None = None
        plant = x
        if mode == "active" and law is not None:
            vals = dict(law_values or {})
            # the LQR's gain is designed below, on the plant's model
            ctl = make_law(law, vehicle, P, vals, lqr_gain=np.zeros((P, 4, 16)) if law == "lqr" else None)
            plant = ctl.plant_designs(x)
            if plant_given and not np.array_equal(plant, x):
                p = ctl.params
                raise ParameterError(
                    f"{law} replaces the suspension dampers: the plant's cf ({x[0, 3]:g}) and cr ({x[0, 5]:g}) "
                    f"must equal {law}.c_min ({float(p['c_min'][0]):g} N s/m)")
        model = build_model(vehicle, plant)
        errors: list[str | None] = [None] * P
        weights = None
        opts = CarOptions() if options is None else options
        tau = _actuator_tau(lqr_actuator_model, opts)
        if ctl is not None and ctl.name == "lqr":
            weights = np.asarray(lqr_mod.log_weights() if lqr_log_weights is None else lqr_log_weights)
            K, errors = lqr_mod.lqr_gains(model.A, model.G, weights, lqr_r, tau=tau)
            failed = np.array([e is not None for e in errors])
            ctl = replace(ctl, K=np.where(failed[:, None, None], 0.0, K))
        return cls(vehicle=vehicle, mode=mode, designs=x, plant=plant, model=model, law=ctl, lqr_errors=errors,
                   fs=float(fs), every=every, duration=float(duration), force_limit=force_limit,
                   limits=limits if limits is not None else Limits(), lqr_weights=weights, lqr_r=float(lqr_r),
                   options=opts, substeps=_substeps(substeps), lqr_actuator_model=lqr_actuator_model)

    def rebuilt(self, idx: Any = None, designs: np.ndarray | None = None) -> EpisodePlan:
        """The plan built afresh (model, LQR, discretisation) for the designs ``idx`` only, or for other
        ``designs`` (P', 6) under the same law (one value of each law parameter), rates and limits."""
        ix = np.arange(self.size)[slice(None) if idx is None else idx]
        x = self.plant[ix] if designs is None else np.atleast_2d(designs)
        vals: dict[str, Any] = {}
        if self.law is not None:
            vals = {k: (v[ix] if designs is None else v[ix[0]]) for k, v in self.law.params.items()}
        w = self.lqr_weights
        if w is not None and w.ndim == 2:
            w = w[ix] if designs is None else w[ix[0]]
        return EpisodePlan.build(self.vehicle, x, mode=self.mode, law=None if self.law is None else self.law.name,
                                 law_values=vals, lqr_log_weights=w, lqr_r=self.lqr_r, fs=self.fs,
                                 controller_rate=self.fs / self.every, duration=self.duration,
                                 force_limit=self.force_limit, limits=self.limits, options=self.options,
                                 substeps=self.substeps, lqr_actuator_model=self.lqr_actuator_model)

    @classmethod
    def from_config(cls, cfg: EpisodeConfig, designs: Design | Sequence[Design] | np.ndarray, *,
                    lqr_log_weights: Any = None, law_values: Mapping[str, Any] | None = None) -> EpisodePlan:
        """The plan of an :class:`EpisodeConfig` for P designs.

        ``lqr_log_weights`` (P, 16) and ``law_values`` (name -> one value or (P,)) override the
        configuration's per design (the optimisers' candidates).
        """
        vals: dict[str, Any] = dict(cfg.controller_params)
        vals.update(law_values or {})
        return cls.build(cfg.vehicle, designs, mode=cfg.mode, law=cfg.controller, law_values=vals,
                         lqr_log_weights=cfg.lqr_log_weights if lqr_log_weights is None else lqr_log_weights,
                         lqr_r=cfg.lqr_r, fs=cfg.fs, controller_rate=cfg.controller_rate, duration=cfg.duration,
                         force_limit=cfg.force_limit, limits=cfg.limits, options=cfg.options,
                         substeps=cfg.substeps, lqr_actuator_model=cfg.lqr_actuator_model)

    @classmethod
    def for_plant(cls, vehicle: Vehicle, design: Design, mode: str, rate: float, duration: float, *,
                  limits: Limits | None = None, options: CarOptions | None = None) -> EpisodePlan:
        """The plant's plan of a graph episode: its own design, no law (it applies the forces it is sent),
        the nonlinear car's ``options`` (default: every element off).

        ``iso_metrics`` builds the same plan (with its constraint ``limits``) for the output rows and
        the model of its metrics.
        """
        return cls.build(vehicle, [design], mode=mode, law=None, fs=rate, duration=duration, limits=limits,
                         options=options)

    @classmethod
    def for_controller(cls, vehicle: Vehicle, design: Design, law: str, law_values: Mapping[str, Any], *,
                       lqr_log_weights: Any = None, lqr_r: float = 1.0, plant_rate: float = 1000.0,
                       controller_rate: float | None = None, duration: float = 10.0,
                       force_limit: float | None = None, options: CarOptions | None = None,
                       lqr_actuator_model: str = "ideal") -> EpisodePlan:
        """The controller node's plan: ``law`` for the plant's ``design``; raises if it cannot be built.

        ``options`` are the plant's (the reset's): the LQR designed on the actuator's lag
        (``lqr_actuator_model`` = "lag") takes its bandwidth from them.

        Raises
        ------
        LQRDesignError
            The LQR of the plant's design cannot be designed.
        ParameterError
            As :meth:`build` with ``plant_given`` (a semi-active law on a plant without ``c_min`` dampers).
        """
        plan = cls.build(vehicle, [design], mode="active", law=law, law_values=law_values,
                         lqr_log_weights=lqr_log_weights, lqr_r=lqr_r, fs=plant_rate, controller_rate=controller_rate,
                         duration=duration, force_limit=force_limit, plant_given=True, options=options,
                         lqr_actuator_model=lqr_actuator_model)
        plan.require_gains()
        return plan

    # ------------------------------------------------------------------ what the engines ask
    @property
    def size(self) -> int:
        """Number of designs P."""
        return int(self.designs.shape[0])

    @property
    def n_steps(self) -> int:
        """Plant steps of the episode."""
        return int(round(self.duration * self.fs))

    @property
    def dt(self) -> float:
        """Plant step (s)."""
        return 1.0 / self.fs

    @functools.cached_property
    def disc(self) -> DiscreteModel:
        """The model discretised exactly at the plant step (FOH road, road rate included; ZOH force)."""
        return discretize_model(self.model, 1.0 / self.fs)

    @functools.cached_property
    def car(self) -> NonlinearCar:
        """The nonlinear car of the plant's designs at the plant step (:mod:`~susp_ros.core.nonlinear`),
        built on first use: the engine of an episode with an element on or a nonlinear law."""
        return NonlinearCar(self.model, self.options, self.dt, self.substeps)

    @property
    def K(self) -> np.ndarray | None:
        """(P, 4, 16) gain of a linear law (``F = -K x``; (P, 4, 20) for an LQR designed on the actuator's lag,
        on the states and the delivered forces), None when passive or nonlinear."""
        return self.law.K if self.law is not None and self.law.linear else None

    @property
    def nonlinear(self) -> Any:
        """The force law ``x (P, 16) -> F (P, 4)`` of a nonlinear law (``semi_skyhook``), else None."""
        return self.law.force if self.law is not None and not self.law.linear else None

    @property
    def lqr_failed(self) -> np.ndarray:
        """(P,) bool: the design's LQR could not be designed (it runs with a zero gain, reported failed)."""
        return np.array([e is not None for e in self.lqr_errors], dtype=bool)

    @property
    def lti(self) -> bool:
        """True when the closed loop is linear time-invariant at the plant rate (the modal paths apply)."""
        return self.every == 1 and self.force_limit is None and self.nonlinear is None and self.options.linear

    def static_load_reasons(self) -> list[str | None]:
        """Per design, why it is refused because its static wheel loads are not all positive (or do not
        carry the car's weight: an ill-posed equilibrium), else None."""
        loads = static_wheel_loads(self.model)
        v = self.vehicle
        weight = _G * (v.mp + v.m + 2.0 * v.m_front + 2.0 * v.m_rear)
        out: list[str | None] = []
        for w in loads:
            if np.all(np.isfinite(w)) and np.all(w > 0.0):
                out.append(None if abs(float(w.sum()) - weight) <= 1e-6 * weight else
                           f"refused: the static wheel loads sum to {w.sum():.6g} N, not the car's weight "
                           f"{weight:.6g} N: the design's springs leave the static equilibrium ill-posed")
                continue
            i = int(np.argmin(np.where(np.isfinite(w), w, -np.inf)))
            out.append(f"refused: the static load of wheel {WHEELS[i]} is {w[i]:.4g} N, not positive: this "
                       "design's springs cannot hold the car up at its ride height")
        return out

    def growth_reasons(self) -> list[str | None]:
        """Per design, why its response grows (an unstable closed loop of a linear episode), else None.

        For a linear car under a linear law without force limit the episode is the linear recursion
        ``x[k + e] = M x[k] + (road terms)`` over one controller period ``e``: it grows from any
        excitation (round-off included) when the spectral radius of ``M`` exceeds 1.  Other episodes
        are decided by their finiteness alone; a design whose LQR failed has its own reason.
        """
        K = self.K
        out: list[str | None] = [None] * self.size
        if K is None or self.force_limit is not None or not self.options.linear or self.nonlinear is not None:
            return out
        d = self.disc
        Pe = np.broadcast_to(np.eye(d.Phi.shape[1]), d.Phi.shape).copy()
        S = np.zeros_like(d.Phi)
        for _ in range(self.every):
            S += Pe
            Pe = d.Phi @ Pe
        with np.errstate(all="ignore"):
            M = Pe - S @ d.Gd @ K
            fin = np.all(np.isfinite(M), axis=(1, 2))
            rho = np.full(self.size, np.inf)
            if fin.any():
                rho[fin] = np.abs(np.linalg.eigvals(M[fin])).max(axis=1)
        for p in np.where(rho > 1.0 + 1e-9)[0]:
            if self.lqr_errors[p] is not None:
                continue
            if not fin[p]:
                out[p] = "the closed loop is not finite (the law's gain overflows): the episode diverged"
                continue
            per_s = np.log(rho[p]) * self.fs / self.every
            out[p] = (f"the closed loop is unstable at the controller rate (spectral radius {rho[p]:.6g} per "
                      f"update: the response grows as exp({per_s:.3g} t)); the episode diverged")
        return out

    def require_gains(self) -> None:
        """Raise :class:`~susp_ros.errors.LQRDesignError` with the first design's LQR failure, if any."""
        for e in self.lqr_errors:
            if e is not None:
                raise LQRDesignError(e)

    def linear_gain(self) -> np.ndarray | None:
        """The gain of the frequency domain's closed loop ``F = -K x`` (None: passive).

        Raises
        ------
        ParameterError
            The law is nonlinear (``semi_skyhook``): it has no frequency response; or the LQR was
            designed on the actuator's lag (its gain needs the lag's states).
        """
        if self.nonlinear is not None:
            assert self.law is not None
            raise ParameterError(f"the frequency domain needs a linear law; {self.law.name} is not "
                                 "(its damping depends on the sign of the motion)")
        K = self.K
        if K is not None and K.shape[2] != 16:
            raise ParameterError("the frequency domain's car has no actuator states: it takes the LQR designed on "
                                 "the ideal actuator (lqr.actuator_model = ideal), not on the lag")
        return K

    def controllers(self) -> list[LawDescription | None] | None:
        """Per design ``{"name", "params"}`` of the law (an active episode), else None."""
        if self.mode != "active":
            return None
        if self.law is None:
            return [None] * self.size
        if self.law.params:
            return [self.law.describe(p) for p in range(self.law.size)]
        return [{"name": self.law.name, "params": {}}] * self.size

    def plant_designs(self, designs: np.ndarray) -> np.ndarray:
        """Other designs (P, 6) as this plan's plant would simulate them (a semi-active law's dampers)."""
        return designs if self.law is None else self.law.plant_designs(designs)

    def subset(self, idx: Any) -> EpisodePlan:
        """The plan of the designs ``idx`` (an index array or slice) only, with the same law and rates."""
        ix = np.arange(self.size)[idx]
        m = self.model
        model = replace(m, K=m.K[ix], C=m.C[ix], A=m.A[ix], designs=m.designs[ix])
        law = self.law
        if law is not None:
            law = replace(law, params={k: v[ix] for k, v in law.params.items()},
                          K=None if law.K is None else law.K[ix])
        w = self.lqr_weights
        out = replace(self, designs=self.designs[ix], plant=self.plant[ix], model=model, law=law,
                      lqr_errors=[self.lqr_errors[i] for i in ix],
                      lqr_weights=w[ix] if w is not None and w.ndim == 2 else w)
        if "disc" in self.__dict__:  # already discretised: take the rows, do not discretise again
            d = self.disc
            out.__dict__["disc"] = DiscreteModel(Phi=d.Phi[ix], Bq0=d.Bq0[ix], Bq1=d.Bq1[ix], Gd=d.Gd[ix], dt=d.dt)
        return out

    def output_rows(self, rows: Sequence[int | str] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Cx (P, r, 16), Dq (P, r, 4), Df (P, r, 4)`` of ``y = Cx x + Dq Q + Df F`` for the output
        ``rows`` (indices or names of :data:`~susp_ros.core.model.OUTPUT_NAMES`; default every output)."""
        Cx, Dq, Df = self._outputs
        if rows is None:
            return Cx, Dq, Df
        r = [OUT[n] if isinstance(n, str) else int(n) for n in rows]
        return Cx[:, r], Dq[:, r], Df[:, r]

    @functools.cached_property
    def _outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return output_matrices(self.model)

    def controller(self) -> Controller:
        """The stepper's controller: the law held for ``every`` steps and clipped to the force limit."""
        return Controller(K=self.K, every=self.every, limit=self.force_limit, law=self.nonlinear)

    def stepper(self, x0: np.ndarray | None = None) -> Stepper:
        """A one-step plant update of the P designs from ``x0`` (default: rest)."""
        return Stepper(self.disc, x0)

    def closed_loop(self, outputs: Sequence[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The frequency domain's state space from the road to ``outputs`` under the plan's linear law
        (:func:`~susp_ros.core.frequency.closed_loop`, road rate included)."""
        from .frequency import closed_loop
        return closed_loop(self.model, self.linear_gain(), outputs)
