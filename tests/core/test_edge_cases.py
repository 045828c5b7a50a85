"""Edge cases of the core (issue 10): every input gives a correct answer or a one-line error.

Oracles: an independent free-body balance with tyre damping, ``scipy.integrate.solve_ivp``
on the continuous model, a rigid-plate statics solution written here from scratch, the
mirror symmetry of the road, ``scipy.signal.sosfreqz`` for the Wk filter's error.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import sosfreqz

from susp_ros.config import road_from_flat
from susp_ros.core.discretize import discretize, discretize_model
from susp_ros.core.evaluate import EpisodeConfig, evaluate, evaluate_one
from susp_ros.core.iso2631 import analog_response, weighting_sos
from susp_ros.core.metrics import FAILED_OBJECTIVE, static_wheel_loads
from susp_ros.core.model import build_model
from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES, PAPER_DESIGNS, Design, Vehicle, out_of_bounds
from susp_ros.core.road import Bump, MeasuredRoad, PaperDoubleDepression, Pothole, Step, sample_road
from susp_ros.core.road import parameter_reason as reason  # the nodes' validator: the rules and the road keys
from susp_ros.core.simulate import Controller, stepper_response
from susp_ros.errors import ConfigError, DesignError, ParameterError

G0 = 9.80665
D = PAPER_DESIGNS["paper-ga-passive"]
VEH_CT = Vehicle(ct=500.0)


# ---------------------------------------------------------------------------
# 1. negative right_delay / start_time
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("cls, kw", [(PaperDoubleDepression, {}), (Bump, dict(height=0.05, length=5.0)),
                                     (Step, dict(height=0.05, rise_length=2.0)),
                                     (Pothole, dict(depth=0.05, length=5.0))])
def test_negative_right_delay_means_the_right_side_leads(cls, kw):
    """-d is the mirror image of +d: the left wheels follow the right ones by d, nobody starts early."""
    pos = cls(right_delay=0.2, start_time=0.1, **kw)
    neg = cls(right_delay=-0.2, start_time=0.1, **kw)
    _, qp, qdp = sample_road(pos, 4.0, 1000.0)
    _, qn, qdn = sample_road(neg, 4.0, 1000.0)
    np.testing.assert_array_equal(qn[:, [2, 3, 0, 1]], qp)
    np.testing.assert_array_equal(qdn[:, [2, 3, 0, 1]], qdp)
    assert not np.any(qn[:101]), "no wheel may meet the profile before start_time"
    assert neg.duration_hint == pytest.approx(pos.duration_hint)


def test_negative_right_delay_gives_a_sane_episode():
    """The issue's case: with -0.2 s the right wheels used to start inside the depression (Q3(0) = 17 mm)."""
    r_pos = evaluate_one(D, EpisodeConfig(road=PaperDoubleDepression(right_delay=0.2)))
    r_neg = evaluate_one(D, EpisodeConfig(road=PaperDoubleDepression(right_delay=-0.2)))
    assert r_neg["feasible"] and r_neg["g"][15] < 0
    # the mirrored road excites the (asymmetric) car differently, but by tens of per cent, not 5-14x
    assert 0.7 < r_neg["seat_jerk_max"] / r_pos["seat_jerk_max"] < 1.3
    assert r_neg["objective"] < 1.0


@pytest.mark.parametrize("cls, kw", [(PaperDoubleDepression, {}), (Bump, dict(height=0.05, length=5.0)),
                                     (Step, dict(height=0.05)), (Pothole, dict(depth=0.05, length=5.0))])
def test_negative_start_time_refused(cls, kw):
    with pytest.raises(ConfigError, match=r"start_time = -0\.5 must be >= 0"):
        cls(start_time=-0.5, **kw)


def test_negative_start_time_refused_for_measured_road():
    with pytest.raises(ConfigError, match=r"start_time = -1\.0 must be >= 0"):
        MeasuredRoad(x=np.array([0.0, 1.0]), left=np.zeros(2), right=np.zeros(2), start_time=-1.0)


# ---------------------------------------------------------------------------
# 2. unknown or misplaced road keys
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("flat, words", [
    ({"road.right_delay": 0.1}, "did you mean road.paper.right_delay"),
    ({"road.csv.foo": 1.0}, "unknown parameter 'road.csv.foo'; valid keys for road type 'csv'"),
    ({"road.paper.heigth": 0.1}, "unknown parameter 'road.paper.heigth'"),
    ({"road.gravel.h": 0.1}, "unknown parameter 'road.gravel.h'"),
    ({"road.type": "gravel"}, "road.type = 'gravel' must be one of"),
    ({"road.bump.height": float("nan")}, "road.bump.height = nan"),
    ({"road.csv.method": "spline"}, "road.csv.method = 'spline'"),
    ({"road.paper.start_time": -1.0}, "road.paper.start_time = -1.0"),
])
def test_unknown_misplaced_or_bad_road_keys_refused(flat, words):
    with pytest.raises(ConfigError) as ei:
        road_from_flat(flat, 1.524, 1.156)
    assert words in str(ei.value) and "\n" not in str(ei.value)
    # the road_profile node's validator gives the same words
    (k, v), = flat.items()
    assert reason(k, v) == str(ei.value)


def test_csv_keys_take_effect(tmp_path):
    f = tmp_path / "r.csv"
    x = np.linspace(0.0, 30.0, 31)
    z = 0.02 * np.sin(x / 3.0)
    f.write_text("x,z\n" + "".join(f"{a},{b}\n" for a, b in zip(x, z, strict=True)))
    base = {"road.type": "csv", "road.csv.path": str(f), "road.csv.speed": 10.0}
    r0 = road_from_flat(base, 1.524, 1.156)
    r1 = road_from_flat({**base, "road.csv.method": "linear", "road.csv.outside": "hold",
                         "road.csv.start_time": 0.5}, 1.524, 1.156)
    assert (r0.method, r0.outside, r0.start_time) == ("cubic", "zero", 0.0)
    assert (r1.method, r1.outside, r1.start_time) == ("linear", "hold", 0.5)
    t = np.array([0.75, 1.3])
    q1, _ = r1.sample(t)
    # linear interpolation of the record, front axle at x = V (t - 0.5)
    np.testing.assert_allclose(q1[:, 0], np.interp(10.0 * (t - 0.5), x, z), rtol=0, atol=1e-15)


# ---------------------------------------------------------------------------
# 3. tyre damping
# ---------------------------------------------------------------------------
def _free_body_with_tyre_damping(v: Vehicle, d: Design, x: np.ndarray, Q: np.ndarray, Qd: np.ndarray,
                                 F: np.ndarray) -> np.ndarray:
    """Accelerations of [Zp, Z, phi, theta, Z1..Z4] by Newton's laws, tyre spring and damper included."""
    pos, vel = x[0::2], x[1::2]
    Zp, Z, phi, th = pos[:4]
    Zpd, Zd, phid, thd = vel[:4]

    def body(z: float, ph: float, t: float, xx: float, yy: float) -> float:
        return z - xx * t + yy * ph

    xs, ys = v.xp, -v.yp
    f_seat = -d.kp * (Zp - body(Z, phi, th, xs, ys)) - d.cp * (Zpd - body(Zd, phid, thd, xs, ys))
    forces = [(xs, ys, -f_seat)]
    k, c = [d.kf, d.kr, d.kf, d.kr], [d.cf, d.cr, d.cf, d.cr]
    corners = [(v.a, v.w), (-v.b, v.w), (v.a, -v.w), (-v.b, -v.w)]
    acc_w = np.zeros(4)
    m_w = [v.m_front, v.m_rear, v.m_front, v.m_rear]
    for i, (xx, yy) in enumerate(corners):
        tension = k[i] * (body(Z, phi, th, xx, yy) - pos[4 + i]) + c[i] * (body(Zd, phid, thd, xx, yy) - vel[4 + i])
        forces.append((xx, yy, -tension + F[i]))
        tyre = -v.kt * (pos[4 + i] - Q[i]) - v.ct * (vel[4 + i] - Qd[i])
        acc_w[i] = (tension - F[i] + tyre) / m_w[i]
    fz = sum(f for *_, f in forces)
    roll = sum(yy * f for _, yy, f in forces)
    pitch = -sum(xx * f for xx, _, f in forces)
    return np.concatenate([[f_seat / v.mp, fz / v.m, roll / v.ix, pitch / v.iy], acc_w])


def test_tyre_damping_matches_free_body_balance():
    rng = np.random.default_rng(7)
    designs = [D, PAPER_DESIGNS["paper-sa-active"]]
    for v in (VEH_CT, Vehicle(ct=2000.0, a=1.3, b=1.4, w=0.8, xp=-0.3, yp=0.45)):
        m = build_model(v, designs)
        assert np.any(m.Bd) and not np.any(m.Bd[0::2])
        for p, d in enumerate(designs):
            for _ in range(10):
                x = rng.normal(size=16) * np.tile([0.05, 0.5], 8)
                Q, Qd, F = rng.normal(size=4) * 0.03, rng.normal(size=4) * 0.5, rng.normal(size=4) * 500.0
                xdot = m.A[p] @ x + m.B @ Q + m.Bd @ Qd + m.G @ F
                ref = _free_body_with_tyre_damping(v, d, x, Q, Qd, F)
                np.testing.assert_allclose(xdot[1::2], ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
                # second-order form with the road-rate input
                lhs = m.M @ ref + m.C[p] @ x[1::2] + m.K[p] @ x[0::2]
                rhs = m.Bq @ Q + m.Bqd @ Qd + m.Bf @ F
                np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-9 * np.abs(rhs).max())
        # with tyre damping every DOF is damped: C is positive definite
        assert np.linalg.eigvalsh(m.C).min() > 0


def _ode(m, p, road_q, road_qd):
    return lambda t, x: m.A[p] @ x + m.B @ road_q(t) + m.Bd @ road_qd(t)


def test_tyre_damping_discretisation_exact_for_piecewise_linear_road():
    """FOH is exact when the road is linear between samples; its rate is then piecewise constant."""
    m = build_model(VEH_CT, [D])
    dt = 1e-3
    disc = discretize_model(m, dt)
    rng = np.random.default_rng(3)
    n = 300
    t = np.arange(n + 1) * dt
    q = np.cumsum(rng.normal(size=(n + 1, 4)) * 2e-4, axis=0)
    xs = np.concatenate([X[0] for _, X, _ in stepper_response(disc, q, Controller(K=None, every=1))], axis=1).T
    # reference: solve_ivp segment by segment with the exact piecewise-linear road
    ref = [np.zeros(16)]
    xr = np.zeros(16)
    for k in range(n):
        slope = (q[k + 1] - q[k]) / dt
        f = _ode(m, 0, lambda tt, k=k, s=slope: q[k] + s * (tt - t[k]), lambda tt, s=slope: s)
        xr = solve_ivp(f, (t[k], t[k + 1]), xr, method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
        ref.append(xr)
    ref = np.array(ref)
    np.testing.assert_allclose(xs, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_tyre_damping_episode_matches_adaptive_solver_on_the_paper_road():
    """A smooth road: the FOH error is second order in dt, far below the effect of ct itself."""
    road = PaperDoubleDepression()
    fs, T = 1000.0, 3.0
    t, q, _ = sample_road(road, T, fs)
    xs, err = {}, {}
    for v in (VEH_CT, Vehicle()):
        m = build_model(v, [D])
        disc = discretize_model(m, 1.0 / fs)
        x = np.concatenate([X[0] for _, X, _ in stepper_response(disc, q, Controller(K=None, every=1))], axis=1).T
        f = _ode(m, 0, lambda tt: road.sample(tt)[0], lambda tt: road.sample(tt)[1])
        ref = solve_ivp(f, (0.0, T), np.zeros(16), t_eval=t, method="DOP853", rtol=1e-10, atol=1e-12,
                        max_step=0.005).y.T
        np.testing.assert_allclose(x, ref, rtol=0, atol=2e-4 * np.abs(ref).max())
        xs[v.ct], err[v.ct] = x, np.abs(x - ref).max(axis=0)
    # ct = 500 N s/m changes the wheel velocities by far more than the discretisation error
    wheel_vel = slice(9, 16, 2)
    effect = np.abs(xs[500.0] - xs[0.0]).max(axis=0)
    assert np.all(effect[wheel_vel] > 20 * err[500.0][wheel_vel])


def test_tyre_damping_in_the_batch_evaluator_every_method_agrees():
    cfg = EpisodeConfig(vehicle=VEH_CT, duration=3.0)
    x = np.stack([D.as_array(), PAPER_DESIGNS["paper-ga-active"].as_array()])
    ref = evaluate(x, cfg, method="stepper")
    for method in ("modal", "modal-numpy"):
        r = evaluate(x, cfg, method=method)
        for k in ("seat_wrms", "tyre_defl_max", "wheel_disp_max", "objective"):
            np.testing.assert_allclose(r.metrics[k], ref.metrics[k], rtol=1e-9, atol=1e-15)
    r0 = evaluate(x, EpisodeConfig(duration=3.0))
    assert not np.allclose(ref.metrics["tyre_defl_max"], r0.metrics["tyre_defl_max"], rtol=1e-3)
    assert all(e is None for e in ref.errors)


def test_discretize_without_rate_input_is_unchanged():
    m = build_model(Vehicle(), [D])
    a = discretize(m.A, m.B, m.G, 1e-3)
    b = discretize_model(m, 1e-3)
    for k in ("Phi", "Bq0", "Bq1", "Gd"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


# ---------------------------------------------------------------------------
# 4. absurd finite values
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_absurd_design_value_one_line_error(name):
    kw = D.as_dict()
    kw[name] = 1e40
    with pytest.raises(ParameterError) as ei:
        Design(**kw)
    msg = str(ei.value)
    assert msg.startswith(f"design.{name} = 1e+40 must be in (0, ") and "\n" not in msg


def test_absurd_design_fails_alone_in_a_population():
    x = np.stack([d.as_array() for d in PAPER_DESIGNS.values()])
    x_bad = x.copy()
    x_bad[1, 0] = 1e40
    x_bad[3, 3] = 1e300
    for mode in ("passive", "active"):
        cfg = EpisodeConfig(mode=mode, duration=2.0)
        good = evaluate(x[[0, 2]], cfg)
        r = evaluate(x_bad, cfg)
        assert r.errors[1].startswith("design.kp = 1e+40") and r.errors[3].startswith("design.cf = 1e+300")
        assert r.metrics["objective"][1] == r.metrics["objective"][3] == FAILED_OBJECTIVE
        assert not r.metrics["feasible"][1] and not r.metrics["feasible"][3]
        for k in ("seat_wrms", "objective", "travel_max"):
            np.testing.assert_allclose(r.metrics[k][[0, 2]], good.metrics[k], rtol=1e-12, atol=0)
        assert r.errors[0] is None and r.errors[2] is None


def test_extreme_designs_within_the_hard_limits_evaluate_without_exception():
    lo = np.full(6, 1e-3)
    hi = np.array([float(reason("design." + n, 0.0).split("(0, ")[1].split("]")[0]) for n in DESIGN_NAMES])
    X = np.array(list(itertools.product(*zip(lo, hi, strict=True))))
    for mode in ("passive", "active"):
        r = evaluate(X, EpisodeConfig(mode=mode, duration=1.0))
        assert np.all(np.isfinite(r.metrics["objective"]))
        assert not any(f for e, f in zip(r.errors, r.metrics["feasible"], strict=True) if e is not None)


def test_non_finite_design_still_refuses_the_call():
    x = D.as_array()[None].repeat(2, axis=0)
    x[1, 2] = np.nan
    with pytest.raises(DesignError, match="design 1: kf"):
        evaluate(x, EpisodeConfig(duration=1.0))


# ---------------------------------------------------------------------------
# 5. designs outside Table 2
# ---------------------------------------------------------------------------
def test_out_of_bounds_design_is_flagged():
    d = D.with_(kp=1.0, kf=1e9)
    r = evaluate_one(d, EpisodeConfig(duration=2.0))
    assert r["out_of_bounds"] == ["kp", "kf"]
    assert evaluate_one(D, EpisodeConfig(duration=2.0))["out_of_bounds"] == []
    lo = np.array([DESIGN_BOUNDS[n][0] for n in DESIGN_NAMES])
    hi = np.array([DESIGN_BOUNDS[n][1] for n in DESIGN_NAMES])
    assert out_of_bounds(np.stack([lo, hi, lo * (1 - 1e-9)])) == [[], [], list(DESIGN_NAMES)]


@pytest.mark.parametrize("method", ["ga", "sa", "sa-scipy", "nsga2"])
@pytest.mark.parametrize("custom", [False, True])
def test_optimiser_never_proposes_a_design_outside_its_bounds(method, custom):
    from susp_ros.optim import SearchSpace
    from susp_ros.optim.runner import run

    bounds = {"kf": (80000.0, 82000.0), "cp": (401.0, 402.0)} if custom else {}
    sp = SearchSpace.default(design_bounds=bounds)
    seen = []

    def fn(X):
        seen.append(np.array(X))
        # a rugged objective that drives the search to the corners of the box
        s = np.sin(X[:, :6] / (sp.upper[:6] - sp.lower[:6]) * 40.0).sum(axis=1)
        return [{"objective": float(v), "feasible": True, "seat_wrms": float(v), "tyre_defl_max": [0.01] * 4,
                 "travel_max": [0.02] * 4, "g": [-1.0] * 17} for v in s]

    run(method, fn, sp, seed=2, budget=200 if method != "sa-scipy" else 60)
    X = np.concatenate(seen)
    assert len(X) > 0
    assert np.all(X >= sp.lower) and np.all(X <= sp.upper)
    if not custom:
        assert out_of_bounds(X[:, :6]) == [[]] * len(X)


# ---------------------------------------------------------------------------
# 6. episodes with nothing in them
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("duration", [0.0005, 0.5, 0.999, 0.0, -1.0, float("inf")])
def test_short_or_bad_episode_refused(duration):
    with pytest.raises(ParameterError, match=r"^duration = .* must be"):
        EpisodeConfig(duration=duration)


def test_road_that_never_reaches_the_car_warns():
    cfg = EpisodeConfig(road=PaperDoubleDepression(start_time=12.0))
    w = cfg.warnings()
    assert len(w) == 1 and "never reaches the car" in w[0] and "12 s" in w[0]
    assert EpisodeConfig().warnings() == []
    # the evaluation itself is correct: the car stays at rest
    r = evaluate_one(D, cfg)
    assert r["seat_wrms"] == 0.0 and r["travel_max"] == [0.0] * 4


# ---------------------------------------------------------------------------
# 7. seat on the body
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kw, name", [(dict(yp=1.0), "yp"), (dict(yp=-0.726), "yp"), (dict(xp=1.6), "xp"),
                                      (dict(xp=-1.2), "xp"), (dict(w=0.3), "yp")])
def test_seat_outside_the_body_refused(kw, name):
    with pytest.raises(ParameterError, match=rf"vehicle\.{name} = .* must be in \[.*\] m \(the seat is on the body"):
        Vehicle(**kw)


def test_seat_far_off_the_car_refused_by_the_single_value_rule():
    with pytest.raises(ParameterError, match=r"^vehicle\.yp = 5\.0 must be in \[-2, 2\] m"):
        Vehicle(yp=5.0)


def test_seat_on_the_body_edges_accepted():
    v = Vehicle()
    Vehicle(yp=v.w, xp=v.a)
    Vehicle(yp=-v.w, xp=-v.b)


# ---------------------------------------------------------------------------
# 8. plant rates where the Wk filter is a best effort
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("fs", [150.0, 200.0, 250.0])
def test_low_plant_rate_warns_with_the_filters_error(fs):
    w = EpisodeConfig(fs=fs, controller_rate=fs).warnings()
    assert len(w) == 1 and f"rate = {fs:g} Hz is below 270 Hz" in w[0]
    stated = float(w[0].split("off by up to ")[1].split(" %")[0])
    # independent: scipy's response of the filter's sections against the analog weighting
    f = np.geomspace(0.1, min(80.0, 0.45 * fs), 3000)
    _, h = sosfreqz(weighting_sos("Wk", fs), worN=f, fs=fs)
    err = np.max(np.abs(np.abs(h) / np.abs(analog_response("Wk", f)) - 1.0)) * 100
    assert stated == pytest.approx(err, rel=0.05)
    assert err > 1.0


def test_no_rate_warning_from_270_hz():
    for fs in (270.0, 500.0, 1000.0):
        assert EpisodeConfig(fs=fs, controller_rate=fs).warnings() == []


# ---------------------------------------------------------------------------
# 9. static wheel loads from the model's equilibrium
# ---------------------------------------------------------------------------
def _plate_statics(v: Vehicle, d: Design) -> np.ndarray:
    """Wheel loads of a rigid body on four series springs (suspension + tyre), solved from scratch.

    The seat weight acts on the body at the seat point; each wheel's own weight goes straight to
    its tyre.  Unknowns: body heave Z, roll phi, pitch theta at equilibrium.
    """
    k = np.array([d.kf, d.kr, d.kf, d.kr])
    ks = k * v.kt / (k + v.kt)
    xy = np.array([(v.a, v.w), (-v.b, v.w), (v.a, -v.w), (-v.b, -v.w)])
    U = np.stack([np.ones(4), xy[:, 1], -xy[:, 0]], axis=1)  # corner displacement = U @ [Z, phi, theta]
    W = (v.m + v.mp) * G0
    # external generalised force of the weights on [Z, phi, theta]: seat weight at (xp, -yp)
    f = np.array([-W, -v.mp * G0 * (-v.yp), v.mp * G0 * v.xp])
    s = np.linalg.solve(U.T @ (ks[:, None] * U), f)
    body_loads = -ks * (U @ s)
    return body_loads + G0 * np.array([v.m_front, v.m_rear, v.m_front, v.m_rear])


def test_static_wheel_loads_are_the_models_equilibrium():
    designs = [D, D.with_(kf=75000.0, kr=70000.0), D.with_(kf=100000.0, kr=32000.0)]
    for v in (Vehicle(), Vehicle(a=1.3, b=1.4, w=0.8, xp=-0.3, yp=0.45, m_front=70.0)):
        loads = static_wheel_loads(build_model(v, designs))
        total = G0 * (v.mp + v.m + 2 * v.m_front + 2 * v.m_rear)
        np.testing.assert_allclose(loads.sum(axis=1), total, rtol=1e-12)
        for p, d in enumerate(designs):
            np.testing.assert_allclose(loads[p], _plate_statics(v, d), rtol=1e-9)


def test_static_wheel_loads_differ_from_the_lever_rule():
    """The lever rule ignores how the roll stiffness splits between the axles: off by ~0.9 % here."""
    v = Vehicle()
    d = D.with_(kf=100000.0, kr=32000.0)
    L = v.wheelbase
    body = np.array([v.b, v.a, v.b, v.a]) / (2 * L) * v.m
    fx = np.array([(v.b + v.xp) / L, (v.a - v.xp) / L] * 2)
    fy = np.array([(v.w - v.yp) / (2 * v.w)] * 2 + [(v.w + v.yp) / (2 * v.w)] * 2)
    lever = (body + v.mp * fx * fy + np.array([v.m_front, v.m_rear, v.m_front, v.m_rear])) * G0
    loads = static_wheel_loads(build_model(v, [d]))[0]
    assert np.abs(loads / lever - 1).max() > 0.005
    r = evaluate_one(d, EpisodeConfig(duration=2.0))
    np.testing.assert_allclose(r["tyre_load_ratio_max"], np.array(r["tyre_defl_max"]) * v.kt / loads, rtol=1e-12)
