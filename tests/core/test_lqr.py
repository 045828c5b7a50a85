"""LQR design: an independent Riccati solution, a closed-form scalar case, failures."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from susp_ros.core.lqr import DEFAULT_LOG_WEIGHTS, WEIGHT_GROUPS, log_weights, lqr_gain, lqr_gains
from susp_ros.core.model import N_STATE, build_model
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.errors import LQRDesignError, ParameterError

VEH = Vehicle()


@pytest.fixture(scope="module")
def model():
    return build_model(VEH, [PAPER_DESIGNS["paper-ga-active"], PAPER_DESIGNS["paper-sa-active"],
                             PAPER_DESIGNS["paper-ga-passive"]])


def test_default_weights_are_the_issues():
    w = log_weights()
    expect = np.zeros(16)
    expect[[0, 1, 3, 4, 5, 6, 7]] = [11.30, 9.08, 9.48, 12.25, 9.60, 12.25, 9.60]
    np.testing.assert_array_equal(w, expect)
    assert set(DEFAULT_LOG_WEIGHTS) == set(WEIGHT_GROUPS)
    assert sorted(i for g in WEIGHT_GROUPS.values() for i in g) == list(range(N_STATE))


def test_log_weights_override_one_group():
    w = log_weights({"wheel_disp": 3.0})
    assert np.all(w[[8, 10, 12, 14]] == 3.0)
    assert w[0] == 11.30


@pytest.mark.parametrize("r", [1.0, 1e-2])
def test_gain_matches_independent_riccati_solution(model, r):
    w = log_weights()
    Q = np.diag(10.0 ** w)
    R = r * np.eye(4)
    for p in range(model.size):
        A, G = model.A[p], model.G
        K = lqr_gain(A, G, w, r)
        X = scipy.linalg.solve_continuous_are(A, G, Q, R)
        K_ref = np.linalg.solve(R, G.T @ X)
        np.testing.assert_allclose(K, K_ref, rtol=1e-6, atol=1e-6 * np.abs(K_ref).max())
        # Riccati residual of the solution that produced K_ref (relative to Q's scale)
        res = A.T @ X + X @ A - X @ G @ np.linalg.solve(R, G.T @ X) + Q
        assert np.abs(res).max() < 1e-6 * np.abs(Q).max()
        # K is the stationarity condition R K = G^T X of the Riccati solution
        assert np.abs(R @ K - G.T @ X).max() < 1e-6 * np.abs(G.T @ X).max()
        lam = np.linalg.eigvals(A - G @ K)
        assert lam.real.max() < 0


def test_gain_is_large_as_the_issue_says(model):
    """Default weights need forces of several kN: the gains are large."""
    K = lqr_gain(model.A[0], model.G, log_weights())
    assert np.abs(K).max() > 1e4


def test_scalar_closed_form_on_decoupled_system():
    """16 decoupled scalar plants x_i' = a_i x_i + b_i u_i: K_ii = (a + sqrt(a^2 + b^2 q / r)) / b."""
    rng = np.random.default_rng(0)
    a = -rng.uniform(0.5, 3.0, size=16)
    a[[0, 2]] = [0.7, 2.0]  # two open-loop unstable, actuated states
    b = np.zeros(16)
    b[:4] = [1.5, 0.3, 2.0, 0.8]
    G = np.zeros((16, 4))
    G[np.arange(4), np.arange(4)] = b[:4]
    A = np.diag(a)
    logw = rng.uniform(-2.0, 4.0, size=16)
    r = 0.5
    K = lqr_gain(A, G, logw, r)
    q = 10.0 ** logw
    expect = np.zeros((4, 16))
    for i in range(4):
        expect[i, i] = (a[i] + np.sqrt(a[i] ** 2 + b[i] ** 2 * q[i] / r)) / b[i]
    np.testing.assert_allclose(K, expect, rtol=1e-9, atol=1e-9)
    # closed-loop poles a - b K = -sqrt(a^2 + b^2 q / r)
    np.testing.assert_allclose(np.sort(np.diag(A - G @ K)[:4]),
                               np.sort(-np.sqrt(a[:4] ** 2 + b[:4] ** 2 * q[:4] / r)), rtol=1e-9)


def uncontrollable_unstable() -> tuple[np.ndarray, np.ndarray]:
    """A with an unstable state that no actuator reaches: no stabilising Riccati solution."""
    A = -np.eye(16)
    A[15, 15] = 0.5
    G = np.zeros((16, 4))
    G[:4, :4] = np.eye(4)
    return A, G


def test_uncontrollable_unstable_pair_raises_lqr_design_error():
    A, G = uncontrollable_unstable()
    with pytest.raises(LQRDesignError, match="LQR") as ei:
        lqr_gain(A, G, np.zeros(16))
    assert str(ei.value)  # a message, not a bare exception


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_weights_raise_parameter_error(model, bad):
    w = log_weights()
    w[3] = bad
    with pytest.raises(ParameterError, match="LQR weights"):
        lqr_gain(model.A[0], model.G, w)


def test_wrong_weight_shape_raises(model):
    with pytest.raises(ParameterError, match="16"):
        lqr_gain(model.A[0], model.G, np.zeros(15))


@pytest.mark.parametrize("r", [0.0, -1.0, np.nan, np.inf])
def test_bad_control_weight_raises(model, r):
    with pytest.raises(ParameterError, match="control weight r"):
        lqr_gain(model.A[0], model.G, log_weights(), r)


@pytest.mark.parametrize("groups, match", [
    ({"seat_accel": 3.0}, "unknown LQR weight 'seat_accel'"),
    ({"roll": float("nan")}, r"^lqr\.log_weight\.roll = nan must be finite"),
    ({"pitch": 17.0}, r"^lqr\.log_weight\.pitch = 17\.0 must be in \[-6, 16\]"),
    ({"pitch": -7.0}, r"^lqr\.log_weight\.pitch = -7\.0 must be in \[-6, 16\]"),
])
def test_log_weights_validation(groups, match):
    with pytest.raises(ParameterError, match=match):
        log_weights(groups)


def test_population_keeps_going_when_one_candidate_fails(model):
    # the real G with an A whose unstable mode it cannot reach: zero the row coupling
    A = np.stack([model.A[0], model.A[0].copy(), model.A[1]])
    A[1] = -np.eye(16)
    A[1, 0, 0] = 1.0  # seat position unstable, and G has no entry in the seat rows
    assert np.all(model.G[0:2] == 0)
    w = log_weights()
    K, errors = lqr_gains(A, model.G, w)
    assert K.shape == (3, 4, 16)
    assert errors[0] is None and errors[2] is None
    assert isinstance(errors[1], str) and "LQR" in errors[1]
    assert np.all(np.isnan(K[1]))
    np.testing.assert_array_equal(K[0], lqr_gain(model.A[0], model.G, w))
    np.testing.assert_array_equal(K[2], lqr_gain(model.A[1], model.G, w))


def test_population_per_design_weights(model):
    w = np.stack([log_weights(), log_weights({"seat_disp": 8.0}), log_weights()])
    K, errors = lqr_gains(model.A, model.G, w)
    assert errors == [None, None, None]
    np.testing.assert_array_equal(K[1], lqr_gain(model.A[1], model.G, w[1]))
    assert not np.allclose(K[1], lqr_gain(model.A[1], model.G, w[0]))


def test_nonfinite_gain_and_unstabilised_loop_are_reported(monkeypatch, model):
    """lqr_gain's own post-checks on what python-control returns."""
    import control

    monkeypatch.setattr(control, "lqr", lambda A, B, Q, R: (np.full((4, 16), np.nan), None, None))
    with pytest.raises(LQRDesignError, match="non-finite"):
        lqr_gain(model.A[0], model.G, log_weights())
    monkeypatch.setattr(control, "lqr", lambda A, B, Q, R: (np.zeros((4, 16)) - 1e6 * model.G.T, None, None))
    with pytest.raises(LQRDesignError, match="does not stabilise"):
        lqr_gain(model.A[0], model.G, log_weights())
