"""core.simulate and the equations it shares: the fused kernel against the reference ISO 2631-1
pipeline, its filter cascade against scipy, the one output equation, the one force law with its
clip, and the typed episode result."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from susp_ros.core import iso2631
from susp_ros.core.control import clip_forces, force_limit, make_law, state_feedback
from susp_ros.core.evaluate import (
    EPISODE_KEYS,
    RESULT_KEYS,
    DesignResult,
    EpisodeConfig,
    evaluate,
    evaluate_one,
    time_histories,
)
from susp_ros.core.metrics import backward_jerk
from susp_ros.core.model import OUT, build_model, output_matrices, outputs
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.simulate import HAVE_FUSED, Controller

GA_P = PAPER_DESIGNS["paper-ga-passive"]
GA_A = PAPER_DESIGNS["paper-ga-active"]


# ---------------------------------------------------------------------------
# the fused kernel against the reference implementation (iso2631 on the time histories)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mode, design", [("passive", GA_P), ("active", GA_A)])
def test_fused_kernel_metrics_equal_the_iso2631_reference_on_the_same_response(mode, design):
    assert HAVE_FUSED  # numba is a dependency of the environment the tests run in
    cfg = EpisodeConfig(mode=mode, duration=4.0)
    fused = evaluate([design], cfg, method="modal").metrics
    _, y = time_histories(design, cfg)  # the stepper's response, every output signal
    fs = cfg.fs
    for who in ("seat", "body"):
        aw = iso2631.apply_weighting("Wk", y[f"{who}_acc"], fs)
        ref = {"wrms": iso2631.weighted_rms(aw), "mtvv": iso2631.mtvv(aw, fs), "vdv": iso2631.vdv(aw, fs)}
        for k, v in ref.items():
            np.testing.assert_allclose(fused[f"{who}_{k}"][0], v, rtol=1e-9, err_msg=f"{who}_{k}")
        np.testing.assert_allclose(fused[f"{who}_jerk_max"][0], np.abs(backward_jerk(y[f"{who}_acc"], fs)).max(),
                                   rtol=1e-9)
        np.testing.assert_allclose(fused[f"{who}_acc_max"][0], np.abs(y[f"{who}_acc"]).max(), rtol=1e-9)
    np.testing.assert_allclose(fused["seat_crest_factor"][0], iso2631.crest_factor(
        iso2631.apply_weighting("Wk", y["seat_acc"], fs)), rtol=1e-9)
    force = np.abs(np.stack([y[f"force_{i}"] for i in range(1, 5)])).max(axis=1)
    np.testing.assert_allclose(fused["actuator_force_max"][0], force, rtol=1e-9, atol=1e-12)
    if mode == "active":
        assert force.min() > 1.0  # the forces were really compared


@pytest.mark.parametrize("nsec", [1, 3, 4, 6])
def test_kernel_filter_cascade_is_scipy_sosfilt_bit_for_bit(nsec):
    from susp_ros.core.simulate.kernel import sos_step

    rng = np.random.default_rng(nsec)
    sos = np.vstack([scipy.signal.butter(2, 0.05 + 0.1 * i, output="sos") for i in range(nsec)])
    x = rng.standard_normal((2, 300))
    z = (0.0,) * (4 * nsec)
    flat = tuple(sos.ravel().tolist())
    out = np.empty_like(x)
    for j in range(x.shape[1]):
        w, z = sos_step(flat, z, (x[0, j], x[1, j]))
        out[:, j] = w
    np.testing.assert_array_equal(out, scipy.signal.sosfilt(sos, x, axis=-1))


def test_wk_filter_of_the_kernel_is_the_reference_filter():
    """The evaluator hands the kernel the sections of iso2631's Wk design at the plant rate."""
    from susp_ros.core.metrics import EpisodeAccumulator

    for fs in (500.0, 1000.0, 2000.0):
        np.testing.assert_array_equal(EpisodeAccumulator(1, fs).filter_sos, iso2631.weighting_sos("Wk", fs))


# ---------------------------------------------------------------------------
# the output equation, the force law and its limit
# ---------------------------------------------------------------------------
def test_output_equation_gives_the_accelerations_of_the_state_equation():
    m = build_model(Vehicle(), [GA_P, GA_A])
    Cx, Dq, Df = output_matrices(m)
    rng = np.random.default_rng(3)
    x, q, f = rng.standard_normal((2, 16, 5)), rng.standard_normal((4, 5)), rng.standard_normal((2, 4, 5))
    y = outputs(Cx, Dq, Df, x, q, f)
    xdot = m.A @ x + m.B @ q + m.G @ f  # x' = A x + B Q + G F (the road-rate input is zero here)
    np.testing.assert_allclose(y[:, OUT["seat_acc"]], xdot[:, 1], rtol=1e-12)
    np.testing.assert_allclose(y[:, OUT["body_acc"]], xdot[:, 3], rtol=1e-12)
    np.testing.assert_array_equal(y[:, OUT["force_2"]], f[:, 1])
    np.testing.assert_array_equal(y[:, OUT["road_3"]], np.broadcast_to(q[2], (2, 5)))
    # one sample as vectors (the plant node) is the same column (to the rounding of a batched product)
    np.testing.assert_allclose(outputs(Cx[1], Dq[1], Df[1], x[1, :, 2], q[:, 2], f[1, :, 2]), y[1, :, 2],
                               rtol=0, atol=1e-14 * np.abs(y).max())


def test_force_law_and_clip():
    K = np.random.default_rng(4).standard_normal((3, 4, 16))
    x = np.random.default_rng(5).standard_normal((3, 16))
    f = state_feedback(K, x)
    np.testing.assert_allclose(f, -np.stack([K[p] @ x[p] for p in range(3)]), rtol=1e-14)
    same, sat = clip_forces(f, None)
    assert same is f and not sat.any()
    lim = 0.5 * np.abs(f[1]).max()
    fc, sat = clip_forces(f, lim)
    assert np.abs(fc).max() <= lim and sat[1]
    np.testing.assert_array_equal(sat, np.any(np.abs(f) > lim, axis=1))
    keep = np.abs(f) <= lim
    np.testing.assert_array_equal(fc[keep], f[keep])
    # the stepper's controller and the laws use the same law and clip
    law = make_law("skyhook", Vehicle(), 3)
    fs, ss = Controller(K=law.K, limit=lim).force(x)
    ref, rs = clip_forces(law.force(x), lim)
    np.testing.assert_array_equal(fs, ref)
    np.testing.assert_array_equal(ss, rs)
    # the ROS parameter's 0 = no limit, converted once
    assert force_limit(0.0) is None and force_limit(25.0) == 25.0


# ---------------------------------------------------------------------------
# the typed episode result
# ---------------------------------------------------------------------------
def test_design_result_type_names_every_key_a_result_has():
    keys = DesignResult.__required_keys__ | DesignResult.__optional_keys__
    assert keys == set(RESULT_KEYS) | {"design", "out_of_bounds", "mode", "error", "controller", *EPISODE_KEYS}
    assert DesignResult.__optional_keys__ == {"controller", *EPISODE_KEYS}
    passive = evaluate_one(GA_P, EpisodeConfig(duration=1.0))
    active = evaluate_one(GA_A, EpisodeConfig(mode="active", duration=1.0))
    assert set(passive) == DesignResult.__required_keys__ | set(EPISODE_KEYS)
    assert set(active) == keys
    for r in (passive, active):
        assert all(type(r[k]) is float for k in ("seat_wrms", "seat_vdv", "objective"))
        assert type(r["feasible"]) is bool and len(r["travel_max"]) == 4 and len(r["g"]) == 17
    assert active["controller"]["name"] == "lqr"
