"""Tests of susp_ros.core.road.

Oracles are independent of the implementation:
* paper road: values worked out by hand from the formula printed in the
  paper's "Road Profile" section (h = 0.05 m, lambda = 20 m, V = 20 m/s,
  a + b = 2.68 m so tau = 0.134 s, right delay 0.2 s);
* ISO 8608: the displacement PSD Gd(n) = Gd(n0) (n/n0)^-2 with n0 = 0.1
  cycle/m and the class table (class C 256e-6 m^3), estimated from generated
  profiles with scipy.signal.welch;
* rates: numerical derivative (np.gradient) of the elevations.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from susp_ros.core.road import (
    Bump,
    ISO8608Road,
    MeasuredRoad,
    PaperDoubleDepression,
    Pothole,
    Road,
    Step,
    make_road,
    sample_road,
)
from susp_ros.errors import ConfigError, RoadFileError

FL, RL, FR, RR = 0, 1, 2, 3
H, LAM, V = 0.05, 20.0, 20.0
TAU = (1.524 + 1.156) / 20.0          # 0.134 s
RD = 0.2


def assert_rate_is_derivative(t: np.ndarray, q: np.ndarray, qd: np.ndarray, omega: float) -> None:
    """qd equals the numerical derivative of q (np.gradient, central differences).

    ``omega`` (rad/s) is the highest angular frequency of the signal.  Where the
    second derivative of q is smooth, central differences are accurate to
    (omega dt)^2 / 6 relative; next to a jump of the second derivative (edges of
    a 1 - cos event) only to about omega dt relative.  Check both: the loose
    bound everywhere and the tight bound on all but a handful of samples.
    The end points (one-sided differences) are excluded.
    """
    dt = t[1] - t[0]
    err = np.abs(np.gradient(q, t, axis=0) - qd)[1:-1]
    scale = np.abs(qd).max()
    assert err.max() <= omega * dt * scale
    tight = err <= (omega * dt) ** 2 * scale
    assert np.count_nonzero(~tight) <= 8 * q.shape[-1], np.count_nonzero(~tight)



# --------------------------------------------------------------------------
# paper road
# --------------------------------------------------------------------------
def test_paper_tau_is_0134() -> None:
    assert PaperDoubleDepression().tau == pytest.approx(0.134, abs=1e-15)


def test_paper_key_instants_front_left() -> None:
    road = PaperDoubleDepression()
    t = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0])
    q, qd = road.sample(t)
    # Q1 = h/2 (1 - cos(2 pi t)), peaks at lambda/(2V) = 0.5 s and 1.5 s
    np.testing.assert_allclose(q[:, FL], [0.0, 0.025, 0.05, 0.025, 0.0, 0.05, 0.0], atol=1e-15)
    # dQ1/dt = h/2 * 2 pi * sin(2 pi t): +-0.05 pi at quarter periods
    np.testing.assert_allclose(qd[:, FL], [0.0, 0.05 * math.pi, 0.0, -0.05 * math.pi, 0.0, 0.0, 0.0],
                               atol=1e-14)


def test_paper_delays_of_other_corners() -> None:
    road = PaperDoubleDepression()
    # each corner peaks at 0.5 s plus its delay
    q, _ = road.sample(np.array([0.5, 0.5 + 0.134, 0.5 + 0.2, 0.5 + 0.334]))
    assert q[0, FL] == pytest.approx(H, abs=1e-12)
    assert q[1, RL] == pytest.approx(H, abs=1e-12)
    assert q[2, FR] == pytest.approx(H, abs=1e-12)
    assert q[3, RR] == pytest.approx(H, abs=1e-12)
    # before their delay the other corners are still flat
    q0, qd0 = road.sample(np.array([0.1]))
    assert q0[0, FL] > 0.0
    assert q0[0, RL] == q0[0, FR] == q0[0, RR] == 0.0
    assert np.all(qd0[0, 1:] == 0.0)
    # at t = 0.3 s: RL = Q1(0.166), FR = Q1(0.1), RR = 0 (0.3 < 0.334)
    q3, _ = road.sample(0.3)
    assert q3.shape == (4,)
    assert q3[RL] == pytest.approx(0.025 * (1 - math.cos(2 * math.pi * 0.166)), rel=1e-12)
    assert q3[FR] == pytest.approx(0.025 * (1 - math.cos(2 * math.pi * 0.1)), rel=1e-12)
    assert q3[RR] == 0.0


def test_paper_support_is_exactly_t0_to_t0_plus_2lambda_over_v() -> None:
    t0 = 0.37
    road = PaperDoubleDepression(start_time=t0, right_delay=0.0, a=0.0, b=0.0)
    end = t0 + 2 * LAM / V
    eps = 1e-9
    q, qd = road.sample(np.array([t0 - eps, t0, t0 + 1e-6, end - 1e-6, end, end + eps]))
    assert q[0, FL] == 0.0 and qd[0, FL] == 0.0
    assert q[1, FL] == 0.0                            # starts from zero
    assert q[2, FL] > 0.0 and q[3, FL] > 0.0          # inside
    assert q[4, FL] == pytest.approx(0.0, abs=1e-15)  # ends at zero
    assert q[5, FL] == 0.0 and qd[5, FL] == 0.0
    t = np.linspace(-1.0, 4.0, 50001)
    qq, qqd = road.sample(t)
    outside = (t < t0) | (t > end)
    assert np.all(qq[outside] == 0.0) and np.all(qqd[outside] == 0.0)
    assert np.all(qq[~outside] >= 0.0)
    nz = t[qq[:, FL] > 0.0]
    assert nz.min() == pytest.approx(t0, abs=2e-4)
    assert nz.max() == pytest.approx(end, abs=2e-4)


def test_paper_rate_matches_numerical_derivative() -> None:
    road = PaperDoubleDepression(start_time=0.1)
    t = np.linspace(0.0, 3.0, 300001)          # dt = 1e-5 s
    q, qd = road.sample(t)
    assert_rate_is_derivative(t, q, qd, 2 * math.pi * V / LAM)
    assert np.abs(qd).max() == pytest.approx(0.05 * math.pi, rel=1e-6)


def test_paper_sign_gives_true_depressions_and_duration() -> None:
    up = PaperDoubleDepression()
    down = PaperDoubleDepression(sign=-1.0)
    t = np.linspace(0, 3, 301)
    np.testing.assert_array_equal(down.sample(t)[0], -up.sample(t)[0])
    np.testing.assert_array_equal(down.sample(t)[1], -up.sample(t)[1])
    assert down.sample(0.5)[0][FL] == pytest.approx(-H)
    assert up.duration_hint == pytest.approx(2.0 + 0.2 + 0.134)
    with pytest.raises(ConfigError, match="sign"):
        PaperDoubleDepression(sign=0.5)


def test_shapes_and_immutability() -> None:
    road = PaperDoubleDepression()
    q, qd = road.sample(np.zeros((3, 5)))
    assert q.shape == qd.shape == (3, 5, 4)
    assert isinstance(road, Road)
    with pytest.raises(AttributeError):
        road.h = 1.0  # type: ignore[misc]


# --------------------------------------------------------------------------
# bump, pothole, step
# --------------------------------------------------------------------------
def test_bump_and_pothole() -> None:
    bump = Bump(height=0.1, length=2.0, speed=10.0, start_time=1.0, right_delay=0.05)
    # duration 0.2 s, peak at start + 0.1 s
    q, qd = bump.sample(np.array([0.999, 1.1, 1.1 + bump.tau, 1.15, 1.1 + 0.05, 1.2001]))
    assert q[0, FL] == 0.0
    assert q[1, FL] == pytest.approx(0.1)
    assert q[2, RL] == pytest.approx(0.1)
    assert q[4, FR] == pytest.approx(0.1)
    # at a quarter period after the peak: half height, rate -h/2 * 2 pi / T
    assert q[3, FL] == pytest.approx(0.05)
    assert qd[3, FL] == pytest.approx(-0.05 * 2 * math.pi / 0.2)
    assert q[5, FL] == 0.0
    pot = Pothole(depth=0.1, length=2.0, speed=10.0, start_time=1.0, right_delay=0.05)
    t = np.linspace(0.0, 2.0, 2001)
    np.testing.assert_array_equal(pot.sample(t)[0], -bump.sample(t)[0])
    np.testing.assert_array_equal(
        pot.sample(t)[0], Bump(-0.1, 2.0, 10.0, 1.0, 0.05).sample(t)[0])
    assert pot.height == -0.1
    assert pot.duration_hint == pytest.approx(1.0 + 0.2 + 0.05 + 2.68 / 10.0)


def test_bump_rate_matches_numerical_derivative() -> None:
    bump = Bump(height=-0.03, length=0.5, speed=15.0, start_time=0.2)
    t = np.linspace(0.0, 0.6, 60001)
    q, qd = bump.sample(t)
    assert_rate_is_derivative(t, q, qd, 2 * math.pi * 15.0 / 0.5)


def test_ideal_step_rate_is_zero() -> None:
    step = Step(height=0.02, speed=10.0, start_time=0.5)
    q, qd = step.sample(np.array([0.4999, 0.5, 0.6, 0.5 + step.tau, 10.0]))
    np.testing.assert_array_equal(q[:, FL], [0.0, 0.02, 0.02, 0.02, 0.02])
    assert q[2, RL] == 0.0 and q[3, RL] == 0.02
    assert np.all(qd == 0.0)


def test_smooth_step() -> None:
    step = Step(height=0.02, speed=10.0, start_time=0.5, rise_length=0.5, right_delay=0.1)
    t = np.linspace(0.0, 1.5, 150001)
    q, qd = step.sample(t)
    assert_rate_is_derivative(t, q, qd, math.pi * 10.0 / 0.5)
    # rise takes 0.05 s; integral of the rate is the height
    assert np.trapezoid(qd[:, FL], t) == pytest.approx(0.02, rel=1e-6)
    assert qd[:, FL].max() == pytest.approx(0.01 * math.pi / 0.05, rel=1e-6)
    assert q[-1].tolist() == [0.02] * 4
    assert step.duration_hint == pytest.approx(0.5 + 0.05 + 0.1 + 0.268)


# --------------------------------------------------------------------------
# ISO 8608
# --------------------------------------------------------------------------
GD_N0 = {"A": 16e-6, "C": 256e-6, "H": 262144e-6}   # ISO 8608 class table, m^3


def _welch_spatial(road: ISO8608Road, length: float = 8000.0, dx: float = 0.1):
    """One-sided spatial PSD (m^3) of the front-left track from road.sample."""
    fs_t = road.speed / dx
    t, q, _ = sample_road(road, length / road.speed, fs_t)
    n, p = welch(q[:, FL], fs=1.0 / dx, nperseg=1000)   # 100 m segments, ~159 of them
    return n, p, q


@pytest.mark.parametrize("cls", ["A", "C", "H"])
def test_iso8608_psd_matches_class(cls: str) -> None:
    road = ISO8608Road(cls, speed=20.0, seed=7)
    n, p, _ = _welch_spatial(road)
    band = (n >= 0.05) & (n <= 1.0)
    target = GD_N0[cls] * (n[band] / 0.1) ** -2.0
    ratio = p[band] / target
    geo = math.exp(np.mean(np.log(ratio)))
    slope = np.polyfit(np.log(n[band]), np.log(p[band]), 1)[0]
    assert abs(geo - 1.0) < 0.20, geo          # measured ~1.00
    assert abs(slope + 2.0) < 0.15, slope      # measured ~-2.01
    assert np.all((ratio > 0.5) & (ratio < 2.0))


def test_iso8608_class_c_is_256e_6_at_n0_per_cycle_per_metre() -> None:
    # Would fail by a factor 16 with the 16e-6 value (that is per rad/m at Omega0 = 1 rad/m).
    road = ISO8608Road("C", speed=20.0, seed=11)
    n, p, _ = _welch_spatial(road)
    band = (n >= 0.05) & (n <= 1.0)
    fit = np.polyfit(np.log(n[band]), np.log(p[band]), 1)
    gd_n0 = math.exp(np.polyval(fit, math.log(0.1)))
    assert gd_n0 == pytest.approx(256e-6, rel=0.2)
    assert gd_n0 != pytest.approx(16e-6, rel=2.0)
    # consistency with the Omega basis: G(Omega0 = 1 rad/m) = Gd(1/(2 pi)) / (2 pi) ~ 16e-6
    g_omega0 = math.exp(np.polyval(fit, math.log(1 / (2 * math.pi)))) / (2 * math.pi)
    assert g_omega0 == pytest.approx(16.2e-6, rel=0.2)
    assert road.gd_n0 == 256e-6


def test_iso8608_variance_is_integral_of_psd() -> None:
    road = ISO8608Road("D", seed=5)
    # integral of 1024e-6 (n/0.1)^-2 over [0.011, 2.83]
    expected = 1024e-6 * 0.01 * (1 / 0.011 - 1 / 2.83)
    assert road.variance == pytest.approx(expected, rel=1e-12)
    _, amp, _ = road.components
    assert np.sum(amp ** 2) / 2 == pytest.approx(expected, rel=1e-12)
    z, _ = road.profile(np.arange(0.0, 20000.0, 0.2))
    np.testing.assert_allclose(z.var(axis=0), expected, rtol=0.1)


def test_iso8608_seed_reproducible_and_tracks_independent() -> None:
    t = np.arange(2001) / 100.0
    q1, qd1 = ISO8608Road("C", seed=3).sample(t)
    q2, qd2 = ISO8608Road("C", seed=3).sample(t)
    q3, _ = ISO8608Road("C", seed=4).sample(t)
    np.testing.assert_array_equal(q1, q2)
    np.testing.assert_array_equal(qd1, qd2)
    assert np.max(np.abs(q1 - q3)) > 1e-3
    assert ISO8608Road("C", seed=3) == ISO8608Road("c", seed=3)
    # left and right tracks are different, uncorrelated realisations
    z, _ = ISO8608Road("C", seed=3).profile(np.arange(0.0, 20000.0, 0.25))
    assert abs(np.corrcoef(z[:, 0], z[:, 1])[0, 1]) < 0.1
    rng_road = ISO8608Road("C", seed=3)
    n, _, _ = rng_road.components
    assert not np.allclose(n[0], n[1])


def test_iso8608_rear_follows_front_exactly() -> None:
    road = ISO8608Road("E", speed=15.0, seed=2)
    tau = road.tau
    assert tau == pytest.approx(2.68 / 15.0)
    t = np.linspace(0.0, 5.0, 5001)
    q, qd = road.sample(t)
    qs, qds = road.sample(t - tau)
    np.testing.assert_allclose(q[:, RL], qs[:, FL], rtol=0, atol=1e-12)
    np.testing.assert_allclose(q[:, RR], qs[:, FR], rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd[:, RL], qds[:, FL], rtol=0, atol=1e-10)
    np.testing.assert_allclose(qd[:, RR], qds[:, FR], rtol=0, atol=1e-10)
    # front wheel is at x = V t
    z, dz = road.profile(15.0 * t)
    np.testing.assert_allclose(q[:, [FL, FR]], z, atol=1e-12)
    np.testing.assert_allclose(qd[:, [FL, FR]], 15.0 * dz, atol=1e-10)


def test_iso8608_rate_is_analytic_derivative() -> None:
    road = ISO8608Road("C", speed=20.0, seed=1)
    t = np.arange(20001) / 20000.0            # highest component 2.83*20 = 57 Hz
    q, qd = road.sample(t)
    assert_rate_is_derivative(t, q, qd, 2 * math.pi * 2.83 * 20.0)
    err = np.abs(np.gradient(q, t, axis=0) - qd)[1:-1].max() / np.abs(qd).max()
    assert err < 1e-4


def test_iso8608_uniform_fast_path_equals_direct_evaluation() -> None:
    road = ISO8608Road("B", seed=9)
    t = np.arange(3001) / 300.0
    q, qd = road.sample(t)
    # shuffled times take the direct (non-uniform) path
    perm = np.random.default_rng(0).permutation(t.size)
    qp, qdp = road.sample(t[perm])
    np.testing.assert_allclose(qp, q[perm], rtol=0, atol=1e-13)
    np.testing.assert_allclose(qdp, qd[perm], rtol=0, atol=1e-11)
    # and scalar calls (as an ODE solver makes them)
    q5, qd5 = road.sample(t[1234])
    np.testing.assert_allclose(q5, q[1234], atol=1e-13)
    np.testing.assert_allclose(qd5, qd[1234], atol=1e-11)


def test_iso8608_fade_in() -> None:
    road = ISO8608Road("D", speed=10.0, seed=1, fade_in=20.0)
    q, qd = road.sample(np.array([0.0]))
    assert np.all(q == 0.0) and np.all(qd == 0.0)
    free = ISO8608Road("D", speed=10.0, seed=1)
    t = np.linspace(2.5, 10.0, 1001)            # beyond fade-in for all wheels
    np.testing.assert_array_equal(road.sample(t)[0], free.sample(t)[0])
    tt = np.linspace(0.0, 3.0, 30001)
    q, qd = road.sample(tt)
    assert_rate_is_derivative(tt, q, qd, 2 * math.pi * 2.83 * 10.0)


def test_iso8608_bad_parameters() -> None:
    with pytest.raises(ConfigError, match="road_class.*'Z'"):
        ISO8608Road("Z")
    with pytest.raises(ConfigError, match="n_max"):
        ISO8608Road("A", n_min=1.0, n_max=0.5)
    with pytest.raises(ConfigError, match="n_components"):
        ISO8608Road("A", n_components=0)
    with pytest.raises(ConfigError, match="spacing"):
        ISO8608Road("A", spacing="cubic")


def test_iso8608_linear_spacing_psd() -> None:
    road = ISO8608Road("C", seed=4, spacing="linear", n_components=2000)
    n, p, _ = _welch_spatial(road)
    band = (n >= 0.1) & (n <= 1.0)
    ratio = p[band] / (256e-6 * (n[band] / 0.1) ** -2.0)
    assert abs(math.exp(np.mean(np.log(ratio))) - 1.0) < 0.2


# --------------------------------------------------------------------------
# measured (CSV) road
# --------------------------------------------------------------------------
def _write(path, text: str):
    path.write_text(text)
    return path


def test_csv_round_trip_cubic_and_linear(tmp_path) -> None:
    x = np.linspace(0.0, 50.0, 501)
    left = 0.01 * np.sin(2 * np.pi * x / 10.0)
    right = 0.02 * np.cos(2 * np.pi * x / 25.0)
    rows = zip(x.tolist(), left.tolist(), right.tolist(), strict=True)
    lines = ["x,left,right"] + [f"{a!r},{b!r},{c!r}" for a, b, c in rows]
    f = _write(tmp_path / "prof.csv", "\n".join(lines) + "\n")
    v = 10.0
    for method, tol_q, tol_qd in (("cubic", 1e-8, 1e-5), ("linear", 5e-5, 5e-3)):
        road = MeasuredRoad.from_csv(f, speed=v, method=method)
        # at the samples, both interpolations reproduce the data
        tk = x[10:-30] / v
        q, _ = road.sample(tk)
        np.testing.assert_allclose(q[:, FL], left[10:-30], atol=1e-15)
        np.testing.assert_allclose(q[:, FR], right[10:-30], atol=1e-15)
        # between samples: close to the underlying smooth profile, rear delayed
        t = np.linspace(0.5, 4.5, 777)
        q, qd = road.sample(t)
        xf, xr = v * t, v * t - 2.68
        np.testing.assert_allclose(q[:, FL], 0.01 * np.sin(2 * np.pi * xf / 10), atol=tol_q)
        np.testing.assert_allclose(q[:, RL], 0.01 * np.sin(2 * np.pi * xr / 10), atol=tol_q)
        np.testing.assert_allclose(q[:, FR], 0.02 * np.cos(2 * np.pi * xf / 25), atol=tol_q)
        np.testing.assert_allclose(q[:, RR], 0.02 * np.cos(2 * np.pi * xr / 25), atol=tol_q)
        exact_rate = v * 0.01 * 2 * np.pi / 10 * np.cos(2 * np.pi * xf / 10)
        np.testing.assert_allclose(qd[:, FL], exact_rate, atol=tol_qd * 0.0628 * v)
    # linear: the rate is the slope of the segment
    road = MeasuredRoad.from_csv(f, speed=v, method="linear")
    _, qd = road.sample(np.array([(x[100] + 0.03) / v]))
    assert qd[0, FL] == pytest.approx(v * (left[101] - left[100]) / (x[101] - x[100]), rel=1e-9)
    assert road.duration_hint == pytest.approx((50.0 + 2.68) / v)


def test_csv_z_column_outside_and_start_time(tmp_path) -> None:
    f = _write(tmp_path / "z.csv", "# comment\n  X , z , note\n10,0.1,a\n12,0.3,b\n\n14,0.2,c\n")
    road = MeasuredRoad.from_csv(f, speed=2.0, a=1.0, b=1.0, method="linear", start_time=1.0)
    # front axle at x = 10 + 2 (t - 1): t = 1.5 -> x = 11 -> 0.2
    q, qd = road.sample(np.array([0.5, 1.5, 2.5, 9.0]))
    np.testing.assert_allclose(q[1], [0.2, 0.0, 0.2, 0.0])      # rear at x = 9 (outside)
    np.testing.assert_allclose(q[2], [0.25, 0.2, 0.25, 0.2])    # x = 13, rear x = 11
    np.testing.assert_allclose(qd[1], [0.2, 0.0, 0.2, 0.0])     # slope 0.1/m * 2 m/s
    assert np.all(q[0] == 0.0) and np.all(q[3] == 0.0) and np.all(qd[0] == 0.0)
    hold = MeasuredRoad.from_csv(f, speed=2.0, a=1.0, b=1.0, method="linear",
                                 start_time=1.0, outside="hold")
    q, qd = hold.sample(np.array([0.5, 9.0]))
    np.testing.assert_allclose(q, [[0.1] * 4, [0.2] * 4])
    assert np.all(qd == 0.0)


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("x,left\n0,0\n1,0\n", 1, "right"),                            # missing column
        ("x,right,left\n0,0,0\n1,abc,0\n", 3, "non-numeric"),          # non-numeric cell
        ("x,left,right\n0,0,0\n1,0,0\n1,0,0\n", 4, "increasing"),      # repeated x
        ("x,left,right\n0,0,0\n2,0,0\n1,0,0\n", 4, "increasing"),      # decreasing x
        ("x,left,right\n0,0,0\n1,nan,0\n", 3, "non-finite"),           # NaN
        ("x,z\n0,0\n1,inf\n", 3, "non-finite"),                        # inf
        ("x,left,right\n0,0,0\n", 2, "fewer than 2"),                  # one row
        ("x,left,right\n", 1, "fewer than 2"),                         # no rows
        ("x,left,right\n0,0,0\n1,0\n", 3, "cells"),                    # short row
        ("", 1, "header"),                                             # empty file
        ("x,z,left,right\n0,0,0,0\n1,0,0,0\n", 1, "not both"),         # ambiguous
    ],
)
def test_csv_malformed(tmp_path, text: str, line: int, what: str) -> None:
    f = _write(tmp_path / "broken_profile.csv", text)
    with pytest.raises(RoadFileError) as info:
        MeasuredRoad.from_csv(f, speed=10.0)
    msg = str(info.value)
    assert "broken_profile.csv" in msg
    assert f"line {line}" in msg
    assert what in msg


def test_csv_missing_file(tmp_path) -> None:
    with pytest.raises(RoadFileError, match="nowhere.csv"):
        MeasuredRoad.from_csv(tmp_path / "nowhere.csv", speed=10.0)


# --------------------------------------------------------------------------
# make_road and sample_road
# --------------------------------------------------------------------------
def test_make_road_each_type(tmp_path) -> None:
    f = _write(tmp_path / "m.csv", "x,z\n0,0\n1,0.01\n2,0\n")
    cases = [
        ({"type": "paper"}, PaperDoubleDepression()),
        ({"type": "paper", "sign": -1, "speed": 15}, PaperDoubleDepression(speed=15.0, sign=-1.0)),
        ({"type": "bump", "height": 0.05, "length": 3}, Bump(0.05, 3.0)),
        ({"type": "pothole", "depth": 0.04, "length": 1.0, "start_time": 0.5},
         Pothole(0.04, 1.0, start_time=0.5)),
        ({"type": "step", "height": 0.02, "rise_length": 0.1}, Step(0.02, rise_length=0.1)),
        ({"type": "iso8608", "road_class": "C", "seed": 3}, ISO8608Road("C", seed=3)),
    ]
    t = np.linspace(0.0, 4.0, 401)
    for spec, expected in cases:
        road = make_road(spec)
        assert type(road) is type(expected)
        np.testing.assert_array_equal(road.sample(t)[0], expected.sample(t)[0])
    road = make_road({"type": "csv", "path": str(f), "speed": 1.0, "method": "linear"})
    assert isinstance(road, MeasuredRoad)
    assert road.sample(1.0)[0][FL] == pytest.approx(0.01)
    # vehicle geometry is passed through
    road = make_road({"type": "paper"}, a=1.0, b=1.0)
    assert road.tau == pytest.approx(0.1)


def test_make_road_unknown_key_and_type() -> None:
    with pytest.raises(ConfigError) as info:
        make_road({"type": "bump", "height": 0.1, "length": 1.0, "hieght": 2})
    assert "'hieght'" in str(info.value) and "height" in str(info.value)
    assert "length" in str(info.value)
    with pytest.raises(ConfigError) as info:
        make_road({"type": "cobblestone"})
    assert "cobblestone" in str(info.value) and "iso8608" in str(info.value)
    with pytest.raises(ConfigError, match="type"):
        make_road({"speed": 20.0})
    with pytest.raises(ConfigError, match="'length'"):
        make_road({"type": "bump", "height": 0.1})
    with pytest.raises(ConfigError, match="'a'"):
        make_road({"type": "paper", "a": 1.2})
    with pytest.raises(ConfigError, match="'path'"):
        make_road({"type": "csv", "speed": 1.0})


@pytest.mark.parametrize(
    ("spec", "name", "value"),
    [
        ({"type": "paper", "speed": 0.0}, "speed", "0.0"),
        ({"type": "paper", "speed": -5}, "speed", "-5"),
        ({"type": "paper", "wavelength": -1.0}, "wavelength", "-1.0"),
        ({"type": "paper", "h": float("nan")}, "h", "nan"),
        ({"type": "bump", "height": 0.1, "length": float("inf")}, "length", "inf"),
        ({"type": "step", "height": "high"}, "height", "'high'"),
        ({"type": "iso8608", "speed": float("nan")}, "speed", "nan"),
        ({"type": "iso8608", "road_class": "Q"}, "road_class", "'Q'"),
        ({"type": "pothole", "depth": -0.1, "length": 1.0}, "depth", "-0.1"),
        ({"type": "step", "height": 0.1, "rise_length": -1.0}, "rise_length", "-1.0"),
    ],
)
def test_make_road_bad_values(spec, name: str, value: str) -> None:
    with pytest.raises(ConfigError) as info:
        make_road(spec)
    msg = str(info.value)
    assert name in msg and value in msg


def test_sample_road_grid() -> None:
    t, q, qd = sample_road(PaperDoubleDepression(), 10.0, 1000.0)
    assert t.shape == (10001,) and q.shape == qd.shape == (10001, 4)
    assert t[0] == 0.0 and t[-1] == pytest.approx(10.0)
    np.testing.assert_array_equal(t, np.arange(10001) / 1000.0)
    assert q[500, FL] == pytest.approx(H)
    t, _, _ = sample_road(PaperDoubleDepression(), 0.0105, 1000.0)
    assert t.size == 11
    with pytest.raises(ConfigError, match="fs"):
        sample_road(PaperDoubleDepression(), 1.0, 0.0)
