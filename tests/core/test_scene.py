"""The car view's geometry (core/scene.py) against oracles it does not share code with.

* orientation: scipy's Rotation from the Euler angles (extrinsic x then y: roll then pitch);
* lengths: the suspension line is the model's suspension travel and the tyre line the tyre
  deflection, both from the output equation (``output_matrices`` / ``outputs``);
* the road profile: the rear wheel runs on the front wheel's track, so in the road frame the
  profile drawn under the rear wheel lies on the one drawn under the front wheel.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from susp_ros.core.model import OUTPUT_NAMES, build_model, output_matrices, outputs
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.road import PaperDoubleDepression, sample_road
from susp_ros.core.scene import SceneGeometry, car_scene, road_profiles, roll_pitch_quaternion
from susp_ros.errors import ParameterError

V = Vehicle()


def _random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = rng.normal(0.0, 0.02, 16)
    x[4] = rng.uniform(-0.05, 0.05)  # roll
    x[6] = rng.uniform(-0.05, 0.05)  # pitch
    return x, rng.normal(0.0, 0.03, 4), rng.normal(0.0, 2000.0, 4)


@pytest.mark.parametrize("seed", range(5))
def test_quaternion_is_scipy_roll_then_pitch(seed: int) -> None:
    rng = np.random.default_rng(seed)
    roll, pitch = rng.uniform(-1.0, 1.0, 2)
    got = roll_pitch_quaternion(roll, pitch)
    want = Rotation.from_euler("xyz", [roll, pitch, 0.0]).as_quat()  # (x, y, z, w), extrinsic x then y
    assert np.allclose(got * np.sign(got[3]), want * np.sign(want[3]), atol=1e-12, rtol=0)
    assert abs(np.linalg.norm(got) - 1.0) < 1e-12


def test_model_signs_are_rep103_roll_and_pitch() -> None:
    """A small roll lifts the left side, a small pitch lowers the nose: as the model's z(x, y) = Z - x theta + y phi."""
    eps = 1e-4
    r = Rotation.from_quat(roll_pitch_quaternion(eps, 0.0))
    assert r.apply([0.0, 1.0, 0.0])[2] == pytest.approx(np.sin(eps), abs=1e-15)  # left up
    r = Rotation.from_quat(roll_pitch_quaternion(0.0, eps))
    assert r.apply([1.0, 0.0, 0.0])[2] == pytest.approx(-np.sin(eps), abs=1e-15)  # nose down


@pytest.mark.parametrize("seed", range(5))
def test_scene_lengths_are_the_model_outputs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, q, f = _random_state(rng)
    g = SceneGeometry(force_scale=2e-4)
    s = car_scene(V, x, q, f, t=1.25, speed=20.0, geometry=g)
    model = build_model(V, [PAPER_DESIGNS["paper-ga-passive"]])
    cx, dq, df = output_matrices(model)
    y = outputs(cx[0], dq[0], df[0], x, q, f)
    out = {n: y[i] for i, n in enumerate(OUTPUT_NAMES)}
    for i in range(4):
        travel = s.corners[i, 2] - s.wheels[i, 2] - (g.corner_height - g.wheel_radius)
        assert travel == pytest.approx(out[f"travel_{i + 1}"], abs=1e-12)
        defl = s.wheels[i, 2] - s.contacts[i, 2] - g.wheel_radius
        assert defl == pytest.approx(out[f"tyre_defl_{i + 1}"], abs=1e-12)
        assert s.wheels[i, 2] - g.wheel_radius == pytest.approx(x[8 + 2 * i], abs=1e-12)
        assert s.forces[i, 1, 2] - s.forces[i, 0, 2] == pytest.approx(2e-4 * f[i], abs=1e-12)
        assert np.array_equal(s.forces[i, 0], s.corners[i])
    assert s.body_position[2] - g.body_height == pytest.approx(x[2], abs=1e-12)
    assert s.seat[2] - g.seat_height == pytest.approx(x[0], abs=1e-12)
    assert s.seat[:2].tolist() == [V.xp, -V.yp]
    assert s.travel == 25.0
    # wheel x, y: the model's corners (FL, RL, FR, RR)
    assert s.wheels[:, :2].tolist() == [[V.a, V.w], [-V.b, V.w], [V.a, -V.w], [-V.b, -V.w]]


def test_rotated_box_agrees_with_linear_corners_to_second_order() -> None:
    x = np.zeros(16)
    x[2], x[4], x[6] = 0.01, 0.02, -0.015
    g = SceneGeometry()
    s = car_scene(V, x, np.zeros(4), np.zeros(4), 0.0, 20.0, g)
    rot = Rotation.from_quat(s.body_quaternion)
    for i in range(4):
        p = np.array([s.corners[i, 0], s.corners[i, 1], 0.0])
        z_rot = rot.apply(p)[2] + x[2]
        assert abs(z_rot - (s.corners[i, 2] - g.corner_height)) < 1e-5  # y phi theta^2 / 2 ~ 2e-6 m


def test_road_profile_of_the_rear_wheel_lies_on_the_front_track() -> None:
    fs = 1000.0
    road = PaperDoubleDepression(a=V.a, b=V.b)
    t, q, _ = sample_road(road, 3.0, fs)
    speed = road.speed
    now = 1.2
    prof = road_profiles(V, t, q, now, speed, behind=30.0, ahead=4.0)
    travel = speed * now
    for front, rear in ((0, 1), (2, 3)):
        fx = travel + prof[front][:, 0]
        rx = travel + prof[rear][:, 0]
        common = np.intersect1d(np.round(fx, 9), np.round(rx, 9))
        assert common.size > 500
        zf = dict(zip(np.round(fx, 9), prof[front][:, 2], strict=True))
        zr = dict(zip(np.round(rx, 9), prof[rear][:, 2], strict=True))
        assert max(abs(zf[c] - zr[c]) for c in common) < 1e-12
        assert prof[front][:, 1].tolist() == [V.w if front == 0 else -V.w] * len(prof[front])
    # the window: nothing further than 30 m behind or 4 m ahead of its wheel; the point at the wheel is Q(now)
    for i, p in enumerate(prof):
        rel = p[:, 0] - [V.a, -V.b, V.a, -V.b][i]
        assert rel.min() >= -30.0 - 1e-9 and rel.max() <= 4.0 + 1e-9
        k = int(round(now * fs))
        at = np.argmin(np.abs(rel))
        assert abs(rel[at]) < 1e-9 and p[at, 2] == q[k, i]


def test_bad_shapes_and_geometry_are_refused() -> None:
    with pytest.raises(ParameterError):
        car_scene(V, np.zeros(15), np.zeros(4), np.zeros(4), 0.0, 20.0)
    with pytest.raises(ParameterError):
        SceneGeometry(wheel_radius=float("nan"))
