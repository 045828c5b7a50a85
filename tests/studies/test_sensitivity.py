"""Sobol and Morris through the sweep's own sampling, engine and analysis: analytic functions with known
indices as the oracle (Ishigami; a linear function), then the car (ST >= S1; intervals shrink ~ 1/sqrt(2) when
the base samples double)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from susp_ros.cli import build_parser
from susp_ros.core.params import DESIGN_BOUNDS, PAPER_DESIGNS
from susp_ros.errors import ParameterError
from susp_ros.optim.engine import LocalEngine
from susp_ros.studies.evaluate import CarModel, run_samples
from susp_ros.studies.functions import Ishigami, Linear
from susp_ros.studies.sensitivity import morris_design, morris_indices, sobol_design, sobol_indices
from susp_ros.studies.space import Factor, FactorSpace, base_flat_from_args, space_from

pytestmark = pytest.mark.core


def _sobol(model, space, n, seed, batch=500):
    d = sobol_design(space, n, seed)
    Y, errors = run_samples(model, d.X, engine=LocalEngine(), batch=batch)
    assert errors == [None] * d.X.shape[0]
    return sobol_indices(space, Y, model.outputs, seed=seed)["y"]


def test_ishigami_oracle_is_the_literatures():
    # Saltelli et al. (2010), Table 1 / SALib's docs, a = 7, b = 0.1
    S1, ST = Ishigami().indices()
    np.testing.assert_allclose(S1, [0.3139, 0.4424, 0.0], atol=5e-5)
    np.testing.assert_allclose(ST, [0.5576, 0.4424, 0.2437], atol=5e-5)


@pytest.mark.parametrize("seed", [0, 1])
def test_ishigami_indices_within_their_intervals(seed):
    m = Ishigami()
    r = _sobol(m, m.space(), 2048, seed)
    S1, ST = m.indices()
    assert np.all(np.abs(np.array(r["S1"]) - S1) <= np.array(r["S1_conf"])), (r["S1"], r["S1_conf"])
    assert np.all(np.abs(np.array(r["ST"]) - ST) <= np.array(r["ST_conf"])), (r["ST"], r["ST_conf"])
    assert max(r["S1_conf"] + r["ST_conf"]) < 0.1  # the intervals say something


def test_linear_indices_from_coefficients_and_variances():
    # three distributions: the quantile functions are part of what is tested
    space = FactorSpace((Factor("x1", "uniform", (0.0, 1.0), table=False),
                         Factor("x2", "normal", (3.0, 0.5), table=False),
                         Factor("x3", "uniform", (-2.0, 2.0), table=False)))
    m = Linear((2.0, -1.5, 0.8), c0=4.0)
    want = m.indices([1 / 12, 0.25, 16 / 12])
    r = _sobol(m, space, 2048, 7)
    for key in ("S1", "ST"):
        assert np.all(np.abs(np.array(r[key]) - want) <= np.array(r[key + "_conf"])), (key, r[key], want)


def test_morris_of_a_linear_function_is_exact():
    # y = c . x, x_i ~ U(lo_i, hi_i): every elementary effect is c_i (hi_i - lo_i) per unit of the unit cube
    bounds = ((0.0, 1.0), (-2.0, 2.0), (10.0, 15.0))
    space = FactorSpace(tuple(Factor(f"x{i}", "uniform", b, table=False) for i, b in enumerate(bounds)))
    c = (2.0, -1.5, 0.8)
    m = Linear(c)
    d = morris_design(space, 20, 3)
    Y, _ = run_samples(m, d.X, batch=17)
    r = morris_indices(space, d, Y, m.outputs, seed=3)["y"]
    ee = [ci * (hi - lo) for ci, (lo, hi) in zip(c, bounds, strict=True)]
    np.testing.assert_allclose(r["mu"], ee, rtol=1e-9)
    np.testing.assert_allclose(r["mu_star"], np.abs(ee), rtol=1e-9)
    np.testing.assert_allclose(r["sigma"], 0.0, atol=1e-9)


def test_morris_ranks_ishigami():
    m = Ishigami()
    space = m.space()
    d = morris_design(space, 40, 0)
    Y, _ = run_samples(m, d.X)
    r = morris_indices(space, d, Y, m.outputs, seed=0)["y"]
    assert r["mu_star"][0] > r["mu_star"][2] > 0  # x1 and x3 act; x3 only with x1 (sigma large)
    assert r["sigma"][2] > r["mu_star"][2] * 0.5


def test_bad_sample_counts():
    space = Ishigami().space()
    with pytest.raises(ParameterError, match="a power of 2"):
        sobol_design(space, 100, 0)
    with pytest.raises(ParameterError, match="trajectories"):
        morris_design(space, 1, 0)


def test_car_total_at_least_first_order_and_intervals_shrink():
    space = space_from([f"design.{n}={DESIGN_BOUNDS[n][0]}:{DESIGN_BOUNDS[n][1]}" for n in ("kf", "cf", "cr")])
    base = base_flat_from_args(build_parser().parse_args(["eval", "--method", "spectral"]))
    model = CarModel(space, base, PAPER_DESIGNS["paper-ga-passive"], "spectral")
    conf = {}
    for n in (64, 128):
        d = sobol_design(space, n, 3)
        Y, errors = run_samples(model, d.X, batch=1024)
        assert errors == [None] * d.X.shape[0]
        r = sobol_indices(space, Y, model.outputs, seed=3)
        shown = ("seat_wrms", "travel_max", "tyre_load_ratio_max")
        for o in shown:
            s1, st = np.array(r[o]["S1"]), np.array(r[o]["ST"])
            assert np.all(st + np.array(r[o]["ST_conf"]) + np.array(r[o]["S1_conf"]) >= s1), (o, s1, st)
        conf[n] = np.array([r[o][k] for o in shown for k in ("S1_conf", "ST_conf")])
    ratio = float(np.mean(conf[128] / conf[64]))
    assert 0.55 < ratio < 0.9, ratio  # 1/sqrt(2) = 0.707
    assert math.isfinite(ratio)


def test_morris_levels_of_an_unbounded_factor_are_centred_quantiles():
    from scipy import stats

    space = FactorSpace((Factor("x1", "normal", (5.0, 2.0), table=False), Factor("x2", "uniform", (0.0, 1.0),
                                                                              table=False)))
    d = morris_design(space, 6, 1, levels=4)
    assert np.all(np.isfinite(d.X))
    want = stats.norm(5.0, 2.0).ppf((np.arange(4) + 0.5) / 4)  # (l + 1/2) / L
    assert set(np.round(d.X[:, 0], 12)) <= set(np.round(want, 12))
    assert set(np.round(d.X[:, 1], 12)) <= {0.0, round(1 / 3, 12), round(2 / 3, 12), 1.0}  # SALib's l / (L - 1)
