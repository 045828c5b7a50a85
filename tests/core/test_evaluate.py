"""Batch evaluator: batch == one-by-one, modal == stepper, controller rate and force
limit, failed candidates, recomputation from recorded states, g1..g17 and the
objective, ``susp eval --json``, and bad input."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from susp_ros.core import lqr as lqr_mod
from susp_ros.core.evaluate import (
    EPISODE_KEYS,
    RESULT_KEYS,
    EpisodeConfig,
    evaluate,
    evaluate_one,
    metrics_from_states,
    time_histories,
)
from susp_ros.core.metrics import FAILED_OBJECTIVE, G_COUNT, Limits, constraints, objective
from susp_ros.core.model import build_model
from susp_ros.core.params import (
    DESIGN_BOUNDS,
    DESIGN_NAMES,
    PAPER_DESIGNS,
    Design,
    Vehicle,
    check_bounds,
    design_matrix,
    load_design,
)
from susp_ros.errors import ConfigError, DesignError, LQRDesignError, ParameterError

ROOT = Path(__file__).resolve().parents[2]
LO = np.array([DESIGN_BOUNDS[n][0] for n in DESIGN_NAMES])
HI = np.array([DESIGN_BOUNDS[n][1] for n in DESIGN_NAMES])
DUR = 3.0  # s: the paper road is over after 2.33 s
SCALAR_KEYS = ("seat_wrms", "body_wrms", "seat_acc_max", "body_acc_max", "seat_disp_max", "body_disp_max",
               "pitch_max_rad", "pitch_acc_max", "roll_max_rad", "roll_acc_max", "seat_jerk_max",
               "body_jerk_max", "natural_freq_hz", "seat_mtvv", "seat_vdv", "body_mtvv", "body_vdv",
               "seat_crest_factor", "objective")
ARRAY_KEYS = ("travel_max", "wheel_disp_max", "tyre_defl_max", "tyre_load_ratio_max", "actuator_force_max", "g")


@pytest.fixture(scope="module")
def designs() -> np.ndarray:
    x = LO + (HI - LO) * np.random.default_rng(11).random((6, 6))
    return np.vstack([x, PAPER_DESIGNS["paper-ga-passive"].as_array(), PAPER_DESIGNS["paper-ga-active"].as_array()])


def assert_metrics_close(a: dict, b: dict, rtol: float, keys=SCALAR_KEYS + ARRAY_KEYS) -> None:
    """Every key equal to rtol relative to the key's own largest magnitude."""
    for k in keys:
        va, vb = np.asarray(a[k], dtype=float), np.asarray(b[k], dtype=float)
        scale = max(np.abs(vb).max(), 1e-300)
        np.testing.assert_allclose(va, vb, rtol=0, atol=rtol * scale, err_msg=k)
    if "feasible" in a and "feasible" in b:
        np.testing.assert_array_equal(np.asarray(a["feasible"]), np.asarray(b["feasible"]))


def row(metrics: dict, p: int) -> dict:
    return {k: v[p] for k, v in metrics.items()}


# ---------------------------------------------------------------------------
# batch == one by one, modal == stepper
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["passive", "active"])
def test_batch_equals_one_by_one(designs, mode):
    cfg = EpisodeConfig(mode=mode, duration=DUR)
    batch = evaluate(designs, cfg)
    assert len(batch) == len(designs)
    for p in range(len(designs)):
        one = evaluate(designs[p:p + 1], cfg)
        assert_metrics_close(row(batch.metrics, p), row(one.metrics, 0), 1e-12)
    # and evaluate_one's JSON dict carries the same numbers
    d = evaluate_one(Design.from_array(designs[-1]), cfg)
    assert_metrics_close(d, row(batch.metrics, len(designs) - 1), 1e-12)


def test_population_does_not_change_a_designs_numbers_bit_for_bit(designs):
    """A design's result does not depend on who else is in the population, to the last bit
    (the optimisers' resume from a trial log relies on it)."""
    for mode in ("passive", "active"):
        cfg = EpisodeConfig(mode=mode, duration=1.0)
        full = evaluate(designs, cfg)
        part = evaluate(designs[2:5], cfg)
        for k in RESULT_KEYS:
            np.testing.assert_array_equal(full.metrics[k][2:5], part.metrics[k], err_msg=k)


def test_chunking_does_not_change_results(designs):
    cfg = EpisodeConfig(mode="active", duration=DUR)
    a = evaluate(designs, cfg)
    b = evaluate(designs, cfg, chunk=3)
    assert_metrics_close(a.metrics, b.metrics, 1e-12)


@pytest.mark.parametrize("mode", ["passive", "active"])
def test_modal_equals_stepper(designs, mode):
    cfg = EpisodeConfig(mode=mode, duration=DUR)
    m = evaluate(designs, cfg, method="modal")
    s = evaluate(designs, cfg, method="stepper")
    assert_metrics_close(m.metrics, s.metrics, 1e-9)
    # "auto" takes the modal path for an LTI loop
    a = evaluate(designs, cfg)
    assert_metrics_close(a.metrics, m.metrics, 0.0)


def test_modal_method_refuses_non_lti_loop(designs):
    with pytest.raises(ParameterError, match="modal"):
        evaluate(designs[:1], EpisodeConfig(mode="active", duration=1.0, controller_rate=100.0), method="modal")
    with pytest.raises(ParameterError, match="modal"):
        evaluate(designs[:1], EpisodeConfig(mode="active", duration=1.0, force_limit=100.0), method="modal")


# ---------------------------------------------------------------------------
# controller rate and force limit (stepper path)
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rate_and_limit(designs):
    x = designs[-2:]
    base = EpisodeConfig(mode="active", duration=DUR)
    return x, {
        "passive": evaluate(x, base.replace(mode="passive")),
        "active": evaluate(x, base),
        "100Hz": evaluate(x, base.replace(controller_rate=100.0)),
        "25N": evaluate(x, base.replace(force_limit=25.0)),
        "100Hz+500N": evaluate(x, base.replace(controller_rate=100.0, force_limit=500.0)),
        "inactive_limit": evaluate(x, base.replace(force_limit=1e9)),
    }


def test_controller_rate_and_force_limit_run_and_are_finite(rate_and_limit):
    _, r = rate_and_limit
    for name in ("100Hz", "25N", "100Hz+500N"):
        m = r[name].metrics
        for k in SCALAR_KEYS + ARRAY_KEYS:
            assert np.all(np.isfinite(m[k])), (name, k)
        assert r[name].errors == [None, None]
    # a 100 Hz controller is a little worse than 1 kHz but still far better than passive
    assert np.all(r["100Hz"].metrics["seat_wrms"] < 0.5 * r["passive"].metrics["seat_wrms"])
    assert np.all(np.abs(r["100Hz"].metrics["seat_wrms"] / r["active"].metrics["seat_wrms"] - 1) < 0.2)


def test_force_limit_is_respected(rate_and_limit):
    _, r = rate_and_limit
    assert np.all(r["25N"].metrics["actuator_force_max"] <= 25.0 * (1 + 1e-12))
    assert np.all(r["100Hz+500N"].metrics["actuator_force_max"] <= 500.0 * (1 + 1e-12))
    # the unlimited LQR needs kN
    assert np.all(r["active"].metrics["actuator_force_max"].max(axis=1) > 1000.0)


def test_force_limit_of_25N_destroys_the_active_benefit(rate_and_limit):
    """The paper's 25 N limit: the LQR is saturated nearly all the time, comfort is ~passive."""
    _, r = rate_and_limit
    w25 = r["25N"].metrics["seat_wrms"]
    assert np.all(w25 > 3.0 * r["active"].metrics["seat_wrms"])
    assert np.all(w25 > 0.8 * r["passive"].metrics["seat_wrms"])


def test_inactive_force_limit_stepper_equals_lti_modal(rate_and_limit):
    _, r = rate_and_limit
    assert_metrics_close(r["inactive_limit"].metrics, r["active"].metrics, 1e-9)


# ---------------------------------------------------------------------------
# failed candidates never stop a population
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["modal", "stepper"])
def test_diverging_candidate_is_failed_not_raised(designs, method):
    """Huge LQR weights: the continuous loop is stable but the 1 kHz sampled loop
    diverges to overflow.  That candidate fails; its neighbours are untouched."""
    cfg = EpisodeConfig(mode="active", duration=DUR)
    x = designs[:3]
    w = np.tile(np.asarray(cfg.lqr_log_weights), (3, 1))
    w[1] = 16.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # not even a RuntimeWarning may escape
        r = evaluate(x, cfg, lqr_log_weights=w, method=method)
    m = r.metrics
    assert m["objective"][1] == FAILED_OBJECTIVE
    assert not m["feasible"][1]
    assert isinstance(r.errors[1], str) and "diverged" in r.errors[1]
    assert r.errors[0] is None and r.errors[2] is None
    ref = evaluate(x[[0, 2]], cfg, method=method)
    for i, p in enumerate((0, 2)):
        assert_metrics_close(row(m, p), row(ref.metrics, i), 1e-12)
    json.dumps(r.one(1))  # still serialisable


def test_unstable_sampled_data_loop_is_infeasible_with_large_finite_objective(designs):
    """A 10 Hz update of gains designed for continuous time: the sampled loop is unstable."""
    cfg = EpisodeConfig(mode="active", duration=DUR, controller_rate=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = evaluate(designs[:2], cfg)
    m = r.metrics
    assert not m["feasible"].any()
    assert np.all(np.isfinite(m["objective"])) and np.all(m["objective"] >= FAILED_OBJECTIVE)


def test_impossible_lqr_fails_only_that_candidate(designs, monkeypatch):
    real = lqr_mod.lqr_gain
    target = designs[1]

    def fake(A, G, logw, r=1.0):
        if np.allclose(A, build_model(Vehicle(), target).A[0]):
            raise LQRDesignError("LQR design failed: no stabilising solution (test)")
        return real(A, G, logw, r)

    monkeypatch.setattr(lqr_mod, "lqr_gain", fake)
    cfg = EpisodeConfig(mode="active", duration=1.0)
    r = evaluate(designs[:3], cfg)
    assert r.metrics["objective"][1] == FAILED_OBJECTIVE and not r.metrics["feasible"][1]
    assert "no stabilising solution" in r.errors[1]
    assert r.errors[0] is None and r.errors[2] is None
    monkeypatch.setattr(lqr_mod, "lqr_gain", real)
    ref = evaluate(designs[[0, 2]], cfg)
    assert_metrics_close(row(r.metrics, 0), row(ref.metrics, 0), 1e-12)
    assert_metrics_close(row(r.metrics, 2), row(ref.metrics, 1), 1e-12)


# ---------------------------------------------------------------------------
# recorded time histories
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kw", [dict(mode="passive"), dict(mode="active"),
                                dict(mode="active", controller_rate=100.0, force_limit=800.0)],
                         ids=["passive", "active", "active-100Hz-800N"])
def test_metrics_from_states_equals_evaluate_one(kw):
    d = PAPER_DESIGNS["paper-sa-active"]
    cfg = EpisodeConfig(duration=DUR, **kw)
    t, y = time_histories(d, cfg)
    q = np.stack([y[f"road_{i}"] for i in range(1, 5)], axis=1)
    f = np.stack([y[f"force_{i}"] for i in range(1, 5)], axis=1)
    again = metrics_from_states(d, cfg, y["x"], q, f)
    ref = evaluate_one(d, cfg)
    assert_metrics_close(again, ref, 1e-9)
    assert again["feasible"] == ref["feasible"]
    # recorded forces: the law is not known there; contact and validity are the simulated episode's (issue 19)
    assert set(again) == set(ref) - {"controller"}
    for k in EPISODE_KEYS:
        assert again[k] == ref[k], k


def test_metrics_from_states_of_the_nonlinear_car_equal_evaluate_one():
    """Every element on, an LQR held for two plant steps and clipped: the metrics of the recorded states, delivered
    forces and elements' forces (what a bag holds) are the batch evaluator's, contact and validity included; the
    same states read as the linear car's are not (the oracle can fail)."""
    from susp_ros.core.nonlinear import CarOptions, load_curve, nonlinear_response
    from susp_ros.core.plan import EpisodePlan
    from susp_ros.core.road import Bump, sample_road

    curve = load_curve(Path(__file__).resolve().parents[2] / "config" / "damper_asymmetric.csv")
    opts = CarOptions(tyre_liftoff=True, bump_stop_clearance_front=0.02, bump_stop_k_front=5e4,
                      bump_stop_k3_front=1e8, rebound_stop_clearance_rear=0.03, rebound_stop_k_rear=5e4,
                      damper_curve_front=curve, damper_curve_rear=curve, actuator_bandwidth_hz=15.0,
                      actuator_rate_limit=2e5)
    cfg = EpisodeConfig(mode="active", duration=1.0, road=Bump(height=0.12, length=0.5, start_time=0.1),
                        options=opts, controller_rate=500.0, force_limit=2500.0)
    d = PAPER_DESIGNS["paper-ga-active"]
    plan = EpisodePlan.from_config(cfg, [d])
    _, q, _ = sample_road(cfg.the_road, cfg.duration, cfg.fs)
    xs, fs, fcs = [], [], []
    nonlinear_response(plan.car, q, lambda k0, X, F, Fc: (xs.append(X[0].T.copy()), fs.append(F[0].T.copy()),
                                                         fcs.append(Fc[0].T.copy())),
                       plan.K, every=plan.every, limit=plan.force_limit)
    x, f, fc = (np.concatenate(a) for a in (xs, fs, fcs))
    again = metrics_from_states(d, cfg, x, q, f, fc)
    ref = evaluate_one(d, cfg)
    assert sum(ref["liftoffs"]) > 0 and max(ref["travel_beyond_stops"]) > 0, "the road is too gentle"
    assert_metrics_close(again, ref, 1e-9)
    for k in EPISODE_KEYS:
        np.testing.assert_allclose(np.array(again[k], dtype=float), np.array(ref[k], dtype=float), rtol=1e-9,
                                   err_msg=k)
    assert again["validity"] == ref["validity"] and again["objective"] == pytest.approx(ref["objective"], rel=1e-9)
    lin = metrics_from_states(d, EpisodeConfig(mode="active", duration=1.0), x, q, f)
    assert abs(lin["body_acc_max"] - ref["body_acc_max"]) > 1e-6 * ref["body_acc_max"]
    with pytest.raises(ParameterError, match="elements' recorded forces"):
        metrics_from_states(d, cfg, x, q, f)


def test_time_history_outputs_are_consistent():
    """Outputs checked against their definitions, independently of output_matrices."""
    v = Vehicle()
    d = PAPER_DESIGNS["paper-ga-passive"]
    fs = 1000.0
    t, y = time_histories(d, EpisodeConfig(duration=DUR, fs=fs))
    x = y["x"]
    assert t.shape == (int(DUR * fs) + 1,) and x.shape == (t.size, 16)
    # acceleration = derivative of velocity (central differences, O(dt^2))
    for name, idx in (("seat", 1), ("body", 3)):
        grad = np.gradient(x[:, idx], 1 / fs)
        acc = y[f"{name}_acc"]
        assert np.abs(grad[1:-1] - acc[1:-1]).max() < 1e-3 * np.abs(acc).max()
        # jerk: backward difference of the sampled acceleration, 0 at the start
        j = y[f"{name}_jerk"]
        assert j[0] == 0.0
        np.testing.assert_allclose(j[1:], np.diff(acc) * fs, rtol=1e-12, atol=1e-12 * np.abs(j).max())
    corners = [(v.a, v.w), (-v.b, v.w), (v.a, -v.w), (-v.b, -v.w)]
    for i, (cx, cy) in enumerate(corners):
        body = x[:, 2] - cx * x[:, 6] + cy * x[:, 4]
        np.testing.assert_allclose(y[f"travel_{i + 1}"], body - x[:, 8 + 2 * i], atol=1e-15)
        np.testing.assert_allclose(y[f"tyre_defl_{i + 1}"], x[:, 8 + 2 * i] - y[f"road_{i + 1}"], atol=1e-15)
        np.testing.assert_array_equal(y[f"wheel_disp_{i + 1}"], x[:, 8 + 2 * i])
        assert np.all(y[f"force_{i + 1}"] == 0.0)  # passive
    np.testing.assert_array_equal(y["roll"], x[:, 4])
    np.testing.assert_array_equal(y["pitch"], x[:, 6])


def test_active_forces_are_lqr_feedback_with_left_limit_convention():
    """force_i at sample k is the force held over the step ending at k: -K x[k-1]."""
    d = PAPER_DESIGNS["paper-ga-active"]
    cfg = EpisodeConfig(duration=1.0, mode="active")
    _, y = time_histories(d, cfg)
    m = build_model(cfg.vehicle, d)
    K = lqr_mod.lqr_gain(m.A[0], m.G, np.asarray(cfg.lqr_log_weights), cfg.lqr_r)
    f = np.stack([y[f"force_{i}"] for i in range(1, 5)], axis=1)
    assert np.all(f[0] == 0.0)
    expect = -(y["x"][:-1] @ K.T)
    np.testing.assert_allclose(f[1:], expect, rtol=0, atol=1e-9 * np.abs(expect).max())


# ---------------------------------------------------------------------------
# constraints g1..g17 and the objective
# ---------------------------------------------------------------------------
def hand_metrics() -> dict:
    """Three hand-made designs: comfortable / violating everything / edge of the band."""
    return {
        "seat_wrms": np.array([0.20, 0.50, 0.315]),
        "travel_max": np.array([[0.05, 0.06, 0.07, 0.08], [0.20, 0.13, 0.127, 0.10], [0.1, 0.1, 0.1, 0.1]]),
        "seat_acc_max": np.array([2.0, 5.0, 4.5]),
        "tyre_defl_max": np.array([[0.01, 0.02, 0.03, 0.04], [0.06, 0.05, 0.0508, 0.07], [0.0] * 4]),
        "wheel_disp_max": np.array([[0.05, 0.05, 0.06, 0.06], [0.08, 0.07, 0.09, 0.01], [0.07] * 4]),
        "natural_freq_hz": np.array([1.2, 0.5, 1.5]),
        "seat_jerk_max": np.array([10.0, 20.0, 18.0]),
        "front_ride_freq_hz": np.array([1.8, 1.2, 1.5]),
        "rear_ride_freq_hz": np.array([1.3, 1.4, 1.5]),
    }


def test_constraint_formulas_by_hand():
    m = hand_metrics()
    g = constraints(m)
    assert g.shape == (3, G_COUNT)
    for p in range(3):
        exp = [m["seat_wrms"][p] - 0.315]
        exp += [m["travel_max"][p, i] - 0.127 for i in range(4)]
        exp += [m["seat_acc_max"][p] - 4.5]
        exp += [m["tyre_defl_max"][p, i] - 0.0508 for i in range(4)]
        exp += [m["wheel_disp_max"][p, i] - 0.07 for i in range(4)]
        fn = m["natural_freq_hz"][p]
        exp += [max(0.8 - fn, fn - 1.5)]  # g15: band 0.8 .. 1.5 Hz
        exp += [m["seat_jerk_max"][p] - 18.0]
        exp += [m["rear_ride_freq_hz"][p] - m["front_ride_freq_hz"][p]]  # g17: front must exceed rear
        np.testing.assert_allclose(g[p], exp, rtol=0, atol=1e-15)
    # design 0 is feasible; design 1 violates exactly these (limits themselves count as feasible)
    assert np.all(g[0] <= 0)
    viol = {i + 1 for i in np.where(g[1] > 0)[0]}
    assert viol == {1, 2, 3, 6, 7, 10, 11, 13, 15, 16, 17}
    # design 2 sits on every boundary: all g = 0 (inclusive feasibility) except the clear ones
    assert np.all(g[2] <= 1e-15)
    assert g[2, 14] == 0.0 and g[2, 16] == 0.0
    # g15 inside the band is negative, the distance to the nearer edge
    assert g[0, 14] == pytest.approx(-0.3)
    assert constraints({**m, "natural_freq_hz": np.array([0.9, 1.45, 2.0])})[:, 14] == pytest.approx([-0.1, -0.05, 0.5])


def test_objective_formula_by_hand():
    m = hand_metrics()
    g = constraints(m)
    for alpha in (10000.0, 8000.0):
        lim = Limits(alpha=alpha)
        y = objective(m["seat_wrms"], g, lim)
        expect = [m["seat_wrms"][p] + alpha * sum(max(0.0, gi) for gi in g[p]) for p in range(3)]
        np.testing.assert_allclose(y, expect, rtol=1e-15)
    assert objective(m["seat_wrms"], g)[0] == m["seat_wrms"][0]  # feasible: Y = f


def test_evaluator_g_and_objective_follow_from_its_own_metrics(designs):
    cfg = EpisodeConfig(mode="passive", duration=DUR, limits=Limits(alpha=5000.0))
    r = evaluate(designs, cfg).metrics
    np.testing.assert_array_equal(r["g"], constraints(r, cfg.limits))
    np.testing.assert_allclose(r["objective"], r["seat_wrms"] + 5000.0 * np.maximum(r["g"], 0).sum(axis=1),
                               rtol=1e-15)
    np.testing.assert_array_equal(r["feasible"], np.all(r["g"] <= 0, axis=1))
    # ride frequencies (Gillespie): corner ride rate K Kt / (K + Kt) on the static corner sprung mass
    v = cfg.vehicle
    for p, x in enumerate(designs):
        kf, kr = x[2], x[4]
        mf, mr = v.m * v.b / (2 * (v.a + v.b)), v.m * v.a / (2 * (v.a + v.b))
        wf = np.sqrt(kf * v.kt / (kf + v.kt) / mf) / (2 * np.pi)
        wr = np.sqrt(kr * v.kt / (kr + v.kt) / mr) / (2 * np.pi)
        assert r["front_ride_freq_hz"][p] == pytest.approx(wf, rel=1e-12)
        assert r["rear_ride_freq_hz"][p] == pytest.approx(wr, rel=1e-12)
        # the natural frequency is a damped frequency of the passive model
        lam = np.linalg.eigvals(build_model(v, x).A[0])
        fd = np.abs(lam.imag) / (2 * np.pi)
        assert np.min(np.abs(fd - r["natural_freq_hz"][p])) < 1e-9
        assert 0.5 < r["natural_freq_hz"][p] < 2.5


# ---------------------------------------------------------------------------
# susp eval --json
# ---------------------------------------------------------------------------
#: the keys issue 3 lists for ``susp eval --json``
ISSUE_KEYS = {"seat_wrms", "body_wrms", "seat_acc_max", "body_acc_max", "seat_disp_max", "body_disp_max",
              "pitch_max_rad", "pitch_acc_max", "roll_max_rad", "roll_acc_max", "travel_max", "wheel_disp_max",
              "tyre_defl_max", "seat_jerk_max", "body_jerk_max", "natural_freq_hz", "actuator_force_max", "g",
              "objective", "feasible", "design"}
#: extras the command adds on top (ISO 2631-1 values, degrees, ride frequencies, bookkeeping)
EXTRA_KEYS = {"pitch_max_deg", "roll_max_deg", "front_ride_freq_hz", "rear_ride_freq_hz", "seat_mtvv",
              "seat_vdv", "seat_crest_factor", "body_mtvv", "body_vdv", "tyre_load_ratio_max", "mode", "error",
              "design_name", "out_of_bounds", "actuator_force_rms", "actuator_power_mean", "actuator_power_max",
              *EPISODE_KEYS}  # issue 19: per wheel contact and the model's validity
CORNER4 = {"travel_max", "wheel_disp_max", "tyre_defl_max", "actuator_force_max", "tyre_load_ratio_max",
           "actuator_force_rms", "actuator_power_mean", "actuator_power_max"}


def run_susp(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "susp_ros.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.e2e  # `susp eval --json` in a subprocess, as a user runs it
@pytest.mark.parametrize("name", ["paper-sa-active"])
def test_susp_eval_json(name):
    p = run_susp("eval", "--design", name, "--json", "--duration", "2")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert ISSUE_KEYS <= set(r), ISSUE_KEYS - set(r)
    active = {"controller"} if "active" in name else set()  # issue 12: the law and its parameters
    assert set(r) == ISSUE_KEYS | EXTRA_KEYS | active, set(r) ^ (ISSUE_KEYS | EXTRA_KEYS | active)
    for k in CORNER4:
        assert isinstance(r[k], list) and len(r[k]) == 4 and all(isinstance(v, float) for v in r[k]), k
    assert len(r["g"]) == 17
    assert isinstance(r["feasible"], bool) and isinstance(r["objective"], float)
    assert r["design"] == PAPER_DESIGNS[name].as_dict()
    assert r["mode"] == ("active" if "active" in name else "passive")
    assert r["design_name"] == name
    if active:
        assert r["controller"] == {"name": "lqr", "params": {}}
    ref = evaluate_one(PAPER_DESIGNS[name], EpisodeConfig(mode=r["mode"], duration=2.0))
    assert_metrics_close(r, ref, 1e-12)
    assert set(RESULT_KEYS) <= set(r)


def test_susp_eval_yaml_design_and_table(tmp_path, capsys):
    """In-process (same entry point as the console script): a YAML design, the readable table."""
    from susp_ros.cli import main

    f = tmp_path / "mine.yaml"
    f.write_text("/**:\n  ros__parameters:\n    design:\n      kp: 100000.0\n      cp: 600.0\n"
                 "      kf: 90000.0\n      cf: 2000.0\n      kr: 50000.0\n      cr: 2000.0\n")
    assert main(["eval", "--design", str(f), "--duration", "1"]) == 0
    out = capsys.readouterr().out
    assert "design mine (passive)" in out and "feasible:" in out and "max seat jerk" in out
    assert main(["eval", "--design", "paper-ga-passive", "--duration", "1", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r) == ISSUE_KEYS | EXTRA_KEYS and r["mode"] == "passive"


def test_susp_eval_bad_input_is_one_line_error(tmp_path, capsys):
    from susp_ros.cli import main

    f = tmp_path / "bad.yaml"
    f.write_text("/**:\n  ros__parameters:\n    design:\n      kp: 100000.0\n      cp: 600.0\n      kf: 90000.0\n"
                 "      cf: 2000.0\n      kr: 50000.0\n      cr: 2000.0\n      cx: 1.0\n")
    assert main(["eval", "--design", str(f), "--json"]) == 2
    cap = capsys.readouterr()
    assert "design.cx" in cap.err and cap.err.count("\n") == 1 and cap.out == ""
    assert main(["eval", "--design", "paper-ga-passive", "--rate", "1000", "--controller-rate", "300"]) == 2
    assert "must divide the plant rate" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["mp", "m", "m_front", "m_rear", "ix", "iy", "kt", "a", "b", "w"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -1.0, 0.0, "heavy"])
def test_non_physical_vehicle_parameter(name, value):
    with pytest.raises(ParameterError, match=f"vehicle.{name}"):
        Vehicle(**{name: value})


@pytest.mark.parametrize("name", DESIGN_NAMES)
@pytest.mark.parametrize("value", [float("nan"), float("-inf"), -5000.0, 0.0])
def test_non_physical_design_variable(name, value):
    kw = PAPER_DESIGNS["paper-ga-passive"].as_dict()
    kw[name] = value
    with pytest.raises(ParameterError, match=f"design.{name}"):
        Design(**kw)
    x = PAPER_DESIGNS["paper-ga-passive"].as_array()[None].repeat(3, axis=0)
    x[2, DESIGN_NAMES.index(name)] = value
    with pytest.raises(DesignError, match=f"design 2: {name}"):
        evaluate(x, EpisodeConfig(duration=1.0))  # nothing half-computed: it raises


def test_design_array_shape():
    with pytest.raises(DesignError, match="shape"):
        design_matrix(np.ones((2, 5)))
    with pytest.raises(DesignError, match="6 entries"):
        Design.from_array(np.ones(7))


@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_design_outside_bounds(name):
    j = DESIGN_NAMES.index(name)
    lo, hi = DESIGN_BOUNDS[name]
    x = np.tile((LO + HI) / 2, (4, 1))
    check_bounds(x)  # inside
    x[3, j] = hi * 1.01
    with pytest.raises(DesignError, match=rf"design 3: {name} = .* outside the bounds \[{lo:g}, {hi:g}\]"):
        check_bounds(x)
    x[3, j] = lo * 0.99
    with pytest.raises(DesignError, match=name):
        check_bounds(x)
    x[3, j] = lo  # bounds are inclusive
    check_bounds(x)


def write_design_yaml(path: Path, extra: str = "", drop: str | None = None, **override: str) -> Path:
    vals = {"kp": "100000.0", "cp": "600.0", "kf": "90000.0", "cf": "2000.0", "kr": "50000.0", "cr": "2000.0"}
    vals.update(override)
    lines = ["/**:", "  ros__parameters:", "    design:"]
    lines += [f"      {k}: {v}" for k, v in vals.items() if k != drop]
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def test_load_design_yaml(tmp_path):
    d, label = load_design(write_design_yaml(tmp_path / "ok.yaml"))
    assert label == "ok" and d == Design(kp=1e5, cp=600, kf=9e4, cf=2000, kr=5e4, cr=2000)


def test_load_design_unknown_key_is_named(tmp_path):
    f = write_design_yaml(tmp_path / "d.yaml", extra="      kq: 3.0\n")
    with pytest.raises(ConfigError, match="design.kq"):
        load_design(f)


def test_load_design_missing_key_is_named(tmp_path):
    with pytest.raises(ConfigError, match="missing key 'design.cr'"):
        load_design(write_design_yaml(tmp_path / "d.yaml", drop="cr"))


@pytest.mark.parametrize("value", [".nan", ".inf", "-3.0", "soft"])
def test_load_design_bad_value_is_named(tmp_path, value):
    with pytest.raises(ConfigError, match="design.kf"):
        load_design(write_design_yaml(tmp_path / "d.yaml", kf=value))


def test_load_design_unknown_preset():
    with pytest.raises(ConfigError, match="unknown design 'paper-xx'"):
        load_design("paper-xx")


@pytest.mark.parametrize("fs, rate", [(1000.0, 300.0), (1000.0, 1500.0), (1000.0, 333.0)])
def test_plant_rate_not_multiple_of_controller_rate(fs, rate):
    with pytest.raises(ParameterError, match="must divide the plant rate"):
        EpisodeConfig(fs=fs, controller_rate=rate)


@pytest.mark.parametrize("kw, match", [
    (dict(mode="semi"), "mode"), (dict(duration=0.0), "duration"), (dict(duration=float("nan")), "duration"),
    (dict(fs=-1.0), "rate"), (dict(force_limit=0.0), "force_limit"), (dict(force_limit=float("inf")), "force_limit"),
    (dict(lqr_r=0.0), "lqr.r"), (dict(duration=0.0005), "duration"), (dict(duration=0.999), "duration"),
])
def test_bad_episode_config(kw, match):
    with pytest.raises(ParameterError, match=match):
        EpisodeConfig(**kw)


def test_controller_rate_divisor_accepted():
    cfg = EpisodeConfig(fs=1000.0, controller_rate=250.0)
    assert cfg.controller_every == 4


@pytest.mark.parametrize("mode", ["passive", "active"])
def test_modal_scan_equals_per_sample_recurrence(designs, mode, monkeypatch):
    """The modal path's vectorised scan and its per-sample fallback give the same numbers.

    Different arithmetic, so not bit-equal: 1e-10 (the jerk, a backward difference
    times fs, loses three digits of the accelerations' ~1e-15 agreement)."""
    from susp_ros.core.simulate import modal as simulate

    cfg = EpisodeConfig(mode=mode, duration=1.5)
    designs = designs[::2]
    scan = evaluate(designs, cfg, method="modal-numpy")
    monkeypatch.setattr(simulate, "_SCAN_GAIN", 1.0)  # no design qualifies for the scan
    loop = evaluate(designs, cfg, method="modal-numpy")
    assert_metrics_close(scan.metrics, loop.metrics, 1e-10)
    # a population mixing both paths: threshold between the designs' fastest modes
    from susp_ros.core.discretize import discretize

    model = build_model(cfg.vehicle, designs)
    disc = discretize(model.A, model.B, model.G, 1.0 / cfg.fs)
    Phi = disc.Phi
    if mode == "active":
        K, _ = lqr_mod.lqr_gains(model.A, model.G, np.asarray(cfg.lqr_log_weights))
        Phi = Phi - disc.Gd @ K
    fastest = np.abs(np.linalg.eigvals(Phi)).min(axis=1)
    thr = np.median(fastest)
    assert fastest.min() < thr < fastest.max()
    monkeypatch.setattr(simulate, "_SCAN_GAIN", thr ** -simulate._SCAN)
    mixed = evaluate(designs, cfg, method="modal-numpy")
    assert_metrics_close(mixed.metrics, loop.metrics, 1e-10)
    # and each design is computed exactly as it is on its own path
    for p, scanned in enumerate(fastest > thr):
        assert_metrics_close(row(mixed.metrics, p), row((scan if scanned else loop).metrics, p), 1e-12)
