"""The plant's lockstep episode with the nonlinear car: every element on, stepped one plant step at a time.

Oracles: the batch evaluator's nonlinear car (:func:`~susp_ros.core.nonlinear.nonlinear_response`, the
compiled stepper over the whole episode with the law in the loop): the same episode stepped through the
machine, its inputs fed as the graph's nodes feed them, gives the same states (bit for bit when passive:
the same kernel and the same inputs; to round-off with a controller outside, whose product ``-K x`` is
numpy's, not the kernel's loop).  The streamed watch of the ``iso_metrics`` node (states in blocks of any
size) gives the batch evaluator's contact, travel and tyre load, bit for bit.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_lockstep import drive, of

from susp_ros.core.evaluate import EpisodeConfig, EpisodeWatch, evaluate_one
from susp_ros.core.metrics import NEEDED_OUTPUTS, EpisodeAccumulator
from susp_ros.core.model import OUT
from susp_ros.core.nonlinear import CarOptions, CarStepper, corrected_outputs, load_curve, nonlinear_response
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.plan import EpisodePlan
from susp_ros.core.road import Bump, sample_road
from susp_ros.core.simulate import Controller
from susp_ros.episode import (
    EpisodeSettings,
    LockstepEpisode,
    LockstepPlant,
    NonlinearLockstepPlant,
    PublishState,
    build_plant,
)

ROOT = Path(__file__).resolve().parents[2]
PASSIVE = PAPER_DESIGNS["paper-ga-passive"]
ACTIVE = PAPER_DESIGNS["paper-ga-active"]
#: a 12 cm bump at 20 m/s under the left wheels: the wheels lift off, the stops are reached
BUMP = Bump(height=0.12, length=0.5, speed=20.0, start_time=0.05, right_delay=0.05)


DAMPER = ROOT / "config" / "damper_asymmetric.csv"


def every_element_on() -> CarOptions:
    return CarOptions(tyre_liftoff=True, bump_stop_clearance_front=0.02, bump_stop_k_front=5e4,
                      bump_stop_k3_front=1e8, bump_stop_clearance_rear=0.03, bump_stop_k_rear=4e4,
                      rebound_stop_clearance_front=0.03, rebound_stop_k_front=5e4, rebound_stop_k_rear=5e4,
                      rebound_stop_k3_rear=1e8, damper_curve_front=load_curve(DAMPER),
                      damper_curve_rear=load_curve(DAMPER),
                      spring_curve_front=_progressive(), actuator_bandwidth_hz=15.0, actuator_rate_limit=2e5)


def _progressive() -> Any:
    from susp_ros.core.nonlinear import Curve

    return Curve((-0.1, -0.03, 0.0, 0.03, 0.1), (-0.14, -0.033, 0.0, 0.03, 0.09), source="progressive")


def _episode(mode: str, options: CarOptions, duration: float, design: Any) -> LockstepEpisode:
    s = EpisodeSettings(episode_id=7, duration=duration, rate=1000.0, mode=mode)
    return LockstepEpisode(build_plant(Vehicle(), design, s.rate, mode, duration, options), s)


def _bump(duration: float) -> np.ndarray:
    _, q, _ = sample_road(BUMP, duration, 1000.0)
    return q


def _reference(design: Any, options: CarOptions, q: np.ndarray, law: Any = None) -> tuple[np.ndarray, ...]:
    """States, delivered forces and element forces of the whole episode from the batch's compiled stepper."""
    plan = EpisodePlan.for_plant(Vehicle(), design, "passive", 1000.0, (q.shape[0] - 1) / 1000.0, options=options)
    xs, fs, fcs = [], [], []

    def take(k0: int, X: np.ndarray, F: np.ndarray, Fc: np.ndarray) -> None:
        xs.append(X[0].copy())
        fs.append(F[0].copy())
        fcs.append(Fc[0].copy())

    nonlinear_response(plan.car, q, take, law, block=97, parallel=False)
    return tuple(np.concatenate(a, axis=1).T for a in (xs, fs, fcs))


def test_linear_plant_unchanged_when_every_element_is_off():
    assert isinstance(build_plant(Vehicle(), PASSIVE, 1000.0), LockstepPlant)
    assert isinstance(build_plant(Vehicle(), PASSIVE, 1000.0, options=CarOptions()), LockstepPlant)
    assert isinstance(build_plant(Vehicle(), PASSIVE, 1000.0, options=every_element_on()), NonlinearLockstepPlant)


def test_passive_car_with_every_element_equals_the_batch_stepper_bit_for_bit():
    opts = every_element_on()
    q = _bump(0.8)
    acts = drive(_episode("passive", opts, 0.8, PASSIVE), q)
    st = of(acts, PublishState)
    assert [a.step for a in st] == list(range(len(q)))
    X, F, Fc = _reference(PASSIVE, opts, q)
    np.testing.assert_array_equal(np.array([a.x for a in st]), X)
    np.testing.assert_array_equal(np.array([a.element_force for a in st]), Fc)
    assert np.any(Fc != 0.0), "the curves and stops never acted: the test road is too gentle"
    y = np.array([a.y for a in st])
    np.testing.assert_array_equal(y[:, [OUT[f"force_{i}"] for i in range(1, 5)]], F)


def test_active_car_through_the_actuator_lag_and_rate_limit_equals_the_batch_stepper():
    """The controller outside (its commands answering the published states, held by the machine) against the
    law inside the kernel: the delivered force is the actuator's, not the command."""
    opts = every_element_on()
    q = _bump(0.5)
    plan = EpisodePlan.build(Vehicle(), [ACTIVE], mode="active", law="lqr", duration=0.5)
    ctrl = Controller(K=plan.K, every=2, limit=2500.0)
    acts = drive(_episode("active", opts, 0.5, ACTIVE), q, ctrl)
    st = of(acts, PublishState)
    assert len(st) == len(q)
    car = EpisodePlan.for_plant(Vehicle(), ACTIVE, "active", 1000.0, 0.5, options=opts).car
    xs, fs = [], []
    nonlinear_response(car, q, lambda k0, X, F, Fc: (xs.append(X[0].copy()), fs.append(F[0].copy())), plan.K,
                       every=2, limit=2500.0, parallel=False)
    X, F = np.concatenate(xs, axis=1).T, np.concatenate(fs, axis=1).T
    x = np.array([a.x for a in st])
    np.testing.assert_allclose(x, X, rtol=1e-9, atol=1e-12 * np.abs(X).max())
    f = np.array([a.y for a in st])[:, [OUT[f"force_{i}"] for i in range(1, 5)]]
    np.testing.assert_allclose(f, F, rtol=1e-9, atol=1e-9 * np.abs(F).max())
    assert np.abs(np.diff(F, axis=0)).max() <= 2e5 * 1e-3 * (1 + 1e-9), "the rate limit did not hold"


def test_car_stepper_refuses_a_step_beyond_its_episode():
    from susp_ros.errors import ParameterError

    plan = EpisodePlan.for_plant(Vehicle(), PASSIVE, "passive", 1000.0, 0.002, options=every_element_on())
    s = CarStepper(plan.car, plan.n_steps)
    s.step(np.zeros(4), np.zeros(4), np.zeros(4))
    s.step(np.zeros(4), np.zeros(4), np.zeros(4))
    with pytest.raises(ParameterError, match="beyond"):
        s.step(np.zeros(4), np.zeros(4), np.zeros(4))


@pytest.mark.parametrize("block", [1, 7, 100, 5000])
def test_streamed_watch_equals_the_batch_evaluators(block):
    """What iso_metrics computes from the published states, in its blocks, against ``evaluate``'s result."""
    opts = every_element_on()
    cfg = EpisodeConfig(road=BUMP, duration=1.0, options=opts)
    ref = evaluate_one(PASSIVE, cfg)
    assert sum(ref["liftoffs"]) > 0 and ref["validity"] == [] and max(ref["travel_beyond_stops"]) > 0
    q = _bump(1.0)
    X, F, Fc = _reference(PASSIVE, opts, q)
    plan = EpisodePlan.for_plant(Vehicle(), PASSIVE, "passive", 1000.0, 1.0, options=opts)
    watch = EpisodeWatch(plan, track_contact=True)
    acc = EpisodeAccumulator(1, 1000.0)
    Cx, Dq, Df = plan.output_rows(NEEDED_OUTPUTS)
    for k0 in range(0, len(q), block):
        sl = slice(k0, k0 + block)
        Xb, Fb, Fcb = X[sl].T[None], F[sl].T[None], Fc[sl].T[None]
        acc.update(corrected_outputs(Cx, Dq, Df, np.array(acc.force_rows), Xb, q[sl].T, Fb, Fcb))
        watch.stream(k0, Xb, q[sl], Fb, Fcb)
    watch.end()
    res = acc.result(plan.model, plan.limits)
    res.update(watch.results(res, res["ok"]))
    for k in ("time_airborne", "liftoffs", "gap_max", "travel_beyond_stops", "tyre_load_ratio_max"):
        np.testing.assert_array_equal(res[k][0], ref[k], err_msg=k)
    np.testing.assert_array_equal(res["first_liftoff_t"][0], [np.nan if v is None else v
                                                              for v in ref["first_liftoff_t"]])
    assert list(res["validity"][0]) == ref["validity"]
    assert res["seat_wrms"][0] == pytest.approx(ref["seat_wrms"], rel=1e-12)


def test_streamed_watch_of_a_linear_car_says_what_the_batch_says():
    """Every element off: the linear tyre pulls the wheel down; the watch of the linear plant's states gives the
    batch evaluator's validity line and contact (its rerun of the flagged design through the car's stepper)."""
    cfg = EpisodeConfig(road=BUMP, duration=1.0)
    ref = evaluate_one(PASSIVE, cfg)
    assert ref["validity"] and "would lift off" in ref["validity"][0]
    acts = drive(_episode("passive", CarOptions(), 1.0, PASSIVE), _bump(1.0))
    st = of(acts, PublishState)
    q = _bump(1.0)
    X = np.array([a.x for a in st]).T[None]
    F = np.array([a.y for a in st])[:, [OUT[f"force_{i}"] for i in range(1, 5)]].T[None]
    plan = EpisodePlan.for_plant(Vehicle(), PASSIVE, "passive", 1000.0, 1.0)
    watch = EpisodeWatch(plan, track_contact=True)
    acc = EpisodeAccumulator(1, 1000.0)
    Cx, Dq, Df = plan.output_rows(NEEDED_OUTPUTS)
    acc.update(Cx @ X + Dq @ q.T[None] + Df @ F)
    watch.stream(0, X, q, F, np.zeros_like(F))
    watch.end()
    res = acc.result(plan.model, plan.limits)
    res.update(watch.results(res, res["ok"]))
    for k in ("time_airborne", "liftoffs", "gap_max", "first_liftoff_t"):
        np.testing.assert_allclose(res[k][0], [np.nan if v is None else v for v in ref[k]], rtol=1e-9, atol=1e-12,
                                   err_msg=k)
    assert list(res["validity"][0]) == ref["validity"]
