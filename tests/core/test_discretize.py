"""Exact discretisation (FOH road, ZOH force) against a tight adaptive ODE solver.

The oracle is ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-11, atol 1e-13) on
the continuous model, with the road evaluated exactly at the solver's times.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from susp_ros.core.discretize import discretize
from susp_ros.core.lqr import log_weights, lqr_gain
from susp_ros.core.model import build_model
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.road import PaperDoubleDepression, sample_road
from susp_ros.core.simulate import Stepper
from susp_ros.errors import ParameterError

VEH = Vehicle()
FS = 1000.0
DT = 1.0 / FS
ODE = dict(method="DOP853", rtol=1e-11, atol=1e-13)


@pytest.fixture(scope="module")
def model():
    return build_model(VEH, [PAPER_DESIGNS["paper-ga-passive"], PAPER_DESIGNS["paper-sa-active"]])


def run_stepper(disc, q, f=None, x0=None):
    """States at every sample (N+1, P, 16) for road samples q (N+1, 4) or (N+1, P, 4)."""
    P = disc.Phi.shape[0]
    st = Stepper(disc, x0)
    xs = [st.x.copy()]
    for k in range(q.shape[0] - 1):
        fk = np.zeros((P, 4)) if f is None else f[k]
        st.step(q[k], q[k + 1], fk)
        xs.append(st.x.copy())
    return np.array(xs)


def ode_segments(A, B, G, x0, t, road, force=None):
    """Integrate x' = A x + B road(t) + G force(k) segment by segment between samples.

    Integrating each sample interval separately keeps the solver exact across
    kinks of a piecewise-linear input and jumps of a piecewise-constant force.
    """
    xs = [x0]
    x = x0
    for k in range(len(t) - 1):
        fk = np.zeros(G.shape[1]) if force is None else force[k]

        def rhs(tt, xx, fk=fk):
            return A @ xx + B @ road(tt) + G @ fk

        sol = solve_ivp(rhs, (t[k], t[k + 1]), x, **ODE)
        assert sol.success
        x = sol.y[:, -1]
        xs.append(x)
    return np.array(xs)


def test_paper_road_matches_adaptive_solver(model):
    """FOH on the (smooth, not piecewise linear) paper road: small, O(dt^2) error."""
    road = PaperDoubleDepression()
    duration = 3.0
    t, q, _ = sample_road(road, duration, FS)
    disc = discretize(model.A, model.B, model.G, DT)
    xd = run_stepper(disc, q)
    for p in range(model.size):
        A = model.A[p]

        def rhs(tt, xx, A=A):
            return A @ xx + model.B @ road.sample(tt)[0]

        sol = solve_ivp(rhs, (0.0, duration), np.zeros(16), t_eval=t, max_step=0.01, **ODE)
        assert sol.success
        xc = sol.y.T
        # per state, relative to that state's largest value over the episode.
        # Measured at 1 kHz: positions 1.8e-6 .. 4.3e-6, body/seat velocities
        # 3.4e-6 .. 5.3e-6, wheel velocities 1.1e-5 .. 1.7e-5 (the wheels see the
        # road's curvature, which a first-order hold misses, most directly); the
        # error falls 4x when the rate doubles (next test).  A ZOH road would be
        # off by ~1e-2, a wrong input matrix by O(1).
        scale = np.abs(xc).max(axis=0)
        err = np.abs(xd[:, p] - xc).max(axis=0) / scale
        assert err[0::2].max() < 1e-5, (p, err)
        assert err[1::2].max() < 3e-5, (p, err)


def test_foh_error_is_second_order_in_dt(model):
    """Halving the step divides the FOH error on a curved road by ~4."""
    road = PaperDoubleDepression()
    duration = 1.0
    A = model.A[0]

    def rhs(tt, xx):
        return A @ xx + model.B @ road.sample(tt)[0]

    sol = solve_ivp(rhs, (0.0, duration), np.zeros(16), dense_output=True, max_step=0.01, **ODE)
    errs = []
    for fs in (250.0, 500.0):
        t, q, _ = sample_road(road, duration, fs)
        disc = discretize(model.A[:1], model.B, model.G, 1.0 / fs)
        xd = run_stepper(disc, q)[:, 0]
        xc = sol.sol(t).T
        errs.append(np.abs(xd - xc).max() / np.abs(xc).max())
    ratio = errs[0] / errs[1]
    assert 3.0 < ratio < 5.0, errs


def test_foh_exact_for_ramp_road(model):
    """A road linear in time is reproduced exactly (to solver tolerance) from any initial state."""
    rates = np.array([0.02, -0.01, 0.015, 0.03])  # m/s
    offset = np.array([0.001, -0.002, 0.0, 0.003])
    n = 400
    t = np.arange(n + 1) * DT
    q = offset + t[:, None] * rates
    rng = np.random.default_rng(0)
    x0 = rng.normal(size=(model.size, 16)) * 1e-3
    disc = discretize(model.A, model.B, model.G, DT)
    xd = run_stepper(disc, q, x0=x0)
    for p in range(model.size):
        A = model.A[p]
        sol = solve_ivp(lambda tt, xx, A=A: A @ xx + model.B @ (offset + tt * rates), (0.0, t[-1]), x0[p],
                        t_eval=t, **ODE)
        xc = sol.y.T
        np.testing.assert_allclose(xd[:, p], xc, rtol=0, atol=1e-10 * np.abs(xc).max())


def test_foh_exact_for_piecewise_linear_road(model):
    """Random samples linearly interpolated: FOH is exact between every pair of samples."""
    rng = np.random.default_rng(1)
    n = 60
    t = np.arange(n + 1) * DT
    q = np.cumsum(rng.normal(size=(n + 1, 4)) * 1e-4, axis=0)

    def road(tt):
        return np.array([np.interp(tt, t, q[:, i]) for i in range(4)])

    disc = discretize(model.A, model.B, model.G, DT)
    xd = run_stepper(disc, q)
    for p in range(model.size):
        xc = ode_segments(model.A[p], model.B, model.G, np.zeros(16), t, road)
        np.testing.assert_allclose(xd[:, p], xc, rtol=0, atol=1e-10 * np.abs(xc).max())


def test_zoh_exact_for_constant_force(model):
    F = np.array([300.0, -200.0, 150.0, 400.0])
    n = 500
    t = np.arange(n + 1) * DT
    disc = discretize(model.A, model.B, model.G, DT)
    P = model.size
    f = np.broadcast_to(F, (n, P, 4))
    xd = run_stepper(disc, np.zeros((n + 1, 4)), f=f)
    for p in range(P):
        A = model.A[p]
        sol = solve_ivp(lambda tt, xx, A=A: A @ xx + model.G @ F, (0.0, t[-1]), np.zeros(16), t_eval=t, **ODE)
        xc = sol.y.T
        # exact up to the solver's own tolerance (worst element ~1.1e-10 of the max)
        np.testing.assert_allclose(xd[:, p], xc, rtol=0, atol=1e-9 * np.abs(xc).max())
    # the discrete steady state of a held force is the continuous one, -A^-1 G F
    for p in range(P):
        x_ss_d = np.linalg.solve(np.eye(16) - disc.Phi[p], disc.Gd[p] @ F)
        x_ss_c = -np.linalg.solve(model.A[p], model.G @ F)
        np.testing.assert_allclose(x_ss_d, x_ss_c, rtol=1e-7, atol=1e-9 * np.abs(x_ss_c).max())


def test_zoh_exact_for_piecewise_constant_force_with_feedback(model):
    """LQR forces from the sampled state, held over each step, on a piecewise-linear road:
    the discrete update is exact, so the ODE fed with the same held forces agrees."""
    A = model.A[1]
    K = lqr_gain(A, model.G, log_weights())
    disc = discretize(model.A[1:], model.B, model.G, DT)
    n = 100
    t = np.arange(n + 1) * DT
    q = np.cumsum(np.random.default_rng(2).normal(size=(n + 1, 4)) * 2e-4, axis=0)

    def road(tt):
        return np.array([np.interp(tt, t, q[:, i]) for i in range(4)])

    st = Stepper(disc)
    xs, fs_ = [st.x[0].copy()], []
    for k in range(n):
        f = -(K @ st.x[0])
        fs_.append(f)
        st.step(q[k], q[k + 1], f[None])
        xs.append(st.x[0].copy())
    xd = np.array(xs)
    xc = ode_segments(A, model.B, model.G, np.zeros(16), t, road, np.array(fs_))
    np.testing.assert_allclose(xd, xc, rtol=0, atol=1e-9 * np.abs(xc).max())
    assert np.abs(np.array(fs_)).max() > 10.0  # the forces really acted


def test_transition_matrix_is_matrix_exponential(model):
    disc = discretize(model.A, model.B, model.G, DT)
    for p in range(model.size):
        np.testing.assert_allclose(disc.Phi[p], scipy.linalg.expm(model.A[p] * DT), rtol=1e-12, atol=1e-14)
    # FOH weights of a constant road add up to the ZOH input matrix int_0^dt e^{As} ds B
    n = 16
    Maug = np.zeros((n + 4, n + 4))
    Maug[:n, :n] = model.A[0] * DT
    Maug[:n, n:] = model.B * DT
    zoh = scipy.linalg.expm(Maug)[:n, n:]
    np.testing.assert_allclose(disc.Bq0[0] + disc.Bq1[0], zoh, rtol=1e-11, atol=1e-16)


def test_discretize_accepts_2d_and_3d():
    m = build_model(VEH, PAPER_DESIGNS["paper-ga-passive"])
    d2 = discretize(m.A[0], m.B, m.G, DT)
    d3 = discretize(m.A, m.B, m.G, DT)
    assert d2.Phi.shape == d3.Phi.shape == (1, 16, 16)
    np.testing.assert_array_equal(d2.Phi, d3.Phi)
    assert d3.dt == DT


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf")])
def test_bad_step_rejected(dt):
    m = build_model(VEH, PAPER_DESIGNS["paper-ga-passive"])
    with pytest.raises(ParameterError, match="dt"):
        discretize(m.A, m.B, m.G, dt)
