"""core.nonlinear: the nonlinear car's compiled stepper against oracles it did not write.

* every element off: the linear stepper of core.simulate, to round-off; a linear curve file: the
  linear coefficients bit for bit;
* an independent integration from Newton's laws with solve_ivp and an event at every switch
  (tests/core/nl_oracle.py), on roads and designs that lift wheels off, hit the stops, bend the
  damper curve and saturate the actuator: every metric within 0.1 %;
* closed forms: the car's centre of mass falls with g while every wheel is in the air; a car
  dropped onto its bump stops reaches the compression energy conservation gives; the lag's step
  response is 1 - exp(-t/tau) (and the rate-limited ramp before it);
* energy: with the road held still, the dampers' work equals the loss of mechanical energy.
"""
from __future__ import annotations

import nl_oracle
import numpy as np
import pytest
from scipy.optimize import brentq

from susp_ros.core.control import make_law
from susp_ros.core.discretize import discretize_model
from susp_ros.core.metrics import NEEDED_OUTPUTS, EpisodeAccumulator
from susp_ros.core.model import OUTPUT_NAMES, build_model, output_matrices
from susp_ros.core.nonlinear import (
    CarOptions,
    Curve,
    NonlinearCar,
    corrected_outputs,
    load_curve,
    nonlinear_metrics,
    nonlinear_response,
)
from susp_ros.core.params import PAPER_DESIGNS, Design, Vehicle
from susp_ros.core.simulate import Controller, stepper_response
from susp_ros.errors import ConfigError, ParameterError

GA_P = PAPER_DESIGNS["paper-ga-passive"]
GA_A = PAPER_DESIGNS["paper-ga-active"]
DT = 1e-3
G = 9.80665


def bump_road(duration: float, height: float = 0.08, right: float = 0.03, speed: float = 20.0,
              t0: float = 0.1, length: float = 0.5) -> np.ndarray:
    """(N+1, 4) a cosine bump under the left wheels (``height``) and the right ones (``right``), rear delayed."""
    t = np.arange(int(round(duration / DT)) + 1) * DT

    def bump(t1: float, h: float) -> np.ndarray:
        x = (t - t1) * speed
        return np.where((x > 0) & (x < length), h * 0.5 * (1 - np.cos(2 * np.pi * x / length)), 0.0)

    lag = Vehicle().wheelbase / speed
    return np.stack([bump(t0, height), bump(t0 + lag, height), bump(t0, right), bump(t0 + lag, right)], axis=1)


def collect(car, q, law=None, **kw):
    out: dict[str, list[np.ndarray]] = {"X": [], "F": [], "Fc": []}

    def take(k0, X, F, Fc):
        out["X"].append(X.copy())
        out["F"].append(F.copy())
        out["Fc"].append(Fc.copy())

    contact = nonlinear_response(car, q, take, law, **kw)
    return {k: np.concatenate(v, axis=2) for k, v in out.items()}, contact


# ---------------------------------------------------------------------------
# every element off: the linear car
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("active", [False, True])
def test_every_element_off_is_the_linear_stepper_to_round_off(active):
    v = Vehicle()
    m = build_model(v, [GA_P, GA_A])
    q = bump_road(2.0)
    law = make_law("skyhook", v, 2, {"c_sky": 3000.0}) if active else None
    kw = {"every": 4, "limit": 300.0} if active else {}
    ctrl = Controller(K=None if law is None else law.K, every=kw.get("every", 1), limit=kw.get("limit"))
    ref = list(stepper_response(discretize_model(m, DT), q, ctrl))
    Xl = np.concatenate([b[1] for b in ref], axis=2)
    Fl = np.concatenate([b[2] for b in ref], axis=2)
    got, contact = collect(NonlinearCar(m, CarOptions(), DT), q, law, block=700, **kw)
    scale = np.abs(Xl).max()
    # measured 2.8e-14 of the largest state (passive, 10 s of a random road), the summation order of numba's loops
    # against numpy's matmul
    assert np.abs(got["X"] - Xl).max() <= 1e-12 * scale
    np.testing.assert_allclose(got["F"], Fl, rtol=0, atol=1e-9 * max(np.abs(Fl).max(), 1.0))
    assert not got["Fc"].any()
    if active:
        assert np.abs(Fl).max() == 300.0  # the limit acted
    # the linear tyre pulled the left wheels down: the contact statistics say so, though lift-off is off
    assert contact.liftoffs[:, 0].min() >= 1 and np.isfinite(contact.first_liftoff_t[:, 0]).all()


def test_semi_skyhook_in_the_compiled_stepper_is_the_control_modules_law():
    """The one nonlinear law, computed inside the kernel, against ControlLaw.force through the numpy stepper."""
    v = Vehicle()
    law = make_law("semi_skyhook", v, 2, {"c_min": 900.0, "c_max": 5000.0, "c_sky": 6000.0})
    m = build_model(v, law.plant_designs(np.array([GA_P.as_array(), GA_A.as_array()])))
    q = bump_road(1.5)
    ctrl = Controller(every=2, limit=400.0, law=law.force)
    ref = list(stepper_response(discretize_model(m, DT), q, ctrl))
    Xl = np.concatenate([b[1] for b in ref], axis=2)
    Fl = np.concatenate([b[2] for b in ref], axis=2)
    got, _ = collect(NonlinearCar(m, CarOptions(), DT), q, law, every=2, limit=400.0)
    assert np.abs(got["X"] - Xl).max() <= 1e-12 * np.abs(Xl).max()
    assert np.abs(got["F"] - Fl).max() <= 1e-9 * np.abs(Fl).max()
    assert np.abs(Fl).max() == 400.0 and np.isfinite(Fl).all()


def test_a_linear_curve_file_is_the_linear_coefficients_bit_for_bit(tmp_path):
    f = tmp_path / "linear.csv"
    f.write_text("velocity_m_s,force_per_coefficient\n-2.5,-2.5\n-0.3,-0.3\n0,0\n0.1,0.1\n# comment\n3,3\n")
    curve = load_curve(f)
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.standard_normal(10000) * 2, [-7.0, -2.5, -0.3, 0.0, 0.1, 3.0, 9.0]])
    np.testing.assert_array_equal(curve(x), x)
    for c in (GA_P.cf, GA_P.cr, GA_P.kf, GA_P.kr):
        np.testing.assert_array_equal(c * curve(x), c * x)
    m = build_model(Vehicle(), [GA_P, GA_A])
    q = bump_road(1.5)
    law = make_law("skyhook", Vehicle(), 2)
    base, _ = collect(NonlinearCar(m, CarOptions(), DT), q, law, limit=600.0)
    opts = CarOptions(damper_curve_front=str(f), damper_curve_rear=curve, spring_curve_front=curve,
                      spring_curve_rear=str(f))
    lin, _ = collect(NonlinearCar(m, opts, DT), q, law, limit=600.0)
    for k in ("X", "F", "Fc"):
        np.testing.assert_array_equal(lin[k], base[k])


@pytest.mark.parametrize("text, words", [
    ("0,0\n1,1,1\n", ":2: expected two numbers 'x, y', got 3"),
    ("0,0\n0.1,abc\n", ":2: expected two numbers"),
    ("-1,-1\n0,0\n0,0.5\n", ":3: x must increase"),
    ("-1,-1\n1,nan\n", ":2: the point must be finite"),
    ("0,0\n", "needs at least two points"),
    ("-1,-0.5\n1,1.5\n", "must pass through (0, 0)"),
])
def test_a_bad_curve_file_is_refused_in_one_line_naming_file_and_line(tmp_path, text, words):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_curve(f)
    msg = str(e.value)
    assert str(f) in msg and words in msg and "\n" not in msg
    with pytest.raises(ConfigError, match="cannot be read"):
        load_curve(tmp_path / "missing.csv")


def test_options_are_checked_with_the_rules_words():
    with pytest.raises(ParameterError, match=r"vehicle.bump_stop_k_front = -1.0 must be in \[0, 1e\+08\] N/m"):
        CarOptions(bump_stop_k_front=-1.0)
    with pytest.raises(ParameterError, match="needs vehicle.actuator_bandwidth_hz"):
        CarOptions(actuator_rate_limit=1e4)
    with pytest.raises(ParameterError, match="true or false"):
        CarOptions(tyre_liftoff=1)  # type: ignore[arg-type]
    assert CarOptions().linear and not CarOptions(tyre_liftoff=True).linear
    assert CarOptions(bump_stop_k3_rear=1e9).describe() == {"vehicle.bump_stop_k3_rear": 1e9}


# ---------------------------------------------------------------------------
# against the independent integration (solve_ivp with events)
# ---------------------------------------------------------------------------
DAMPER = Curve((-1.0, -0.2, 0.0, 0.3, 1.0), (-0.5, -0.15, 0.0, 0.4, 1.2), source="asymmetric damper")
SPRING = Curve((-0.1, -0.02, 0.0, 0.05), (-0.16, -0.022, 0.0, 0.05), source="progressive spring")
STOPS = dict(bump_stop_clearance_front=0.025, bump_stop_k_front=3e4, bump_stop_k3_front=2e8,
             bump_stop_clearance_rear=0.025, bump_stop_k_rear=3e4, bump_stop_k3_rear=2e8,
             rebound_stop_clearance_front=0.012, rebound_stop_k_front=5e4, rebound_stop_clearance_rear=0.012,
             rebound_stop_k_rear=5e4, rebound_stop_k3_rear=1e8)
CASES = {
    # passive: lift-off, both stops, an asymmetric damper in front and a progressive spring at the rear
    "passive": (GA_P, CarOptions(tyre_liftoff=True, damper_curve_front=DAMPER, spring_curve_rear=SPRING, **STOPS),
                None, 1, None, 0.10),
    # skyhook at 500 Hz through a 6 Hz actuator, rate limited and force limited, with lift-off and stops
    "active": (GA_A, CarOptions(tyre_liftoff=True, actuator_bandwidth_hz=6.0, actuator_rate_limit=1.5e4, **STOPS),
               {"c_sky": 6000.0}, 2, 450.0, 0.09),
}
METRICS = ("seat_wrms", "body_wrms", "seat_mtvv", "seat_vdv", "body_vdv", "seat_acc_max", "body_acc_max",
           "seat_jerk_max", "body_jerk_max", "pitch_max_rad", "roll_max_rad", "travel_max", "tyre_defl_max",
           "wheel_disp_max", "actuator_force_max", "actuator_force_rms", "actuator_power_mean", "actuator_power_max")


@pytest.mark.parametrize("mode", ["passive", "active"])
def test_the_compiled_metrics_are_the_episode_accumulators_on_the_same_blocks(mode):
    """nonlinear_metrics' compiled statistics against EpisodeAccumulator (the reference) fed corrected_outputs
    of the very same blocks: every metric within 1e-12 relative (the sums' order differs), with every element
    on and a block size that does not divide the episode."""
    v = Vehicle()
    opts = CarOptions(tyre_liftoff=True, damper_curve_front=DAMPER, spring_curve_rear=SPRING, **STOPS,
                      **({"actuator_bandwidth_hz": 8.0, "actuator_rate_limit": 2e4} if mode == "active" else {}))
    m = build_model(v, [GA_P, GA_A])
    q = bump_road(1.3, height=0.10)
    law = make_law("skyhook", v, 2, {"c_sky": 5000.0}) if mode == "active" else None
    kw = {"every": 2, "limit": 500.0} if mode == "active" else {}
    Cx, Dq, Df = (a[:, list(NEEDED_OUTPUTS)] for a in output_matrices(m))
    ref_acc = EpisodeAccumulator(2, 1.0 / DT)
    rows = np.array(ref_acc.force_rows)
    nonlinear_response(NonlinearCar(m, opts, DT), q, lambda k0, X, F, Fc: ref_acc.update(
        corrected_outputs(Cx, Dq, Df, rows, X, q[k0:k0 + X.shape[2]].T, F, Fc)), law, block=300, **kw)
    ref = ref_acc.result(m)
    acc, contact = nonlinear_metrics(NonlinearCar(m, opts, DT), q, law, block=300, **kw)
    got = acc.result(m)
    assert contact.liftoffs.max() > 0 and (mode == "passive" or ref["actuator_force_max"].min() > 100.0)
    for k, a in ref.items():
        a = np.asarray(a)
        if a.dtype.kind == "f":
            np.testing.assert_allclose(got[k], a, rtol=1e-12, atol=0.0, err_msg=k)
        else:
            np.testing.assert_array_equal(got[k], a, err_msg=k)


def _oracle_metrics(car, design, q, P, V, F, A):
    """The accumulator fed with the oracle's own samples, every needed row by name."""
    tr = np.array([car.travel(p) for p in P])
    trv = np.array([car.travel(x) for x in V])
    sig = {"seat_acc": A[:, 0], "body_acc": A[:, 1], "seat_disp": P[:, 0], "body_disp": P[:, 1], "pitch": P[:, 3],
           "pitch_acc": A[:, 3], "roll": P[:, 2], "roll_acc": A[:, 2], "seat_jerk": 0 * A[:, 0],
           "body_jerk": 0 * A[:, 0]}
    for i in range(4):
        sig.update({f"travel_{i + 1}": tr[:, i], f"wheel_disp_{i + 1}": P[:, 4 + i],
                    f"tyre_defl_{i + 1}": P[:, 4 + i] - q[:, i], f"force_{i + 1}": F[:, i],
                    f"travel_rate_{i + 1}": trv[:, i]})
    acc = EpisodeAccumulator(1, 1.0 / DT)
    acc.update(np.stack([sig[OUTPUT_NAMES[r]] for r in NEEDED_OUTPUTS])[None])
    return acc.result(build_model(Vehicle(), [design]))


@pytest.mark.timeout(600)
@pytest.mark.parametrize("case", sorted(CASES))
def test_metrics_equal_an_independent_integration_with_events_within_0p1_percent(case):
    design, opts, law_params, every, limit, height = CASES[case]
    v = Vehicle()
    q = bump_road(1.0, height=height)
    m = build_model(v, [design])
    law = None if law_params is None else make_law("skyhook", v, 1, law_params)
    acc, contact = nonlinear_metrics(NonlinearCar(m, opts, DT), q, law, every=every, limit=limit)
    got = acc.result(m)
    car = nl_oracle.Car.of(v, design, opts)
    P, V, F, A, events = nl_oracle.simulate(car, q, DT, K=None if law is None else law.K[0], every=every,
                                            limit=limit)
    ref = _oracle_metrics(car, design, q, P, V, F, A)
    kinds = {e[0] for e in events}
    assert {"contact", "bump", "reb"} <= kinds  # the road really lifted a wheel off and hit both stops
    assert ("dseg" in kinds) == (opts.damper_curve_front is not None)
    if law is not None:
        x = np.empty((P.shape[0], 16))
        x[:, 0::2], x[:, 1::2] = P, V
        assert "rl" in kinds and np.abs(x @ law.K[0].T).max() > limit  # the rate limit and the force limit acted
    for k in METRICS:
        a, b = np.atleast_1d(got[k][0]), np.atleast_1d(ref[k][0])
        scale = np.abs(b).max()
        if scale == 0.0:
            assert np.abs(a).max() == 0.0, k
            continue
        assert np.abs(a - b).max() <= 1e-3 * scale, (k, a, b)
    # contact: from the oracle's located events, every lift-off and landing
    for i in range(4):
        ts = sorted(t for kind, c, t in events if kind == "contact" and c == i)
        assert contact.liftoffs[0, i] == len(ts[0::2])
        airborne = sum(b - a for a, b in zip(ts[0::2], ts[1::2] + [1.0], strict=False))
        assert abs(contact.time_airborne[0, i] - airborne) <= 1e-3 * max(airborne, 1e-2)
        if ts:
            assert abs(contact.first_liftoff_t[0, i] - ts[0]) <= 0.05 * DT  # the gap interpolated between samples
        gap = P[:, 4 + i] - q[:, i] - car.W[i] / car.kt
        assert abs(contact.gap_max[0, i] - max(gap.max(), 0.0)) <= 1e-3 * max(gap.max(), 1e-3)
    assert contact.liftoffs[0].sum() >= 1


# ---------------------------------------------------------------------------
# closed forms
# ---------------------------------------------------------------------------
def test_the_centre_of_mass_falls_with_g_while_every_wheel_is_in_the_air():
    """Internal forces cancel: with no tyre touching, sum m_j z_j'' = -g sum m_j exactly (a wheel alone falls
    faster than g: its spring's preload pushes it down)."""
    v = Vehicle()
    n = 400
    q = np.zeros((n + 1, 4))
    q[51:] = -0.15  # the road drops 15 cm under every wheel at t = 0.05 s
    m = build_model(v, [GA_P])
    mass = np.array([v.mp, v.m, v.m_front, v.m_rear, v.m_front, v.m_rear])
    err = {}
    for ns in (1, 4):
        X, contact = collect(NonlinearCar(m, CarOptions(tyre_liftoff=True), DT, substeps=ns), q)
        x = X["X"][0]
        zc = (mass[:, None] * x[[0, 2, 8, 10, 12, 14]]).sum(axis=0) / mass.sum()
        gap = x[[8, 10, 12, 14]] - q.T - (static_loads(m) / v.kt)[:, None]
        air = np.all(gap > 0, axis=0)
        k = np.where(air[:-2] & air[1:-1] & air[2:])[0] + 1
        assert len(k) > 50  # a real flight
        dd = (zc[k + 1] - 2 * zc[k] + zc[k - 1]) / DT ** 2
        err[ns] = np.abs(dd / -G - 1).max()
        assert np.all(contact.liftoffs[0] == 1) and np.all(contact.time_airborne[0] > 0.05)
        # before the drop the car rests; after the landing it no longer falls freely
        assert np.abs(zc[:50]).max() == 0.0
        after = np.arange(k.max() + 20, n - 1)
        assert np.abs((zc[after + 1] - 2 * zc[after] + zc[after - 1]) / DT ** 2 + G).max() > 1.0
    # measured 2.3e-4 at 1 kHz (the corrector's first-order hold of the wheels' quadratic fall), second order in
    # the step: 1/16 of it with 4 substeps
    assert err[1] <= 5e-4
    assert err[4] <= err[1] / 10


def static_loads(m):
    from susp_ros.core.metrics import static_wheel_loads

    return static_wheel_loads(m)[0]


def test_a_car_dropped_onto_its_bump_stops_reaches_the_compression_energy_conservation_gives():
    """A symmetric car (bounce decoupled from pitch and roll; 1 kg wheels on stiff tyres, so they follow
    quasi-statically; a 1 kg seat on a stiff spring) moving down at v0 with the springs at rest: when the
    compression is largest nothing moves, and the kinetic energy is in the springs, the stops and the tyres."""
    v = Vehicle(mp=1.0, m=1000.0, m_front=1.0, m_rear=1.0, ix=500.0, iy=1500.0, kt=5e6, a=1.3, b=1.3, xp=0.0,
                yp=0.0)
    k, c1, k1, k3 = 20000.0, 0.02, 5e4, 1e9
    d = Design(kp=1e7, cp=1e-3, kf=k, cf=1e-3, kr=k, cr=1e-3)
    opts = CarOptions(bump_stop_clearance_front=c1, bump_stop_k_front=k1, bump_stop_k3_front=k3,
                      bump_stop_clearance_rear=c1, bump_stop_k_rear=k1, bump_stop_k3_rear=k3)
    v0 = 1.0
    x0 = np.zeros(16)
    x0[[1, 3]] = -v0  # seat and body down at v0, the wheels at rest
    m = build_model(v, [d])
    X, _ = collect(NonlinearCar(m, opts, DT, substeps=10), np.zeros((401, 4)), x0=x0)
    s = X["X"][0, 2] - X["X"][0, 8]  # front-left compression is -travel: body minus wheel
    smax = -s.min()

    def energy_left(x):  # per corner: spring, stop, tyre (carrying the same force) at compression x
        dl = max(x - c1, 0.0)
        f = k * x + k1 * dl + k3 * dl ** 3
        return 4 * (0.5 * k * x ** 2 + 0.5 * k1 * dl ** 2 + 0.25 * k3 * dl ** 4 + f ** 2 / (2 * v.kt))

    e0 = 0.5 * (v.m + v.mp) * v0 ** 2
    expect = brentq(lambda x: energy_left(x) - e0, 0.0, 1.0)
    assert expect > c1 + 0.01  # deep into the stop
    assert abs(smax - expect) <= 2e-3 * expect, (smax, expect)


@pytest.mark.parametrize("rate", [0.0, 2e4])
def test_the_actuators_step_response_is_the_first_order_lag(rate):
    v = Vehicle()
    bw, u = 5.0, 1000.0
    tau = 1.0 / (2 * np.pi * bw)
    m = build_model(v, [GA_A])
    n = 300
    cmd = np.full((n + 1, 4), u)
    X, _ = collect(NonlinearCar(m, CarOptions(actuator_bandwidth_hz=bw, actuator_rate_limit=rate), DT),
                   np.zeros((n + 1, 4)), command=cmd)
    t = np.arange(n + 1) * DT
    if rate == 0.0:
        expect = u * (1 - np.exp(-t / tau))
        np.testing.assert_allclose(X["F"][0], np.broadcast_to(expect, (4, n + 1)), rtol=0, atol=1e-9 * u)
    else:  # a ramp at the rate limit until the lag asks for less, then the lag from there
        t1 = (u - rate * tau) / rate
        expect = np.where(t < t1, rate * t, u - rate * tau * np.exp(-(t - t1) / tau))
        # the limit is a correction to the lag, integrated to second order: measured 1.3e-4 of u at 1 kHz
        # (1e-5 with 4 substeps)
        np.testing.assert_allclose(X["F"][0], np.broadcast_to(expect, (4, n + 1)), rtol=0, atol=5e-4 * u)


# ---------------------------------------------------------------------------
# energy
# ---------------------------------------------------------------------------
def _curve_energy(c: Curve | None, x: np.ndarray) -> np.ndarray:
    """int_0^x y(s) ds of a piecewise linear curve (identity if None), segment by segment, exactly."""
    if c is None:
        return 0.5 * x ** 2
    xs = np.concatenate([[-np.inf], c.x[1:-1], [np.inf]])
    out = np.zeros_like(x)
    for j in range(len(c.slope)):
        a, b = np.clip(0.0, xs[j], xs[j + 1]), np.clip(x, xs[j], xs[j + 1])  # the part of [0, x] in segment j
        out += 0.5 * c.slope[j] * (b ** 2 - a ** 2) + c.intercept[j] * (b - a)
    return out


def test_with_the_road_held_still_the_dampers_work_equals_the_loss_of_mechanical_energy():
    v = Vehicle()
    opts = CarOptions(tyre_liftoff=True, damper_curve_front=DAMPER, spring_curve_rear=SPRING, **STOPS)
    q = bump_road(3.0, height=0.10)  # the bump is over by t = 0.26 s: the road is still from there
    m = build_model(v, [GA_P])
    X, contact = collect(NonlinearCar(m, opts, DT), q)
    x = X["X"][0]
    assert contact.liftoffs[0, 0] >= 1
    d = GA_P
    pos, vel = x[0::2], x[1::2]
    car = nl_oracle.Car.of(v, d, opts)  # the geometry (travel) and the static loads, written from Newton's laws
    s = np.array([car.travel(p) for p in pos.T]).T
    sv = np.array([car.travel(p) for p in vel.T]).T
    zs = pos[1] - v.xp * pos[3] - v.yp * pos[2]
    vs = vel[1] - v.xp * vel[3] - v.yp * vel[2]
    mass = np.array([v.mp, v.m, v.ix, v.iy, v.m_front, v.m_rear, v.m_front, v.m_rear])
    kin = 0.5 * (mass[:, None] * vel ** 2).sum(axis=0)
    pot = 0.5 * d.kp * (pos[0] - zs) ** 2
    power = d.cp * (vel[0] - vs) ** 2
    for i in range(4):
        kc, cc = (d.kf, d.cf) if i % 2 == 0 else (d.kr, d.cr)
        ax = ("front", "rear")[i % 2]
        pot += kc * _curve_energy(getattr(opts, f"spring_curve_{ax}"), s[i])
        st = opts.stops()[i]
        for dl, k1, k3 in ((-s[i] - st[0], st[1], st[2]), (s[i] - st[3], st[4], st[5])):
            dl = np.maximum(dl, 0.0)
            pot += 0.5 * k1 * dl ** 2 + 0.25 * k3 * dl ** 4
        dc = getattr(opts, f"damper_curve_{ax}")
        power += cc * (sv[i] if dc is None else dc(sv[i])) * sv[i]
        dt_ = pos[4 + i] - q[:, i]  # tyre: 1/2 kt d^2 in contact, then the static load's work in the air
        d0 = car.W[i] / v.kt
        pot += np.where(dt_ <= d0, 0.5 * v.kt * dt_ ** 2, 0.5 * v.kt * d0 ** 2 + car.W[i] * (dt_ - d0))
    energy = kin + pot
    a, b = 300, 2500  # from the road's standstill on
    work = np.trapezoid(power[a:b + 1], dx=DT)
    loss = energy[a] - energy[b]
    assert loss > 0.5 * energy[a]  # most of it dissipated
    # measured 5.5e-4 of the loss at 1 kHz: the stepper's second-order error at the switches and the trapezoid's
    # O(dt^2) on the sampled damper power
    assert abs(work - loss) <= 1e-3 * loss, (work, loss)
