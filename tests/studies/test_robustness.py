"""Monte Carlo robustness: a degenerate distribution is one ``susp eval`` (same numbers), the binomial interval
is scipy's exact one, the summary counts what it says."""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from susp_ros.cli import build_parser, main
from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.studies.evaluate import CAR_OUTPUTS, CarModel, run_samples
from susp_ros.studies.robustness import binomial_interval, mc_design, mc_summary
from susp_ros.studies.space import base_flat_from_args, space_from

pytestmark = pytest.mark.core


def _eval_json(capsys, flags):
    capsys.readouterr()
    assert main(["eval", "--json", *flags]) == 0
    return json.loads(capsys.readouterr().out)


def _expected(r, spectral):
    from susp_ros.core.spectral_comfort import PEAK_FACTOR

    if spectral:
        travel, tyre = PEAK_FACTOR * max(r["travel_rms"]), PEAK_FACTOR * max(r["tyre_load_ratio_rms"])
    else:
        travel, tyre = max(r["travel_max"]), max(r["tyre_load_ratio_max"])
    g = [np.nan if v is None else v for v in r["g"]]
    return np.array([r["seat_wrms"], travel, tyre, r["objective"], *g])


@pytest.mark.parametrize(("flags", "factors"), [
    (["--duration", "3"], ["payload.mass=0", "design.kf=96861", "road.paper.speed=20"]),
    (["--duration", "2", "--controller", "skyhook", "--road", "bump", "--road-param", "height=0.05",
      "--road-param", "length=5"], ["skyhook.c_sky=4000", "payload.x=0"]),
    (["--method", "spectral", "--road-class", "D"], ["road.iso8608.road_class=choice:D", "road.iso8608.speed=20"]),
])
def test_a_degenerate_distribution_is_one_susp_eval(capsys, flags, factors):
    spectral = "spectral" in flags
    want = _expected(_eval_json(capsys, flags), spectral)
    args = build_parser().parse_args(["eval", *flags])
    space = space_from(factors)
    model = CarModel(space, base_flat_from_args(args), PAPER_DESIGNS["paper-ga-passive"], args.method)
    _, X = mc_design(space, 5, seed=11)
    Y, errors = run_samples(model, X, batch=2)
    assert errors == [None] * 5
    for y in Y:
        np.testing.assert_allclose(y, want, rtol=1e-12, atol=1e-12, equal_nan=True)
    s = mc_summary(Y, errors, CAR_OUTPUTS)
    assert s["outputs"]["seat_wrms"]["std"] == pytest.approx(0.0, abs=1e-12)
    for i in range(1, 18):
        v = s["violation"][f"g{i}"]
        if np.isnan(want[3 + i]):
            assert not v["applied"]
        else:
            assert v["violated"] == (5 if want[3 + i] > 0 else 0)


def test_the_loaded_car_is_susp_eval_of_its_parameter_file(capsys, tmp_path):
    # a payload of 250 kg 0.8 m ahead of the CG, by hand: x_c = 250 * 0.8 / 2410, Iy + 2160 * 250 / 2410 * 0.64
    xc = 250 * 0.8 / 2410
    p = tmp_path / "loaded.yaml"
    p.write_text("/**:\n  ros__parameters:\n"
                 f"    vehicle.m: 2410.0\n    vehicle.iy: {4140 + 2160 * 250 / 2410 * 0.64!r}\n"
                 f"    vehicle.a: {1.524 - xc!r}\n    vehicle.b: {1.156 + xc!r}\n    vehicle.xp: {0.234 - xc!r}\n")
    want = _expected(_eval_json(capsys, ["--duration", "2", "--params-file", str(p)]), False)
    args = build_parser().parse_args(["eval", "--duration", "2"])
    space = space_from(["payload.mass=250", "payload.x=0.8"])
    model = CarModel(space, base_flat_from_args(args), PAPER_DESIGNS["paper-ga-passive"])
    Y, errors = run_samples(model, mc_design(space, 1, 0)[1])
    np.testing.assert_allclose(Y[0], want, rtol=1e-9)


def test_binomial_interval_is_clopper_pearson():
    for k, n in ((0, 20), (3, 20), (20, 20), (17, 1000)):
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        assert binomial_interval(k, n) == pytest.approx((ci.low, ci.high), rel=1e-10, abs=1e-14)


def test_summary_counts_violations_and_failures():
    Y = np.array([[1.0, 0.5], [2.0, -0.1], [3.0, 0.2], [np.nan, np.nan], [4.0, np.nan]])
    s = mc_summary(Y, [None, None, None, "diverged", None], ("seat_wrms", "g1"))
    assert s["failed"] == 1
    assert s["outputs"]["seat_wrms"]["mean"] == pytest.approx(2.5)
    assert s["outputs"]["seat_wrms"]["std"] == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    v = s["violation"]["g1"]
    assert (v["n"], v["violated"], v["p"]) == (3, 2, pytest.approx(2 / 3))


def test_mc_samples_are_seeded_and_follow_their_distributions():
    space = space_from(["payload.mass=lognormal:150:0.3", "road.iso8608.road_class=choice:B=1,C=2,D=1"])
    _, X1 = mc_design(space, 4000, seed=5)
    _, X2 = mc_design(space, 4000, seed=5)
    np.testing.assert_array_equal(X1, X2)
    assert stats.kstest(X1[:, 0], stats.lognorm(s=0.3, scale=150).cdf).pvalue > 1e-3
    np.testing.assert_allclose(np.bincount(X1[:, 1].astype(int)) / 4000, [0.25, 0.5, 0.25], atol=0.03)
