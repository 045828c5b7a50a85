"""The nonlinear car in the episode plan and the batch evaluator; validity flags; failed and degenerate episodes.

Oracles we did not write here: the core's own pieces called directly (``build_model``,
``NonlinearCar``, ``nonlinear_response``), the numpy reference stepper of ``core.simulate`` (a
different engine from the compiled one the evaluator uses), linearity of the linear car (a bump
1e8 times as high gives 1e8 times the response), Newton's statics (the wheel loads sum to the
weight) and the growth of the numpy stepper's own states.
"""
from __future__ import annotations

import numpy as np
import pytest

from susp_ros.core.control import make_law
from susp_ros.core.discretize import discretize_model
from susp_ros.core.evaluate import EPISODE_KEYS, EpisodeConfig, evaluate, evaluate_one, validity_lines
from susp_ros.core.lqr import log_weights
from susp_ros.core.metrics import FAILED_OBJECTIVE, static_wheel_loads
from susp_ros.core.model import build_model
from susp_ros.core.nonlinear import CarOptions, NonlinearCar, nonlinear_metrics, nonlinear_response
from susp_ros.core.params import PAPER_DESIGNS, Vehicle, design_matrix
from susp_ros.core.plan import EpisodePlan
from susp_ros.core.road import Bump, sample_road
from susp_ros.core.simulate import Controller, stepper_response
from susp_ros.errors import ParameterError

GA_P = PAPER_DESIGNS["paper-ga-passive"]
GA_A = PAPER_DESIGNS["paper-ga-active"]
V = Vehicle()
G = 9.80665
#: a 12 cm bump at 20 m/s under the left wheels: the paper's GA passive car lifts its wheels off
BUMP = Bump(height=0.12, length=0.5, speed=20.0, start_time=0.1, right_delay=0.05)
ON = CarOptions(tyre_liftoff=True, bump_stop_k_front=5e4, bump_stop_k3_front=1e8, bump_stop_clearance_front=0.03,
                rebound_stop_k_rear=5e4, actuator_bandwidth_hz=10.0)


def _metric_keys(r):
    return [k for k in r if isinstance(r[k], float) and k not in ("objective",)]


# ---------------------------------------------------------------------------
# the options in the config and the plan
# ---------------------------------------------------------------------------
def test_every_element_off_by_default_and_the_plan_is_linear():
    cfg = EpisodeConfig()
    assert cfg.options == CarOptions() and cfg.options.linear and cfg.substeps == 1
    plan = EpisodePlan.from_config(cfg, [GA_P])
    assert plan.lti and plan.options.linear
    on = EpisodePlan.from_config(cfg.replace(options=CarOptions(tyre_liftoff=True)), [GA_P])
    assert not on.lti  # the modal paths refuse it
    with pytest.raises(ParameterError, match="modal method"):
        evaluate([GA_P], cfg.replace(options=CarOptions(tyre_liftoff=True), duration=1.0), method="modal")
    for bad in (0, 1.5, True):
        with pytest.raises(ParameterError, match="substeps"):
            EpisodeConfig(substeps=bad)


@pytest.mark.parametrize("mode", ["passive", "active"])
def test_an_element_on_runs_the_nonlinear_car_built_from_the_core_pieces(mode):
    """evaluate with elements on == NonlinearCar(build_model(...)) stepped and accumulated directly."""
    cfg = EpisodeConfig(road=BUMP, duration=1.5, mode=mode, controller="skyhook", controller_rate=500.0,
                        force_limit=800.0, options=ON, substeps=2)
    x = design_matrix([GA_P, GA_A])
    r = evaluate(x, cfg)
    _, q, _ = sample_road(BUMP, 1.5, 1000.0)
    m = build_model(V, x)
    law = make_law("skyhook", V, 2, {}).K if mode == "active" else None
    acc, contact = nonlinear_metrics(NonlinearCar(m, ON, 1e-3, 2), q, law, every=2 if mode == "active" else 1,
                                     limit=800.0 if mode == "active" else None)
    ref = acc.result(m)
    for k in ("seat_wrms", "seat_vdv", "body_acc_max", "seat_jerk_max"):
        np.testing.assert_array_equal(r.metrics[k], ref[k], err_msg=k)
    np.testing.assert_array_equal(r.metrics["travel_max"], ref["travel_max"])
    np.testing.assert_array_equal(r.metrics["time_airborne"], contact.time_airborne)
    assert r.metrics["time_airborne"].max() > 0.0  # the road really lifts a wheel off
    assert r.errors == [None, None]


def test_with_lift_off_the_tyre_load_ratio_is_the_contact_forces():
    """A wheel in the air carries nothing: the dynamic-to-static ratio saturates at exactly 1 on the unloading
    side; the value equals max |N - W| / W of the contact force computed here from the recorded states."""
    opts = CarOptions(tyre_liftoff=True)
    cfg = EpisodeConfig(road=BUMP, duration=1.5, options=opts)
    r = evaluate([GA_P], cfg)
    _, q, _ = sample_road(BUMP, 1.5, 1000.0)
    m = build_model(V, [GA_P])
    X = []
    nonlinear_response(NonlinearCar(m, opts, 1e-3), q, lambda k0, x, f, fc: X.append(x.copy()))
    x = np.concatenate(X, axis=2)[0]
    W = static_wheel_loads(m)[0]
    iz = NonlinearCar(m, opts, 1e-3).iw
    d = x[iz] - q.T
    n = np.where(d * V.kt > W[:, None], 0.0, W[:, None] - V.kt * d)  # ct = 0 in the paper's car
    want = (np.abs(n - W[:, None]) / W[:, None]).max(axis=1)
    np.testing.assert_allclose(r.metrics["tyre_load_ratio_max"][0], want, rtol=1e-12)
    flew = r.metrics["time_airborne"][0] > 0
    assert flew.any() and np.all(want[flew] >= 1.0 - 1e-12)
    # the linear car's ratio on the same road exceeds 1 (the tyre "pulls"): it is not the same number
    lin = evaluate([GA_P], cfg.replace(options=CarOptions()))
    assert lin.metrics["tyre_load_ratio_max"][0][flew].min() > 1.0


def test_semi_skyhook_through_the_compiled_stepper_is_the_numpy_steppers_to_1e_10():
    from susp_ros.core.road import ISO8608Road

    cfg = EpisodeConfig(mode="active", controller="semi_skyhook", road=ISO8608Road("D", 25.0), duration=3.0)
    x = design_matrix(list(PAPER_DESIGNS.values()))
    a, b = evaluate(x, cfg), evaluate(x, cfg, method="stepper")
    for k in ("seat_wrms", "seat_vdv", "seat_mtvv", "seat_acc_max", "travel_max", "actuator_force_rms", "objective"):
        scale = np.abs(b.metrics[k]).max()
        assert np.abs(a.metrics[k] - b.metrics[k]).max() <= 1e-10 * scale, k


# ---------------------------------------------------------------------------
# validity flags of a linear episode, against the numpy reference stepper
# ---------------------------------------------------------------------------
def _reference_states(design, road, duration):
    m = build_model(V, [design])
    _, q, _ = sample_road(road, duration, 1000.0)
    X = np.concatenate([b[1] for b in stepper_response(discretize_model(m, 1e-3), q, Controller())], axis=2)[0]
    return m, q, X


def test_a_linear_episode_says_when_its_tyre_would_have_pulled_the_wheel_down():
    r = evaluate_one(GA_P, EpisodeConfig(road=BUMP, duration=1.5))
    m, q, X = _reference_states(GA_P, BUMP, 1.5)
    gap = X[NonlinearCar(m, CarOptions(), 1e-3).iw].T - q - (static_wheel_loads(m)[0] / V.kt)
    want = []
    for i in range(4):
        k = int(np.argmax(gap[:, i] > 0)) if np.any(gap[:, i] > 0) else None
        want.append(None if k is None else (k - 1) * 1e-3 + 1e-3 * (-gap[k - 1, i]) / (gap[k, i] - gap[k - 1, i]))
    assert any(w is not None for w in want)
    for got, w in zip(r["first_liftoff_t"], want, strict=True):
        assert (got is None) == (w is None) and (w is None or abs(got - w) < 1e-9)
    line = next(v for v in r["validity"] if "lift off" in v)
    i = next(i for i, w in enumerate(want) if w is not None)
    assert line.startswith(f"linear model invalid: wheel {['FL', 'RL', 'FR', 'RR'][i]} would lift off at t = "
                           f"{want[i]:.3g} s") and "vehicle.tyre_liftoff" in line
    assert r["error"] is None and r["liftoffs"][i] >= 1 and r["gap_max"][i] > 0


def test_travel_beyond_a_stop_clearance_is_flagged_with_the_option_that_models_it():
    cfg = EpisodeConfig(road=BUMP, duration=1.5, options=CarOptions(bump_stop_clearance_front=0.01,
                                                                     rebound_stop_clearance_rear=0.5))
    r = evaluate_one(GA_P, cfg)
    m, q, X = _reference_states(GA_P, BUMP, 1.5)
    s = NonlinearCar(m, CarOptions(), 1e-3).Cs @ X  # suspension extension per corner
    bump = -s.min(axis=1)
    assert bump[0] > 0.01  # the front left corner passes 1 cm of bump
    line = next(v for v in r["validity"] if v.startswith("linear model invalid: bump travel"))
    assert f"FL {bump[0]:.3g} m" in line and "vehicle.bump_stop_k_front" in line
    # a stop that is on models it: no line for that corner's end, and the car is nonlinear
    on = evaluate_one(GA_P, cfg.replace(options=CarOptions(bump_stop_clearance_front=0.01, bump_stop_k_front=1e5,
                                                           rebound_stop_clearance_rear=0.5)))
    assert not any("bump_stop_k_front" in v for v in on["validity"])


def test_a_quiet_episode_is_valid_and_its_contact_keys_say_so():
    r = evaluate_one(GA_P, EpisodeConfig(duration=2.0))  # the paper's road: gentle
    assert r["validity"] == [] and r["time_airborne"] == [0.0] * 4 and r["first_liftoff_t"] == [None] * 4
    assert set(EPISODE_KEYS) <= set(r)


def test_validity_lines_name_each_wheel_once_per_phenomenon():
    stops = CarOptions().stops()
    lines = validity_lines(True, False, stops, np.array([1.234, np.nan, 0.5, np.nan]),
                           np.array([[-0.09, 0.0], [0.0, 0.2], [0.0, 0.0], [0.0, 0.0]]))
    assert lines[0] == ("linear model invalid: wheel FL would lift off at t = 1.23 s, FR would lift off at t = 0.5 s "
                        "(the tyre pulled the wheel down; vehicle.tyre_liftoff models lift-off)")
    assert "bump travel" in lines[1] and "FL 0.09 m" in lines[1] and "vehicle.bump_stop_k_front" in lines[1]
    assert "rebound travel" in lines[2] and "RL 0.2 m" in lines[2] and "vehicle.rebound_stop_k_rear" in lines[2]
    assert validity_lines(True, True, stops, np.array([1.0, np.nan, np.nan, np.nan]), np.zeros((4, 2))) == []


# ---------------------------------------------------------------------------
# failed and degenerate episodes (the core's side; tests/test_eval_failures.py runs them through susp eval)
# ---------------------------------------------------------------------------
def test_a_finite_response_however_large_is_computed_linear_in_the_bump():
    """No fixed threshold: a 1e7 m bump's response (which the old 1e8 threshold called diverged, reporting
    zeros) is 1e9 times that of a 1 cm one, as the linear car's must be."""
    small = evaluate_one(GA_P, EpisodeConfig(road=Bump(height=0.01, length=0.5, start_time=0.1), duration=1.5))
    big = evaluate_one(GA_P, EpisodeConfig(road=Bump(height=1e7, length=0.5, start_time=0.1), duration=1.5))
    assert big["error"] is None and big["seat_acc_max"] > 1e8
    for k in ("seat_acc_max", "seat_wrms", "body_acc_max", "seat_jerk_max", "seat_vdv"):
        assert big[k] == pytest.approx(1e9 * small[k], rel=1e-9), k


@pytest.mark.parametrize("lqr", [{"lqr_r": 1e-12},
                                 {"lqr_log_weights": tuple(log_weights({g: 16.0 for g in ("seat_disp", "body_vel",
                                                                                            "roll", "pitch")}))}])
def test_an_unstable_sampled_lqr_is_a_failed_episode_and_its_states_do_grow(lqr):
    cfg = EpisodeConfig(mode="active", duration=1.0, **lqr)
    r = evaluate([GA_A], cfg)
    assert "unstable" in r.errors[0] and "diverged" in r.errors[0]
    assert r.metrics["objective"][0] == FAILED_OBJECTIVE and not r.metrics["feasible"][0]
    # the oracle: the numpy stepper's own states under that gain grow by orders of magnitude in 50 ms
    plan = EpisodePlan.from_config(cfg, [GA_A])
    _, q, _ = sample_road(cfg.the_road, 0.2, 1000.0)
    X = np.concatenate([b[1] for b in stepper_response(plan.disc, q, plan.controller())], axis=2)[0]
    with np.errstate(all="ignore"):
        n = np.linalg.norm(X, axis=0)
    k0 = int(np.argmax(n > 0))  # the first excited sample
    assert n[k0] > 0 and np.isfinite(n[k0])
    late = n[k0 + 10] if np.isfinite(n[k0 + 10]) else np.inf
    assert late > 1e6 * n[k0]


def test_a_design_without_positive_static_wheel_loads_is_refused():
    x = GA_P.as_array().copy()
    x[4] = 1e-300  # kr
    r = evaluate([x], EpisodeConfig(duration=1.0))
    assert r.errors[0].startswith("refused: the static load of wheel FL is -") and "not positive" in r.errors[0]
    assert r.metrics["objective"][0] == FAILED_OBJECTIVE
    # the oracle of the healthy design: Newton's statics, the four loads carry the car's weight
    W = static_wheel_loads(build_model(V, [GA_P]))[0]
    assert W.sum() == pytest.approx(G * (V.mp + V.m + 2 * V.m_front + 2 * V.m_rear), rel=1e-9) and (W > 0).all()


def test_time_histories_of_the_nonlinear_car_are_the_evaluators_episode():
    """The histories with elements on give the evaluator's maxima (one engine, one output equation)."""
    from susp_ros.core.evaluate import time_histories

    cfg = EpisodeConfig(road=BUMP, duration=1.5, options=ON)
    r = evaluate_one(GA_P, cfg)
    _, y = time_histories(GA_P, cfg)
    assert np.abs(y["seat_acc"]).max() == pytest.approx(r["seat_acc_max"], rel=1e-12)
    assert [np.abs(y[f"travel_{i}"]).max() for i in range(1, 5)] == pytest.approx(r["travel_max"], rel=1e-12)
    lin = time_histories(GA_P, cfg.replace(options=CarOptions()))[1]
    assert np.abs(lin["seat_acc"] - y["seat_acc"]).max() > 1e-3  # the elements act


@pytest.mark.parametrize("options", [CarOptions(), CarOptions(tyre_liftoff=True)], ids=["linear", "liftoff"])
def test_metrics_from_recorded_states_report_the_contact_and_validity_as_the_batch_evaluator(options):
    """metrics_from_states of an episode's recorded states and forces gives the batch evaluator's contact keys
    (the same statistics of the same gaps: bit for bit where both come from the car's stepper, to round-off on
    the linear car, whose recorded states are the numpy stepper's) and its validity lines; on the linear car a
    wheel that would lift off is named, as evaluate names it."""
    from susp_ros.core.evaluate import metrics_from_states, time_histories

    cfg = EpisodeConfig(road=BUMP, duration=1.5, options=options)
    _, y = time_histories(GA_P, cfg)
    q = np.stack([y[f"road_{i}"] for i in range(1, 5)], axis=1)
    f = np.stack([y[f"force_{i}"] for i in range(1, 5)], axis=1)
    got = metrics_from_states(GA_P, cfg, y["x"], q, f)
    ref = evaluate_one(GA_P, cfg)
    for k in EPISODE_KEYS:
        if options.linear and k != "validity":
            assert got[k] == pytest.approx(ref[k], rel=1e-12, abs=0.0, nan_ok=True), k
        else:
            assert got[k] == ref[k], k
    assert max(got["liftoffs"]) >= 1 and max(got["time_airborne"]) > 0.0 and max(got["gap_max"]) > 0.0
    assert any("lift off" in line for line in got["validity"]) == options.linear
