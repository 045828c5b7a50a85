"""Tests of susp_ros.core.frequency against oracles we did not write.

* python-control ``frequency_response`` / ``dcgain`` of the same state space, and the resolvent
  solved by scipy's LU at each frequency;
* closed forms: the seat as a single-DOF base-excited oscillator (any design, any feedback
  law), the symmetric car on an in-phase road as a quarter car carrying the seat;
* statics: at 0 Hz the passive car follows an in-phase road exactly;
* the second-order equations M, C, K with the road entering as Bq Q + Bqd Q' (tyre damper ct > 0);
* the time-domain simulator: steady-state sinusoid response, and the mean over random
  ISO 8608 episodes of the Wk-weighted seat acceleration and travel mean squares, which must
  agree with the spectral values within their sampling confidence interval.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from susp_ros.core import frequency as fq
from susp_ros.core import lqr
from susp_ros.core import spectral_comfort as sc
from susp_ros.core.discretize import discretize
from susp_ros.core.evaluate import EpisodeConfig, evaluate, time_histories
from susp_ros.core.metrics import FAILED_OBJECTIVE, Limits
from susp_ros.core.model import OUT, build_model, output_matrices
from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES, PAPER_DESIGNS, Design, Vehicle
from susp_ros.core.road import ISO8608Road, Road, sample_road
from susp_ros.core.simulate import modal_response
from susp_ros.errors import ParameterError

V = Vehicle()
GP = PAPER_DESIGNS["paper-ga-passive"]
GA = PAPER_DESIGNS["paper-ga-active"]
ALL_OUT = fq.FRF_OUTPUTS + fq.EXTRA_OUTPUTS


def _lqr(design: Design, vehicle: Vehicle = V) -> np.ndarray:
    m = build_model(vehicle, [design])
    return lqr.lqr_gain(m.A[0], m.G, lqr.log_weights())


def _random_designs(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.array([DESIGN_BOUNDS[k][0] for k in DESIGN_NAMES])
    hi = np.array([DESIGN_BOUNDS[k][1] for k in DESIGN_NAMES])
    return lo + rng.random((n, 6)) * (hi - lo)


def _skyhook_like_gain() -> np.ndarray:
    """A stabilising hand-written gain (not LQR): body-velocity feedback at every corner."""
    K = np.zeros((4, 16))
    for i, (x, y) in enumerate(((V.a, V.w), (-V.b, V.w), (V.a, -V.w), (-V.b, -V.w))):
        K[i, 3] = 3000.0                # body vertical velocity Z'
        K[i, 7] = -3000.0 * x           # pitch rate: corner velocity Z' - x theta' + y phi'
        K[i, 5] = 3000.0 * y            # roll rate
    return K


# ------------------------------------------------------------------ FRF oracles
@pytest.mark.parametrize("case", ["passive", "lqr", "skyhook-gain"])
def test_frf_equals_python_control(case):
    import control

    design = GA if case == "lqr" else GP
    K = {"passive": None, "lqr": _lqr(GA), "skyhook-gain": _skyhook_like_gain()}[case]
    m = build_model(V, [design])
    f = fq.log_grid(0.1, 100.0, 120)
    frf = fq.frequency_response(m, f, K=K, outputs=ALL_OUT)
    A, B, C, D = fq.closed_loop(m, K, ALL_OUT)
    # the oracle builds its closed loop itself from the model's matrices
    Cx, Dq, Df = output_matrices(m)
    assert np.allclose(A[0], m.A[0] - (0 if K is None else m.G @ K))
    sys = control.ss(A[0], B[0], C[0], D[0])
    ref = np.asarray(control.frequency_response(sys, 2 * np.pi * f).complex)
    scale = np.maximum(np.max(np.abs(ref), axis=-1, keepdims=True), 1e-300)  # per channel (force: 0 if passive)
    assert np.max(np.abs(frf.H[0] - ref) / scale) < 1e-9
    # and the direct-solve path of the module
    direct = fq.frequency_response(m, f, K=K, outputs=ALL_OUT, method="direct")
    assert np.max(np.abs(direct.H[0] - ref) / scale) < 1e-9


# ------------------------------------------------------------------ the tyre damper's road rate (ct > 0)
VCT = Vehicle(ct=2000.0)
CT_FREQS = np.array([0.5, 1.3, 4.0, 8.0, 12.0, 15.0, 30.0])
CT_OUT = ("seat_acc", "body_acc", "pitch_acc", "roll_acc", *(f"travel_{c}" for c in fq.CORNERS),
          *(f"tyre_defl_{c}" for c in fq.CORNERS), *(f"tyre_load_{c}" for c in fq.CORNERS))


def _second_order_frf(m, f):
    """The FRF of the passive car from its second-order equations alone, written here:
    (-w^2 M + j w C + K) q = (Bq + j w Bqd) Q, then the outputs as the model's docstring defines them
    (accelerations -w^2 q, travel z_body(corner) - Z_i, tyre deflection Z_i - Q_i, tyre load -Kt deflection)."""
    corners = [(VCT.a, VCT.w), (-VCT.b, VCT.w), (VCT.a, -VCT.w), (-VCT.b, -VCT.w)]
    H = np.empty((len(CT_OUT), 4, f.size), dtype=complex)
    for k, w in enumerate(2 * np.pi * f):
        q = np.linalg.solve(-w * w * m.M + 1j * w * m.C[0] + m.K[0], m.Bq + 1j * w * m.Bqd)  # (8 dof, 4 inputs)
        acc = -w * w * q
        rows = [acc[0], acc[1], acc[3], acc[2]]                       # seat, body, pitch, roll
        rows += [q[1] - x * q[3] + y * q[2] - q[4 + i] for i, (x, y) in enumerate(corners)]
        defl = [q[4 + i] - np.eye(4)[i] for i in range(4)]
        rows += defl + [-VCT.kt * d for d in defl]
        H[:, :, k] = np.array(rows)
    return H


def test_frf_with_tyre_damping_equals_the_second_order_equations():
    """ct = 2000 N s/m: the FRF (modal and direct) equals the solve of M, C, K with the road entering as
    Bq Q + Bqd Q'; without the road-rate input (the frequency domain before the plan) it does not (by up to
    ~50 %, the issue's reproduction), so the oracle can tell."""
    from dataclasses import replace

    m = build_model(VCT, [GP])
    assert np.any(m.Bqd) and np.any(m.Bd)
    ref = _second_order_frf(m, CT_FREQS)
    scale = np.max(np.abs(ref), axis=-1, keepdims=True)
    for method in ("modal", "direct"):
        got = fq.frequency_response(m, CT_FREQS, outputs=CT_OUT, method=method).H[0]
        assert np.max(np.abs(got - ref) / scale) < 1e-9, method
    old = fq.frequency_response(replace(m, Bd=np.zeros_like(m.Bd)), CT_FREQS, outputs=CT_OUT).H[0]
    i, j = CT_OUT.index("seat_acc"), 0
    assert np.max(np.abs(old[i, j] - ref[i, j]) / np.abs(ref[i, j])) > 0.3
    # ct = 0: the same oracle, and the frequency domain's matrices are the model's B and D untouched
    m0 = build_model(V, [GP])
    assert np.max(np.abs(fq.frequency_response(m0, CT_FREQS, outputs=CT_OUT).H[0] - _second_order_frf(m0, CT_FREQS))
                  / scale) < 1e-9
    A, B, C, D = fq.closed_loop(m0, None, CT_OUT)
    assert np.array_equal(B[0], m0.B)


def test_closed_loop_frf_with_tyre_damping_equals_python_control():
    """LQR closed loop, ct = 2000: python-control's FRF of x' = (A - G K) x + [B Bd] [Q; Q'],
    y = (Cx - Df K) x + Dq Q, built here from the model's matrices, gives H = H_Q + j w H_Q'."""
    import control

    from susp_ros.core.plan import EpisodePlan

    m = build_model(VCT, [GA])
    K = _lqr(GA, VCT)
    Cx, Dq, Df = output_matrices(m)
    names = {"travel": "travel", "tyre_defl": "tyre_defl"}
    rows = []
    for o in CT_OUT[:12]:
        q_, _, c = o.rpartition("_")
        rows.append(OUT[f"{names[q_]}_{fq.CORNERS.index(c) + 1}"] if q_ in names else OUT[o])
    C = Cx[0, rows] - Df[0, rows] @ K
    sys = control.ss(m.A[0] - m.G @ K, np.hstack([m.B, m.Bd]), C, np.hstack([Dq[0, rows], np.zeros((12, 4))]))
    w = 2 * np.pi * CT_FREQS
    R = np.asarray(control.frequency_response(sys, w).complex)             # (12, 8, nf)
    ref = R[:, :4] + 1j * w * R[:, 4:]
    plan = EpisodePlan.build(VCT, [GA], mode="active", law="lqr")          # the same LQR, by the plan
    got = fq.frequency_response(plan, CT_FREQS, outputs=CT_OUT[:12]).H[0]
    scale = np.max(np.abs(ref), axis=-1, keepdims=True)
    assert np.max(np.abs(got - ref) / scale) < 1e-9


def test_closed_loop_output_rows_are_the_models():
    """seat_acc of the closed loop is the model's acceleration row with F = -K x substituted."""
    K = _lqr(GA)
    m = build_model(V, [GA])
    Cx, Dq, Df = output_matrices(m)
    A, B, C, D = fq.closed_loop(m, K, ("seat_acc", "body_acc", "travel_FR", "tyre_load_RL", "force_RR"))
    assert np.allclose(C[0, 1], Cx[0, OUT["body_acc"]] - Df[0, OUT["body_acc"]] @ K)
    assert np.allclose(C[0, 2], Cx[0, OUT["travel_3"]])
    assert np.allclose(C[0, 3], -V.kt * Cx[0, OUT["tyre_defl_2"]]) and D[0, 3, 1] == pytest.approx(V.kt)
    assert np.allclose(C[0, 4], -K[3])


def test_frf_equals_scipy_linear_solve_siso():
    """H(jw) = C (jw I - A)^-1 B + D by scipy's LU solve, one path at a time.

    scipy's ``signal.freqresp`` was the oracle here once: it evaluates a StateSpace through its
    zeros/poles form, computed from the characteristic polynomial of a 16-state system, whose
    accuracy depends on the machine's LAPACK (a fresh machine gave 1.3e-4 at 1.1 Hz where this one
    gave 1e-5). The resolvent solved by LU at each frequency is backward stable: its error is
    eps times the condition number of (jw I - A), computed below and used as the bound.
    """
    from scipy import linalg

    m = build_model(V, [GP])
    f = np.array([0.3, 1.1, 4.9, 10.2, 33.0])
    frf = fq.frequency_response(m, f)
    A, B, C, D = fq.closed_loop(m, None, fq.FRF_OUTPUTS)
    n = A.shape[-1]
    for out, inp in (("seat_acc", "FR"), ("pitch_acc", "RL"), ("tyre_load_FL", "FL"), ("travel_RR", "FL")):
        i, j = fq.FRF_OUTPUTS.index(out), fq.FRF_INPUTS.index(inp)
        for w, got in zip(2 * np.pi * f, frf.get(out, inp), strict=True):
            Z = 1j * w * np.eye(n) - A[0]
            h = C[0][i] @ linalg.solve(Z, B[0][:, j]) + D[0][i, j]
            scale = np.abs(C[0][i]) @ np.abs(linalg.solve(Z, B[0][:, j])) + abs(D[0][i, j])
            bound = 1e3 * np.finfo(float).eps * np.linalg.cond(Z) * scale
            assert abs(got - h) <= bound, (out, inp, w / (2 * np.pi), abs(got - h), bound)


def test_population_is_vectorised_and_independent():
    X = _random_designs(7)
    f = fq.log_grid(0.2, 50.0, 40)
    together = fq.frequency_response(build_model(V, X), f).H
    for p in range(7):
        alone = fq.frequency_response(build_model(V, X[p]), f).H[0]
        assert np.allclose(together[p], alone, rtol=1e-12, atol=0)


def test_nearly_defective_designs_fall_back_to_direct_solve(monkeypatch):
    m = build_model(V, _random_designs(3))
    f = fq.log_grid(0.1, 100.0, 30)
    modal = fq.frequency_response(m, f).H
    monkeypatch.setattr(fq, "_COND_MAX", 1.0)  # every design counts as nearly defective
    assert fq.modal_form(*fq.closed_loop(m)).direct.all()
    assert np.allclose(fq.frequency_response(m, f).H, modal, rtol=1e-9)


# ------------------------------------------------------------------ closed forms
@pytest.mark.parametrize("case", ["passive", "lqr"])
def test_seat_is_a_single_dof_base_excited_oscillator(case):
    """seat acc / seat-base acc = (cp s + kp) / (mp s^2 + cp s + kp), whatever the suspension law."""
    d = GP if case == "passive" else GA
    K = None if case == "passive" else _lqr(GA)
    f = fq.log_grid(0.1, 100.0, 80)
    frf = fq.frequency_response(build_model(V, [d]), f, K=K)
    s = 2j * np.pi * f
    T = (d.cp * s + d.kp) / (V.mp * s ** 2 + d.cp * s + d.kp)
    for inp in fq.FRF_INPUTS:
        # seat base at (xp, -yp): z = Z - xp theta - yp phi
        base = frf.get("body_acc", inp) - V.xp * frf.get("pitch_acc", inp) - V.yp * frf.get("roll_acc", inp)
        assert np.allclose(frf.get("seat_acc", inp), T * base, rtol=1e-9, atol=1e-12)


def test_symmetric_car_on_in_phase_road_is_a_quarter_car_with_the_seat():
    """Textbook quarter car Z/Q = kt (cs+k) / [(ms s^2+cs+k)(mu s^2+cs+k+kt) - (cs+k)^2]
    with ms = (M + mp T_seat) / 4 (the seat on the body), for a = b, front = rear, seat at the CG."""
    veh = Vehicle(a=1.34, b=1.34, m_front=72.0, m_rear=72.0, xp=0.0, yp=0.0)
    d = Design(kp=100000, cp=600, kf=60000, cf=1800, kr=60000, cr=1800)
    f = fq.log_grid(0.1, 100.0, 150)
    frf = fq.frequency_response(build_model(veh, [d]), f, outputs=ALL_OUT)

    def inphase(name):
        return sum(frf.get(name, i) for i in fq.FRF_INPUTS)

    s = 2j * np.pi * f
    Tp = (d.cp * s + d.kp) / (veh.mp * s ** 2 + d.cp * s + d.kp)
    ms = (veh.m + veh.mp * Tp) / 4.0
    mu, k, c, kt = veh.m_front, d.kf, d.cf, veh.kt
    den = (ms * s ** 2 + c * s + k) * (mu * s ** 2 + c * s + k + kt) - (c * s + k) ** 2
    Z = kt * (c * s + k) / den
    Zu = kt * (ms * s ** 2 + c * s + k) / den
    tol = dict(rtol=1e-9, atol=1e-9)
    assert np.allclose(inphase("body_acc"), s ** 2 * Z, **tol)
    assert np.allclose(inphase("seat_acc"), s ** 2 * Tp * Z, **tol)
    for c_ in fq.CORNERS:
        assert np.allclose(inphase(f"travel_{c_}"), Z - Zu, **tol)
        assert np.allclose(inphase(f"tyre_defl_{c_}"), Zu - 1.0, **tol)
        assert np.allclose(inphase(f"tyre_load_{c_}"), -kt * (Zu - 1.0), rtol=1e-9, atol=1e-4)
        assert np.allclose(inphase(f"wheel_disp_{c_}"), Zu, **tol)
    assert np.max(np.abs(inphase("pitch_acc"))) < 1e-8 and np.max(np.abs(inphase("roll_acc"))) < 1e-8


def test_static_gain_passive_body_follows_the_road():
    X = np.vstack([GP.as_array(), _random_designs(4, seed=3)])
    frf = fq.frequency_response(build_model(V, X), [0.0], outputs=ALL_OUT)
    H = frf.H[..., 0].sum(axis=2)  # in-phase road: all four inputs
    idx = {o: i for i, o in enumerate(ALL_OUT)}
    for o in ("seat_disp", "body_disp", *(f"wheel_disp_{c}" for c in fq.CORNERS)):
        assert np.allclose(H[:, idx[o]], 1.0, rtol=0, atol=1e-12), o
    for o in ("seat_acc", "body_acc", "pitch_acc", "roll_acc", "pitch", "roll",
              *(f"{q}_{c}" for q in ("travel", "tyre_defl") for c in fq.CORNERS)):
        assert np.allclose(H[:, idx[o]], 0.0, rtol=0, atol=1e-9), o
    for c in fq.CORNERS:  # N per m of road: Kt = 2e5 times a deflection of ~1e-15
        assert np.allclose(H[:, idx[f"tyre_load_{c}"]], 0.0, rtol=0, atol=1e-9 * V.kt)
    # one wheel at a time: the travel FRFs of the individual inputs vanish at 0 Hz too (a rigid body on springs)
    # one wheel raised alone: the four dynamic tyre loads balance (no net static load change)
    single = frf.H[..., 0]
    for j in range(4):
        net = sum(single[:, idx[f"tyre_load_{c}"], j] for c in fq.CORNERS)
        assert np.max(np.abs(net)) < 1e-9 * V.kt


def test_static_gain_closed_loop_equals_control_dcgain():
    import control

    K = _lqr(GA)
    m = build_model(V, [GA])
    frf = fq.frequency_response(m, [0.0], K=K, outputs=ALL_OUT)
    A, B, C, D = fq.closed_loop(m, K, ALL_OUT)
    ref = control.dcgain(control.ss(A[0], B[0], C[0], D[0]))
    assert np.allclose(frf.H[0, :, :, 0], ref, rtol=1e-9, atol=1e-12)


def test_track_response_adds_the_delayed_rear_wheel():
    f = np.array([0.5, 2.0, 7.5])
    frf = fq.frequency_response(build_model(V, [GP]), f)
    tau = V.wheelbase / 15.0
    T = fq.track_response(frf, tau)
    e = np.exp(-2j * np.pi * f * tau)
    assert np.allclose(T[0, 0, 0], frf.get("seat_acc", "FL") + frf.get("seat_acc", "RL") * e)
    assert np.allclose(T[0, 0, 1], frf.get("seat_acc", "FR") + frf.get("seat_acc", "RR") * e)


# ------------------------------------------------------------------ spectral integration
def _road(cls="C", speed=20.0, **kw):
    return ISO8608Road(cls, speed, a=V.a, b=V.b, **kw)


_RMS_KEYS = [k for k in sc.SPECTRAL_KEYS if "freq" not in k] + ["travel_rms", "tyre_defl_rms", "tyre_load_rms"]


@pytest.mark.parametrize("speed", [10.0, 40.0])
def test_quadrature_is_converged_to_1e_4(speed):
    X = np.vstack([_random_designs(40, seed=5), [d.as_array() for d in PAPER_DESIGNS.values()],
                   [[120000, 400, 75000, 875, 70000, 875]]])  # least damped corner of the box
    m = build_model(V, X)
    K = lqr.lqr_gains(m.A, m.G, lqr.log_weights())[0]
    for KK in (None, K):
        ref = sc.spectral_metrics(m, _road(speed=speed), KK, quadrature=sc.Quadrature(120, 8)).metrics
        got = sc.spectral_metrics(m, _road(speed=speed), KK).metrics
        for k in _RMS_KEYS:
            assert np.max(np.abs(got[k] / ref[k] - 1.0)) < 1e-4, k


def test_spectral_integral_equals_brute_force_with_python_control():
    """Independent integration: control's FRF on a dense linear grid (1.8 mHz), Simpson's rule."""
    import control

    road = _road("B", 25.0)
    m = build_model(V, [GP])
    A, B, C, D = fq.closed_loop(m, None, ("seat_acc", "travel_FL", "tyre_defl_RR"))
    f = np.linspace(25.0 * road.n_min, 25.0 * road.n_max, 40001)
    H = np.asarray(control.frequency_response(control.ss(A[0], B[0], C[0], D[0]), 2 * np.pi * f).complex)
    e = np.exp(-2j * np.pi * f * road.tau)
    S = np.abs(H[:, 0] + H[:, 1] * e) ** 2 + np.abs(H[:, 2] + H[:, 3] * e) ** 2  # (3, nf)
    Gq = road.psd(f / 25.0) / 25.0
    wk2 = np.abs(fq.iso2631.analog_response("Wk", f)) ** 2
    res = sc.spectral_metrics(m, road).metrics
    from scipy.integrate import simpson as trap
    assert math.sqrt(trap(S[0] * Gq * wk2, f)) == pytest.approx(res["seat_wrms"][0], rel=1e-4)
    assert math.sqrt(trap(S[0] * Gq, f)) == pytest.approx(res["seat_acc_rms"][0], rel=1e-4)
    assert math.sqrt(trap(S[1] * Gq, f)) == pytest.approx(res["travel_rms"][0, 0], rel=1e-4)
    assert math.sqrt(trap(S[2] * Gq, f)) == pytest.approx(res["tyre_defl_rms"][0, 3], rel=1e-4)


def test_rms_scales_with_the_square_root_of_the_road_class():
    m = build_model(V, [GP])
    a = sc.spectral_metrics(m, _road("A")).metrics
    e = sc.spectral_metrics(m, _road("E")).metrics
    for k in _RMS_KEYS:
        assert np.allclose(e[k], 16.0 * a[k], rtol=1e-12), k  # Gd(n0): 4096e-6 / 16e-6 = 256


def test_numba_kernel_equals_numpy_path_and_threads_do_not_matter():
    m = build_model(V, _random_designs(50, seed=2))
    K = lqr.lqr_gains(m.A, m.G, lqr.log_weights())[0]
    for KK in (None, K):
        ref = sc.spectral_metrics(m, _road(), KK, method="numpy", threads=1).metrics
        for kw in (dict(threads=1), dict(threads=2, chunk=7)):
            got = sc.spectral_metrics(m, _road(), KK, **kw).metrics
            for k in _RMS_KEYS + ["force_rms", "objective"]:
                assert np.allclose(got[k], ref[k], rtol=1e-12, atol=0), k


def test_coherent_tracks():
    """rho = 1: both tracks identical, so a left/right symmetric car (seat on the centre line) does not roll;
    the result equals one track driving all four wheels."""
    veh = Vehicle(yp=0.0)
    m = build_model(veh, [GP])
    road = ISO8608Road("C", 20.0, a=veh.a, b=veh.b)
    one = sc.spectral_metrics(m, road, coherence=1.0).metrics
    ind = sc.spectral_metrics(m, road).metrics
    assert one["roll_acc_rms"][0] < 1e-6 * ind["roll_acc_rms"][0]
    q = sc.Quadrature()
    f, w = q.nodes(20.0 * road.n_min, 20.0 * road.n_max)
    frf = fq.frequency_response(m, f, outputs=("seat_acc",))
    T = fq.track_response(frf, road.tau)[0, 0]
    gq = road.psd(f / 20.0) / 20.0 * w * np.abs(fq.iso2631.analog_response("Wk", f)) ** 2
    assert math.sqrt(np.sum(np.abs(T[0] + T[1]) ** 2 * gq)) == pytest.approx(one["seat_wrms"][0], rel=1e-10)
    part = sc.spectral_metrics(m, road, coherence=lambda n: np.exp(-n / 0.2)).metrics
    assert ind["seat_wrms"][0] < part["seat_wrms"][0] < one["seat_wrms"][0] or \
        one["seat_wrms"][0] < part["seat_wrms"][0] < ind["seat_wrms"][0]


# ------------------------------------------------------------------ constraints
def test_spectral_constraints_by_hand():
    r = sc.spectral_metrics(build_model(V, [GP]), _road()).one(0)
    L = Limits()
    g = r["g"]
    assert g[0] == pytest.approx(r["seat_wrms"] - L.seat_wrms)
    for i in range(4):
        assert g[1 + i] == pytest.approx(3 * r["travel_rms"][i] - L.travel)
        assert g[6 + i] == pytest.approx(3 * r["tyre_defl_rms"][i] - L.tyre_defl)
        assert g[10 + i] is None
    assert g[5] == pytest.approx(3 * r["seat_acc_rms"] - L.seat_acc)
    assert g[15] is None
    assert g[16] == pytest.approx(r["rear_ride_freq_hz"] - r["front_ride_freq_hz"])
    pen = sum(max(0.0, v) for v in g if v is not None)
    assert r["objective"] == pytest.approx(r["seat_wrms"] + L.alpha * pen)
    assert r["feasible"] == all(v <= 0 for v in g if v is not None)
    assert r["g_applied"] == [f"g{i}" for i in (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 17)]
    # tyre load = kt * deflection, ratio to the static load
    from susp_ros.core.metrics import static_wheel_loads
    assert np.allclose(r["tyre_load_rms"], V.kt * np.array(r["tyre_defl_rms"]))
    assert np.allclose(np.array(r["tyre_load_ratio_rms"]) * static_wheel_loads(build_model(V, [GP])),
                       r["tyre_load_rms"])


def test_unstable_feedback_fails_only_that_candidate():
    m = build_model(V, [GP, GP])
    K = np.zeros((2, 4, 16))
    K[1, :, 3] = -40000.0  # positive body-velocity feedback: unstable
    res = sc.spectral_metrics(m, _road(), K)
    assert res.metrics["objective"][1] == FAILED_OBJECTIVE and not res.metrics["feasible"][1]
    assert np.isnan(res.metrics["seat_wrms"][1]) and res.one(1)["error"]
    assert np.isfinite(res.metrics["seat_wrms"][0]) and res.one(0)["error"] is None
    passive = sc.spectral_metrics(build_model(V, [GP]), _road()).metrics
    assert res.metrics["seat_wrms"][0] == pytest.approx(passive["seat_wrms"][0], rel=1e-12)


@pytest.mark.parametrize("kw, match", [
    (dict(K=np.zeros((3, 16))), "shape"),
    (dict(K=np.full((4, 16), np.nan)), "non-finite"),
    (dict(outputs=("seat_jerk",)), "unknown FRF output"),
    (dict(freqs=[-1.0]), ">= 0"),
    (dict(method="bogus"), "method"),
])
def test_bad_frf_arguments(kw, match):
    with pytest.raises(ParameterError, match=match):
        fq.frequency_response(build_model(V, [GP]), **{"freqs": [1.0], **kw})


def test_bad_spectral_arguments():
    m = build_model(V, [GP])
    from susp_ros.core.road import Bump
    with pytest.raises(ParameterError, match="ISO8608Road"):
        sc.spectral_metrics(m, Bump(height=0.05, length=1.0))
    with pytest.raises(ParameterError, match="coherence"):
        sc.spectral_metrics(m, _road(), coherence=1.5)
    with pytest.raises(ParameterError, match="Quadrature"):
        sc.Quadrature(0, 6)


# ------------------------------------------------------------------ against the time domain
class _Sine(Road):
    """A test road: A sin(2 pi f t) under one wheel, flat elsewhere."""

    def __init__(self, corner: int, freq: float, amp: float = 0.01) -> None:
        self.corner, self.freq, self.amp = corner, freq, amp

    def sample(self, t):
        t = np.asarray(t, dtype=float)
        q = np.zeros(t.shape + (4,))
        qd = np.zeros(t.shape + (4,))
        w = 2 * np.pi * self.freq
        q[..., self.corner] = self.amp * np.sin(w * t)
        qd[..., self.corner] = self.amp * w * np.cos(w * t)
        return q, qd

    @property
    def duration_hint(self) -> float:
        return 10.0


def _sine_errors(design, K, mode, fs):
    outs = ("seat_acc", "body_acc", "pitch_acc", "roll_acc", "travel_FR", "tyre_defl_FL")
    errs = []
    for corner, freq in ((0, 1.3), (3, 4.7), (2, 11.0)):
        cfg = EpisodeConfig(road=_Sine(corner, freq), duration=12.0, mode=mode, fs=fs, controller_rate=fs)
        t, y = time_histories(design, cfg)
        sel = t >= 10.0
        basis = np.stack([np.sin(2 * np.pi * freq * t[sel]), np.cos(2 * np.pi * freq * t[sel])], axis=1)
        frf = fq.frequency_response(build_model(V, [design]), [freq], K=K, outputs=outs)
        for o in outs:
            name = {"travel_FR": "travel_3", "tyre_defl_FL": "tyre_defl_1"}.get(o, o)
            (a, b), *_ = np.linalg.lstsq(basis, y[name][sel], rcond=None)
            # input A sin(wt) = A Im(e^{jwt}) -> y = A Im(H e^{jwt}) = A (Re H sin wt + Im H cos wt)
            h = frf.get(o, fq.FRF_INPUTS[corner])[0]
            errs.append(abs(complex(a, b) / 0.01 - h) / max(abs(h), 1e-3 * np.max(np.abs(frf.H))))
    return np.array(errs)


def test_time_domain_sinusoid_steady_state_equals_frf_passive():
    """Amplitude and phase of the simulated steady state (last 2 s of 12 s, least squares on sin/cos),
    three frequencies and wheels, six outputs: equal to the FRF within 0.2 %."""
    assert np.max(_sine_errors(GP, None, "passive", 1000.0)) < 2e-3


def test_time_domain_sinusoid_steady_state_converges_to_closed_loop_frf():
    """The time domain's controller is sampled (force from the previous state, held over a step), the FRF
    uses the continuous law F = -K x: the difference (up to ~7 % at 1 kHz for the paper's high-gain LQR)
    is first order in the step, so it falls four-fold at 4 kHz."""
    K = _lqr(GA)
    e1 = _sine_errors(GA, K, "active", 1000.0)
    e4 = _sine_errors(GA, K, "active", 4000.0)
    assert np.max(e1) < 0.1
    assert np.max(e4) < 0.025
    assert np.all(e4 < e1 / 3.5) and np.all(e4 > e1 / 4.5)


def _ms_window(design, road, t1, t2, mode="passive", vehicle=V):
    """Time-domain mean squares over [t1, t2] of one episode of the batch evaluator (seat_wrms^2 over the
    window from the sums of squares of two episodes, 0..t1 and 0..t2, which share their first t1 seconds)
    and of the travel and tyre deflection from the core's modal simulator (road rate included)."""
    fs = 1000.0
    r1, r2 = (evaluate([design], EpisodeConfig(vehicle=vehicle, road=road, duration=T, mode=mode)
                       ).metrics["seat_wrms"][0] for T in (t1, t2))
    n1, n2 = int(round(t1 * fs)) + 1, int(round(t2 * fs)) + 1
    seat = (r2 ** 2 * n2 - r1 ** 2 * n1) / (n2 - n1)
    m = build_model(vehicle, [design])
    disc = discretize(m.A, m.B, m.G, 1.0 / fs, Bd=m.Bd)
    Cx, Dq, _ = output_matrices(m)
    rows = [OUT[f"{k}_{i}"] for k in ("travel", "tyre_defl") for i in range(1, 5)]
    _, q, _ = sample_road(road, t2, fs)
    acc = np.zeros(8)

    def consume(k0, Y):
        k = np.arange(k0, k0 + Y.shape[2])
        acc[:] += (Y[0][:, k >= n1] ** 2).sum(axis=1)

    K = None if mode == "passive" else _lqr(design, vehicle)[None]
    modal_response(disc, q, K, Cx[:, rows], Dq[:, rows], consume)
    return seat, acc / (n2 - n1)


@pytest.mark.parametrize("ct", [0.0, 2000.0])
def test_time_domain_random_roads_agree_with_spectral_within_confidence_interval(ct):
    """12 ISO 8608 class C episodes at 20 m/s (seeds 0..11), each averaged over t = 5..65 s (the start-up
    transient discarded), paper GA passive design, without and with a tyre damper (ct = 2000 N s/m, whose
    road-rate input the time domain has always had).  The mean of the episodes' mean squares must contain the
    spectral value within its 99.9 % confidence interval (Student t, 11 degrees of freedom); the interval is
    about +-5 % (seat), +-9 % (travel) and +-6 % (tyre deflection) here, so the test can fail: with ct = 2000
    the spectral values without the road rate (seat_wrms^2 -8 %, tyre deflection^2 -30 %) lie outside it."""
    from dataclasses import replace

    vehicle = Vehicle(ct=ct)
    n_ep, t1, t2 = 12, 5.0, 65.0
    seat, wheel = [], []
    for seed in range(n_ep):
        road = _road("C", 20.0, seed=seed, n_components=300)
        s_, t_ = _ms_window(GP, road, t1, t2, vehicle=vehicle)
        seat.append(s_)
        wheel.append(t_)
    seat, wheel = np.array(seat), np.array(wheel)
    m = build_model(vehicle, [GP])
    spec = sc.spectral_metrics(m, _road("C", 20.0)).metrics
    tq = stats.t.ppf(0.9995, n_ep - 1)
    checks = [("seat_wrms^2", seat, spec["seat_wrms"][0] ** 2, "seat_wrms", None)]
    checks += [(f"{k}^2 {c}", wheel[:, 4 * j + i], spec[k][0, i] ** 2, k, i)
               for j, k in enumerate(("travel_rms", "tyre_defl_rms")) for i, c in enumerate(fq.CORNERS)]
    old = sc.spectral_metrics(replace(m, Bd=np.zeros_like(m.Bd)), _road("C", 20.0)).metrics if ct else None
    outside = []
    for name, samples, target, key, i in checks:
        mean = samples.mean()
        half = tq * samples.std(ddof=1) / math.sqrt(n_ep)
        assert half < 0.12 * target, (name, half / target)       # a meaningful interval
        assert abs(mean - target) <= half, (name, mean, target, half)
        if old is not None:
            o = old[key][0] if i is None else old[key][0, i]
            outside.append(abs(mean - o ** 2) > half)
    if old is not None:  # the frequency domain without the road rate is refused by the same intervals
        assert outside[0] and all(outside[5:]), outside
