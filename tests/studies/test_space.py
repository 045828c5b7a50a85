"""Factors of a study: parsing, distributions (against scipy), the payload against hand-derived parallel-axis
numbers and static wheel loads, and a sample's episode against ``susp eval``'s."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from susp_ros.cli import build_parser
from susp_ros.config import episode_config_from_args
from susp_ros.core.metrics import static_wheel_loads
from susp_ros.core.model import build_model
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.errors import ConfigError, ParameterError
from susp_ros.studies.space import (
    FactorSpace,
    apply,
    base_flat_from_args,
    factor_from_yaml,
    load_factors,
    parse_factor,
    payload_vehicle,
    space_from,
)

pytestmark = pytest.mark.core

G = 9.80665
DESIGN = PAPER_DESIGNS["paper-ga-passive"]


# ------------------------------------------------------------------ parsing
@pytest.mark.parametrize(("text", "dist", "params"), [
    ("design.kf=75000:100000", "uniform", (75000.0, 100000.0)),
    ("design.kf=uniform:75000:100000", "uniform", (75000.0, 100000.0)),
    ("payload.mass=normal:150:40", "normal", (150.0, 40.0)),
    ("payload.mass=lognormal:150:0.3", "lognormal", (150.0, 0.3)),
    ("road.iso8608.speed=25", "const", (25.0,)),
    ("skyhook.c_sky=const:3000", "const", (3000.0,)),
])
def test_flags_give_their_distribution(text, dist, params):
    f = parse_factor(text)
    assert (f.dist, f.params) == (dist, params)


def test_choice_with_and_without_weights():
    f = parse_factor("road.iso8608.road_class=choice:B,C,D")
    assert f.choices == ("B", "C", "D") and f.weights == pytest.approx((1 / 3,) * 3)
    f = parse_factor("road.iso8608.road_class=choice:B=1,C=3")
    assert f.weights == pytest.approx((0.25, 0.75))
    assert parse_factor("road.iso8608.road_class=C").choices == ("C",)


@pytest.mark.parametrize(("text", "words"), [
    ("foo.bar=1:2", "unknown factor 'foo.bar'"),
    ("design.kpp=1:2", "did you mean design.kp"),
    ("design.kf=3:2", "LO 3 >= HI 2"),
    ("design.kf=2:2", "LO 2 >= HI 2"),
    ("design.kf=-1:2", "design.kf = -1.0 must be in"),
    ("design.kf", "--factor expects NAME=LO:HI"),
    ("design.kf=a:b", "'a' is not a number"),
    ("payload.mass=normal:100:0", "sd 0 must be > 0"),
    ("payload.mass=-5", "payload.mass = -5.0 must be a finite number >= 0"),
    ("payload.mass=lognormal:-1:0.3", "median -1 must be > 0"),
    ("road.iso8608.road_class=choice:B,Z", "must be one of A, B"),
    ("road.iso8608.road_class=1:2", "is not a number: give it a choice"),
    ("road.iso8608.road_class=choice:B=1,C", "a weight to every value"),
    ("design.kf=gamma:1:2", "'gamma:1:2' is not LO:HI"),
    ("payload.y=-0.2:0.2", "cannot take a lateral CG offset"),
])
def test_bad_factors_are_one_line_errors(text, words):
    with pytest.raises(ConfigError, match=None) as exc:
        parse_factor(text)
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_a_name_given_twice_is_refused():
    with pytest.raises(ConfigError, match="design.kf is given twice"):
        space_from(["design.kf=75000:100000", "design.kf=80000:90000"])
    with pytest.raises(ConfigError, match="at least one factor"):
        space_from([])


def test_yaml_file(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text("factors:\n  design.kf: [75000, 100000]\n  payload.mass: {dist: lognormal, median: 150, sigma: 0.3}\n"
                 "  road.iso8608.road_class: {dist: choice, values: [B, C, D], weights: [1, 2, 1]}\n"
                 "  road.iso8608.speed: normal:20:3\n  payload.x: 0.5\n")
    fs = load_factors(p)
    assert [f.name for f in fs] == ["design.kf", "payload.mass", "road.iso8608.road_class", "road.iso8608.speed",
                                    "payload.x"]
    assert [f.dist for f in fs] == ["uniform", "lognormal", "choice", "normal", "const"]
    assert fs[2].weights == pytest.approx((0.25, 0.5, 0.25))
    for f in fs:  # as_dict reads back
        assert factor_from_yaml(f.name, f.as_dict()) == f
    p.write_text("factors:\n  design.kf: {dist: uniform, lo: 1}\n")
    with pytest.raises(ConfigError, match=r"f.yaml: factor design.kf: a uniform has the keys lo, hi \(missing: hi\)"):
        load_factors(p)
    p.write_text("- 1\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_factors(p)


# ------------------------------------------------------------------ distributions
def test_quantile_functions_match_scipy():
    u = np.linspace(0.01, 0.99, 99)
    n = parse_factor("payload.mass=normal:150:40")
    np.testing.assert_allclose(n.ppf(u), stats.norm(150, 40).ppf(u), rtol=1e-13)
    ln = parse_factor("payload.mass=lognormal:150:0.3")
    np.testing.assert_allclose(ln.ppf(u), stats.lognorm(s=0.3, scale=150).ppf(u), rtol=1e-12)
    un = parse_factor("design.kf=75000:100000")
    np.testing.assert_allclose(un.ppf(u), stats.uniform(75000, 25000).ppf(u), rtol=1e-14)
    ch = parse_factor("road.iso8608.road_class=choice:B=1,C=2,D=1")
    idx = ch.ppf(np.random.default_rng(1).random(200000))
    freq = np.bincount(idx.astype(int), minlength=3) / idx.size
    np.testing.assert_allclose(freq, [0.25, 0.5, 0.25], atol=0.005)
    assert [ch.value(i) for i in (0, 1, 2)] == ["B", "C", "D"]


def test_space_maps_unit_samples_to_values():
    sp = space_from(["design.kf=75000:100000", "road.iso8608.road_class=choice:B,C", "road.iso8608.seed=0:10"])
    X = sp.transform(np.array([[0.0, 0.2, 0.46], [1.0, 0.7, 0.99]]))
    assert sp.values(X[0]) == {"design.kf": 75000.0, "road.iso8608.road_class": "B", "road.iso8608.seed": 5}
    assert sp.values(X[1]) == {"design.kf": 100000.0, "road.iso8608.road_class": "C", "road.iso8608.seed": 10}
    assert isinstance(sp.values(X[0])["road.iso8608.seed"], int)
    with pytest.raises(ParameterError, match="shape"):
        sp.transform(np.zeros((3, 2)))
    assert isinstance(sp, FactorSpace) and sp.names[0] == "design.kf"


# ------------------------------------------------------------------ the payload
def test_payload_parallel_axes_by_hand():
    v = Vehicle()
    p = payload_vehicle(v, 200.0, 1.0)
    # by hand: x_c = 200 * 1.0 / 2360 m; about the new CG, Iy' = Iy + (M m_p / (M + m_p)) x^2 (the reduced mass)
    xc = 200.0 / 2360.0
    assert p.m == pytest.approx(2360.0, rel=1e-15)
    assert p.iy == pytest.approx(4140.0 + 2160.0 * 200.0 / 2360.0 * 1.0 ** 2, rel=1e-14)
    assert p.iy == pytest.approx(4323.050847457627, rel=1e-14)
    assert p.ix == v.ix  # on the centre line: no roll inertia
    assert p.a == pytest.approx(1.524 - xc, rel=1e-15) and p.b == pytest.approx(1.156 + xc, rel=1e-15)
    assert p.a + p.b == pytest.approx(v.a + v.b, rel=1e-15)  # the wheelbase stays
    assert p.xp == pytest.approx(0.234 - xc, rel=1e-14)  # the seat stays where it is on the body
    # a mass behind the CG, 80 kg at -0.9 m: Iy' = 4140 + 2160 * 80 / 2240 * 0.81
    q = payload_vehicle(v, 80.0, -0.9)
    assert q.iy == pytest.approx(4140.0 + 2160.0 * 80.0 / 2240.0 * 0.81, rel=1e-14)
    assert q.a == pytest.approx(1.524 + 80.0 * 0.9 / 2240.0, rel=1e-15)
    assert payload_vehicle(v, 0.0, 0.7) == v  # no payload: the vehicle bit for bit


@pytest.mark.parametrize(("mass", "x"), [(0.0, 0.0), (300.0, 0.0), (250.0, 1.2), (150.0, -1.0)])
def test_payload_static_wheel_loads(mass, x):
    v = Vehicle()
    p = payload_vehicle(v, mass, x)
    w = static_wheel_loads(build_model(p, DESIGN))[0]  # FL RL FR RR
    total = v.mp + v.m + mass + 2 * v.m_front + 2 * v.m_rear
    assert w.sum() == pytest.approx(G * total, rel=1e-12)
    # moment balance about the unloaded car's CG (a fixed point of the body): axles at +a, -b, the seat at xp,
    # the payload at x; the sprung mass at 0
    xs = np.array([v.a, -v.b, v.a, -v.b])
    moment = G * (mass * x + v.mp * v.xp + 2 * v.m_front * v.a - 2 * v.m_rear * v.b)
    assert float(w @ xs) == pytest.approx(moment, rel=1e-10, abs=1e-6)
    # roll: only the seat (yp to the right) is off the centre line
    ys = np.array([v.w, v.w, -v.w, -v.w])
    assert float(w @ ys) == pytest.approx(-G * v.mp * v.yp, rel=1e-10)


def test_payload_refusals():
    with pytest.raises(ParameterError, match="cannot take a lateral CG offset") as exc:
        payload_vehicle(Vehicle(), 100.0, 0.0, 0.3)
    assert "\n" not in str(exc.value)
    with pytest.raises(ParameterError, match="beyond an axle"):
        payload_vehicle(Vehicle(), 5000.0, 4.0)
    with pytest.raises(ParameterError, match="payload.mass"):
        payload_vehicle(Vehicle(), -1.0)


# ------------------------------------------------------------------ a sample -> an episode
def _args(*flags):
    return build_parser().parse_args(["eval", *flags])


@pytest.mark.parametrize("flags", [
    (), ("--road", "iso8608", "--road-class", "D", "--speed", "15", "--duration", "2"),
    ("--controller", "skyhook", "--controller-param", "c_sky=3000", "--rate", "500"),
    ("--mode", "active", "--force-limit", "2000", "--controller-rate", "500"),
])
def test_base_flat_is_the_episode_of_susp_eval(flags):
    args = _args(*flags)
    d, cfg = apply(base_flat_from_args(args), DESIGN, {})
    assert d == DESIGN
    assert cfg == episode_config_from_args(args)


def test_apply_sets_each_kind_of_factor():
    args = _args("--controller", "skyhook", "--road", "iso8608")
    base = base_flat_from_args(args)
    d, cfg = apply(base, DESIGN, {"design.kf": 80000.0, "road.iso8608.road_class": "B", "road.iso8608.speed": 12.0,
                                  "skyhook.c_sky": 2500.0, "vehicle.kt": 210000.0, "payload.mass": 200.0,
                                  "payload.x": 1.0})
    assert d == DESIGN.with_(kf=80000.0)
    assert cfg.road.road_class == "B" and cfg.road.speed == 12.0
    assert cfg.law_params["c_sky"] == 2500.0
    assert cfg.vehicle == payload_vehicle(Vehicle(kt=210000.0), 200.0, 1.0)
    assert math.isclose(cfg.road.a, cfg.vehicle.a)  # the road is built on the loaded car's geometry
    with pytest.raises(ConfigError, match="hybrid.alpha is a parameter of the hybrid law; the study's law is skyhook"):
        apply(base, DESIGN, {"hybrid.alpha": 0.3})
