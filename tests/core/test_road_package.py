"""Tests of the road package's structure: Pothole as Bump, the registry, the rules and the synthesis kernel.

Oracles: Bump with a negative height (a class of its own, older than Pothole's new form); the
road keys and node parameter texts as the node file and ``_parameters`` gave them before the
registry (typed here); the words of ``rules.reason`` as the previous ``Rule.reason`` gave them;
the ISO 8608 profile as the naive sum of its sinusoids, ``sum_k A_k sin(2 pi n_k x + phi_k)``.
"""
from __future__ import annotations

import ast
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from susp_ros.core import rules
from susp_ros.core.road import (
    CSV_KEYS,
    ROAD_TYPES,
    Bump,
    ISO8608Road,
    Pothole,
    make_road,
    road_from_flat,
    road_key_reason,
    road_keys,
    road_parameters,
    sample_road,
)
from susp_ros.errors import ConfigError, ParameterError

ROOT = Path(__file__).resolve().parents[2]


# --------------------------------------------------------------------------
# Pothole is Bump with height = -depth
# --------------------------------------------------------------------------
@pytest.mark.parametrize("kw", [dict(length=2.0), dict(length=0.7, speed=13.0, start_time=0.4, right_delay=-0.08),
                                dict(length=5.0, speed=30.0, right_delay=0.2, a=1.0, b=1.7)])
def test_pothole_is_bump_with_negative_height(kw) -> None:
    depth = 0.037
    pot, bump = Pothole(depth, **kw), Bump(-depth, **kw)
    t = np.linspace(-0.5, 3.0, 3501)
    qp, qdp = pot.sample(t)
    qb, qdb = bump.sample(t)
    np.testing.assert_array_equal(qp, qb)
    np.testing.assert_array_equal(qdp, qdb)
    assert qp.min() == pytest.approx(-depth, rel=1e-3) and qp.max() == 0.0   # the 1 ms grid misses the exact trough
    assert pot.tau == bump.tau and pot.duration_hint == bump.duration_hint
    assert pot.height == -depth and pot.depth == depth
    np.testing.assert_array_equal(sample_road(pot, 3.0, 500.0)[1], sample_road(bump, 3.0, 500.0)[1])


def test_pothole_identity_repr_pickle_and_errors() -> None:
    pot = Pothole(0.04, 1.0, start_time=0.5)
    assert pot == Pothole(0.04, 1.0, start_time=0.5) and hash(pot) == hash(Pothole(0.04, 1.0, start_time=0.5))
    assert pot != Bump(-0.04, 1.0, start_time=0.5)             # a pothole is not equal to a bump
    assert repr(pot) == "Pothole(depth=0.04, length=1.0, speed=20.0, start_time=0.5, right_delay=0.0, a=1.524, b=1.156)"
    back = pickle.loads(pickle.dumps(pot))
    assert back == pot and type(back) is Pothole
    with pytest.raises(AttributeError):
        pot.height = 1.0  # type: ignore[misc]
    for kw, words in ((dict(depth=-0.1, length=1.0), "Pothole.depth = -0.1 must be > 0 m"),
                      (dict(depth=0.0, length=1.0), "Pothole.depth = 0.0 must be > 0 m"),
                      (dict(depth="x", length=1.0), "Pothole.depth = 'x' must be a number"),
                      (dict(depth=0.1, length=0.0), "Pothole.length = 0.0 must be > 0 m"),
                      (dict(depth=0.1, length=1.0, speed=-2), "Pothole.speed = -2 must be > 0 m/s")):
        with pytest.raises(ConfigError) as info:
            Pothole(**kw)
        assert str(info.value) == words


# --------------------------------------------------------------------------
# the one registry
# --------------------------------------------------------------------------
KEYS = {  # as the reflection over the constructors gave them before the registry
    "paper": ["h", "wavelength", "speed", "right_delay", "start_time", "sign"],
    "bump": ["height", "length", "speed", "start_time", "right_delay"],
    "pothole": ["depth", "length", "speed", "start_time", "right_delay"],
    "step": ["height", "speed", "start_time", "rise_length", "right_delay"],
    "iso8608": ["road_class", "speed", "length", "seed", "n_min", "n_max", "n_components", "spacing", "waviness",
                "fade_in"],
    "csv": ["path", "speed", "method", "outside", "start_time"],
}


def test_registry_keys_and_order() -> None:
    assert list(ROAD_TYPES) == ["paper", "bump", "pothole", "step", "iso8608", "csv"]
    assert {k: road_keys(k) for k in ROAD_TYPES} == KEYS
    assert CSV_KEYS == tuple(KEYS["csv"])
    assert {k: t.required for k, t in ROAD_TYPES.items()} == {
        "paper": (), "bump": ("height", "length"), "pothole": ("depth", "length"), "step": ("height",),
        "iso8608": (), "csv": ("path",)}


def test_road_parameters_are_the_node_schema() -> None:
    params = {p.name: p for p in road_parameters()}
    assert list(params)[0] == "road.type"
    assert set(params) == {"road.type"} | {f"road.{k}.{key}" for k, keys in KEYS.items() for key in keys}
    # texts, defaults and choices as the road_profile node typed them
    expected = {
        "road.type": ("paper", "road profile kind: paper, bump, pothole, step, iso8608, csv",
                      ("paper", "bump", "pothole", "step", "iso8608", "csv")),
        "road.csv.path": ("", "measured profile CSV with columns x (m), left, right (m) or z", None),
        "road.csv.method": ("cubic", "interpolation of the measured profile: cubic or linear", ("cubic", "linear")),
        "road.csv.outside": ("zero", "elevation outside the record: zero or hold", ("zero", "hold")),
        "road.csv.start_time": (0.0, "time the front axle reaches the record's first x (>= 0) [s]", None),
        "road.paper.h": (0.05, "PaperDoubleDepression h [m]", None),
        "road.paper.sign": (1.0, "PaperDoubleDepression sign [-]", None),
        "road.bump.height": (0.05, "Bump height [m]", None),
        "road.pothole.depth": (0.05, "Pothole depth [m]", None),
        "road.pothole.speed": (20.0, "Pothole speed [m/s]", None),
        "road.step.rise_length": (0.0, "Step rise_length [m]", None),
        "road.iso8608.road_class": ("C", "ISO8608Road road_class [A..H]", None),
        "road.iso8608.seed": (0, "ISO8608Road seed [-]", None),
        "road.iso8608.n_components": (1000, "ISO8608Road n_components [-]", None),
        "road.iso8608.n_min": (0.011, "ISO8608Road n_min [cycle/m]", None),
        "road.iso8608.waviness": (2.0, "ISO8608Road waviness [-]", None),
        "road.iso8608.spacing": ("log", "ISO8608Road spacing [-]", None),
    }
    for name, (default, text, choices) in expected.items():
        p = params[name]
        assert (p.default, p.description, p.choices) == (default, text, choices), name
        assert type(p.default) is type(default), name
    # every default is accepted, and builds the road (csv needs a file)
    for p in params.values():
        assert road_key_reason(p.name, p.default) is None, p.name
    for kind, t in ROAD_TYPES.items():
        if kind != "csv":
            flat = {"road.type": kind, **{n: p.default for n, p in params.items() if n.startswith(f"road.{kind}.")}}
            assert isinstance(road_from_flat(flat, 1.524, 1.156), t.cls)


def test_real_road_keys_are_refused_in_the_words_of_rules_reason() -> None:
    assert road_key_reason("road.bump.speed", 0.0) == "road.bump.speed = 0.0 must be > 0 m/s"
    assert road_key_reason("road.paper.start_time", -1.0) == "road.paper.start_time = -1.0 must be >= 0 s"
    assert road_key_reason("road.pothole.depth", -0.1) == "road.pothole.depth = -0.1 must be > 0 m"
    assert road_key_reason("road.csv.speed", math.inf) == "road.csv.speed = inf must be finite, in > 0 m/s"
    assert road_key_reason("road.step.height", "x") == "road.step.height = 'x' must be a number"
    # faults that are not a single number's range keep the class's words
    assert road_key_reason("road.iso8608.n_max", 0.005) == \
        "road.iso8608.n_max = 0.005: ISO8608Road.n_max must be > n_min = 0.011, got 0.005"
    assert road_key_reason("road.paper.sign", 0.5) == \
        "road.paper.sign = 0.5: PaperDoubleDepression.sign must be +1 or -1, got 0.5"
    assert road_key_reason("road.iso8608.n_components", 0) == \
        "road.iso8608.n_components = 0: ISO8608Road.n_components = 0 must be in [1, 20000]"
    with pytest.raises(ConfigError, match=r"^ISO8608Road\.seed = 1\.5 must be an integer$"):
        make_road({"type": "iso8608", "seed": 1.5})


def test_csv_through_the_registry(tmp_path) -> None:
    f = tmp_path / "p.csv"
    f.write_text("x,z\n0,0\n1,0.01\n2,0\n")
    flat = {"road.type": "csv", "road.csv.path": str(f), "road.csv.speed": 2.0, "road.csv.method": "linear"}
    road = road_from_flat(flat, 1.0, 1.0)
    assert road.sample(0.5)[0][0] == pytest.approx(0.01)
    with pytest.raises(ConfigError, match="road.csv.path is not set"):
        road_from_flat({"road.type": "csv"}, 1.0, 1.0)


# --------------------------------------------------------------------------
# the one validator
# --------------------------------------------------------------------------
def test_rule_reason_words_unchanged_and_check_real() -> None:
    # as Rule.reason gave them before Rule.fault
    assert rules.reason("vehicle.kt", -1.0) == "vehicle.kt = -1.0 must be in [10000, 5e+06] N/m (tyre stiffness Kt)"
    assert rules.reason("design.kp", math.nan) == \
        "design.kp = nan must be finite, in (0, 1e+10] N/m (passenger seat stiffness Kp)"
    assert rules.reason("lqr.r", "x") == "lqr.r = 'x' must be a number (LQR control weight R = r I)"
    assert rules.reason("force_limit", 0.0) == "force_limit = 0.0 must be in (0, 1e+12] N (actuator force limit)"
    assert rules.reason("vehicle.kt", 2e5) is None
    r = rules.Rule(0.0, lo_open=True, unit="m/s", text="speed")
    assert rules.check_real("car.speed", 3, r) == 3.0
    with pytest.raises(ParameterError, match=r"^car\.speed = 0 must be > 0 m/s \(speed\)$"):
        rules.check_real("car.speed", 0, r)
    with pytest.raises(ConfigError, match=r"^x = nan must be finite \(in m\)$"):
        rules.check_real("x", math.nan, rules.Rule(unit="m"), error=ConfigError)
    with pytest.raises(ParameterError, match=r"^n = 2\.5 must be an integer$"):
        rules.check_real("n", 2.5, rules.Rule(1.0, 10.0, integer=True))


# --------------------------------------------------------------------------
# the ISO 8608 synthesis kernel against the naive sum of its sinusoids
# --------------------------------------------------------------------------
def _naive(road: ISO8608Road, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n, amp, ph = road.components
    z = np.empty(x.shape + (2,))
    dz = np.empty(x.shape + (2,))
    for side in (0, 1):
        arg = 2 * np.pi * np.multiply.outer(x, n[side]) + ph[side]
        z[..., side] = np.sin(arg) @ amp
        dz[..., side] = np.cos(arg) @ (amp * 2 * np.pi * n[side])
    return z, dz


@pytest.mark.parametrize("spacing", ["log", "linear"])
def test_iso8608_synthesis_equals_the_naive_sum(spacing: str) -> None:
    road = ISO8608Road("D", seed=21, spacing=spacing, n_components=400)
    for x in (np.arange(5001) * 0.05 + 3.0,                                       # uniform: block factorisation
              np.random.default_rng(2).uniform(-50.0, 300.0, 777)):               # scattered: direct sum
        z, dz = road.profile(x)
        zr, dzr = _naive(road, x)
        np.testing.assert_allclose(z, zr, rtol=0, atol=1e-9 * np.abs(zr).max())
        np.testing.assert_allclose(dz, dzr, rtol=0, atol=1e-9 * np.abs(dzr).max())


def test_iso8608_frequencies_are_not_on_a_uniform_grid() -> None:
    """Why the synthesis is not an FFT: jittered frequencies are no multiples of one spacing."""
    road = ISO8608Road("C", seed=0, spacing="linear", n_components=1000)
    n = road.components[0][0]
    dn = (road.n_max - road.n_min) / 1000
    frac = (n - road.n_min) / dn
    assert np.abs(frac - np.round(frac)).max() > 0.4      # a grid of spacing dn would give 0
    assert np.ptp(np.diff(n)) > 0.5 * dn                   # and the gaps vary by a whole spacing


# --------------------------------------------------------------------------
# layers
# --------------------------------------------------------------------------
def test_evaluator_node_imports_no_other_node() -> None:
    tree = ast.parse((ROOT / "susp_ros" / "nodes" / "evaluator.py").read_text())
    nodes = {"controller", "iso_metrics", "optimizer", "plant", "player", "recorder", "road_profile", "container"}
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            imported |= {node.module} if node.module else {a.name for a in node.names}
    assert not imported & nodes, imported


def test_road_modules_stay_small() -> None:
    for f in (ROOT / "susp_ros" / "core" / "road").glob("*.py"):
        assert len(f.read_text().splitlines()) <= 600, f.name
