"""The LQR designed on the plant with the actuator's lag (``lqr.actuator_model: lag``), against oracles.

* closed form of the limit: as the bandwidth grows, the gain on the delivered forces vanishes and the
  effective gain ``(I + K_F)^-1 K_x`` (the delivered force when the lag is instantaneous) tends to the
  ideal-actuator gain;
* optimality: on the lagged plant, the closed-loop cost ``J = x0^T P x0`` of the lag-designed gain,
  with ``P`` from a Lyapunov solve (scipy, not our code) of each closed loop, is at most that of the
  ideal-designed gain for every initial state (``P_ideal - P_lag`` positive semi-definite), and equals
  python-control's Riccati solution;
* the episode: the stepper feeds back the delivered forces with the gain's last columns (a recursion
  written here from scipy's zero-order-hold discretisation of the augmented plant);
* the option: default ideal (the gain bit for bit that of ``lqr_gain`` before the option), refused
  without a lag, refused by the frequency domain.
"""
from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from susp_ros.core.evaluate import EpisodeConfig, evaluate
from susp_ros.core.lqr import augmented_plant, log_weights, lqr_gain
from susp_ros.core.model import build_model
from susp_ros.core.nonlinear import CarOptions, NonlinearCar, nonlinear_response
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.plan import EpisodePlan
from susp_ros.errors import ParameterError

GA_A = PAPER_DESIGNS["paper-ga-active"]
V = Vehicle()


def _plant():
    m = build_model(V, [GA_A])
    return m, m.A[0], m.G


def _cost_matrix(Aa, Ba, Qa, R, K):
    """P of J = x0^T P x0 for u = -K x on x' = Aa x + Ba u (inf if the loop is unstable)."""
    Acl = Aa - Ba @ K
    if np.linalg.eigvals(Acl).real.max() >= 0.0:
        return None
    return scipy.linalg.solve_continuous_lyapunov(Acl.T, -(Qa + K.T @ R @ K))


def test_with_a_very_high_bandwidth_the_lag_designed_gain_tends_to_the_ideal_one():
    _, A, G = _plant()
    w = log_weights()
    K0 = lqr_gain(A, G, w)
    errs, kf = [], []
    for f in (100.0, 1000.0, 10000.0):
        K = lqr_gain(A, G, w, tau=1.0 / (2 * np.pi * f))
        assert K.shape == (4, 20)
        Keff = np.linalg.solve(np.eye(4) + K[:, 16:], K[:, :16])
        errs.append(np.abs(Keff - K0).max() / np.abs(K0).max())
        kf.append(np.abs(K[:, 16:]).max())
    # measured 0.13, 0.016, 0.0016: first order in tau
    assert errs[0] > errs[1] > errs[2] and errs[2] < 5e-3 and errs[1] / errs[2] > 5.0
    assert kf[0] > kf[1] > kf[2] and kf[2] < 2e-3


@pytest.mark.parametrize("bandwidth", [5.0, 10.0, 20.0])
def test_on_the_lagged_plant_the_lag_designed_lqr_costs_no_more_than_the_ideal_designed_one(bandwidth):
    _, A, G = _plant()
    w = log_weights()
    tau = 1.0 / (2 * np.pi * bandwidth)
    Aa, Ba = augmented_plant(A, G, tau)
    Qa = np.zeros((20, 20))
    Qa[:16, :16] = np.diag(10.0 ** w)
    R = np.eye(4)
    K_lag = lqr_gain(A, G, w, tau=tau)
    K_ideal = np.hstack([lqr_gain(A, G, w), np.zeros((4, 4))])  # blind to the delivered forces
    P_lag = _cost_matrix(Aa, Ba, Qa, R, K_lag)
    assert P_lag is not None
    _, S, _ = control.lqr(Aa, Ba, Qa, R)  # python-control's Riccati solution is the lag gain's cost
    np.testing.assert_allclose(P_lag, S, rtol=0, atol=1e-9 * np.abs(S).max())
    P_ideal = _cost_matrix(Aa, Ba, Qa, R, K_ideal)
    if P_ideal is None:  # the ideal-designed gain destabilises the lagged plant (5 Hz): infinite cost
        assert bandwidth == 5.0
        return
    gap = np.linalg.eigvalsh(P_ideal - P_lag)
    assert gap.min() >= -1e-9 * np.abs(P_lag).max()  # no initial state costs more with the lag design
    assert np.trace(P_ideal) > np.trace(P_lag) * (1.0 + 1e-3)  # and it really is better


def test_the_stepper_feeds_back_the_delivered_forces_with_the_gains_last_columns():
    m, A, G = _plant()
    f = 10.0
    tau = 1.0 / (2 * np.pi * f)
    K = lqr_gain(A, G, log_weights(), tau=tau)
    dt = 1e-3
    x0 = np.zeros(16)
    x0[2], x0[3], x0[8] = 0.02, -0.1, 0.01  # body up and sinking, a wheel up: the law has work to do
    X, F = [], []
    nonlinear_response(NonlinearCar(m, CarOptions(actuator_bandwidth_hz=f), dt), np.zeros((801, 4)),
                       lambda k0, x, fd, fc: (X.append(x.copy()), F.append(fd.copy())), K[None], x0=x0)
    X, F = np.concatenate(X, axis=2)[0], np.concatenate(F, axis=2)[0]
    Aa, Ba = augmented_plant(A, G, tau)
    Phi, Gd, _, _, _ = scipy.signal.cont2discrete((Aa, Ba, np.eye(20), np.zeros((20, 4))), dt, method="zoh")
    z = np.concatenate([x0, np.zeros(4)])
    ref = np.empty((20, 801))
    for k in range(801):
        ref[:, k] = z
        z = Phi @ z + Gd @ (-K @ z)
    np.testing.assert_allclose(X, ref[:16], rtol=0, atol=1e-9 * np.abs(ref[:16]).max())
    np.testing.assert_allclose(F, ref[16:], rtol=0, atol=1e-9 * np.abs(ref[16:]).max())
    assert np.abs(ref[16:]).max() > 100.0


def test_the_option_ideal_by_default_lag_needs_a_bandwidth_and_the_frequency_domain_refuses_it():
    lag = CarOptions(actuator_bandwidth_hz=10.0)
    ideal = EpisodePlan.build(V, [GA_A], mode="active", law="lqr", options=lag)
    _, A, G = _plant()
    np.testing.assert_array_equal(ideal.K[0], lqr_gain(A, G, log_weights()))
    plan = EpisodePlan.build(V, [GA_A], mode="active", law="lqr", options=lag, lqr_actuator_model="lag")
    np.testing.assert_array_equal(plan.K[0], lqr_gain(A, G, log_weights(), tau=lag.actuator_tau))
    with pytest.raises(ParameterError, match="vehicle.actuator_bandwidth_hz > 0"):
        EpisodeConfig(lqr_actuator_model="lag")
    with pytest.raises(ParameterError, match="must be one of ideal, lag"):
        EpisodeConfig(lqr_actuator_model="fast", options=lag)
    with pytest.raises(ParameterError, match="lqr.actuator_model = ideal"):
        plan.linear_gain()
    # a rebuilt plan keeps the model the gain was designed on
    np.testing.assert_array_equal(plan.rebuilt().K, plan.K)


def test_an_episode_with_the_lag_designed_lqr_runs_and_rides_better_than_the_ideal_designed_one_on_the_lag():
    """The batch evaluator with lqr.actuator_model = lag on a 5 Hz actuator (where the ideal-designed gain
    destabilises the lagged plant, as the Lyapunov test shows) gives a finite episode with no error, and a
    lower seat a_w than the ideal-designed gain on the same car (measured 0.159 against 0.305 m/s^2 over the
    paper's road in 3 s, the unstable mode still small)."""
    lag = CarOptions(actuator_bandwidth_hz=5.0)
    cfg = EpisodeConfig(mode="active", controller="lqr", options=lag, duration=3.0)
    ok = evaluate([GA_A], cfg.replace(lqr_actuator_model="lag"))
    assert ok.errors == [None] and np.isfinite(ok.metrics["seat_wrms"][0])
    bad = evaluate([GA_A], cfg)
    assert ok.metrics["seat_wrms"][0] < 0.8 * bad.metrics["seat_wrms"][0]
