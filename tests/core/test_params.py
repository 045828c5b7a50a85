"""Vehicle parameters, design presets, bounds and the ROS parameter-file loader."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from susp_ros.core.lqr import DEFAULT_LOG_WEIGHTS, log_weights
from susp_ros.core.params import (
    DESIGN_BOUNDS,
    DESIGN_NAMES,
    PAPER_DESIGNS,
    PAPER_TABLE3,
    Design,
    Vehicle,
    check_bounds,
    design_matrix,
    load_design,
    load_params_file,
    vehicle_from_mapping,
)
from susp_ros.errors import ConfigError, ParameterError

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
CONFIG_FILES = sorted(CONFIG.glob("*.yaml")) if CONFIG.is_dir() else []

PRESET_NAMES = ("paper-ga-passive", "paper-ga-active", "paper-sa-passive", "paper-sa-active")
#: the paper's Table 3 design variables: Kp, Cp, K1=K3, C1=C3, K2=K4, C2=C4
TABLE3 = {
    "paper-ga-passive": (98935, 615, 96861, 2460, 52310, 2281),
    "paper-ga-active": (95161, 415, 78158, 2012, 41731, 1848),
    "paper-sa-passive": (98946, 596, 96830, 2458, 52331, 2281),
    "paper-sa-active": (95168, 415, 78098, 2021, 41698, 1863),
}


def test_four_presets_with_table3_values():
    assert tuple(PAPER_DESIGNS) == PRESET_NAMES
    for name, vals in TABLE3.items():
        assert PAPER_DESIGNS[name].as_array().tolist() == list(map(float, vals))
        assert set(PAPER_TABLE3[name]) >= {"seat_wrms", "travel_max", "natural_freq_hz"}
    check_bounds(design_matrix(list(PAPER_DESIGNS.values())))  # all inside Table 2


def test_bounds_are_table2():
    assert DESIGN_NAMES == ("kp", "cp", "kf", "cf", "kr", "cr")
    assert DESIGN_BOUNDS == {"kp": (90000.0, 120000.0), "cp": (400.0, 900.0), "kf": (75000.0, 100000.0),
                             "cf": (875.0, 3000.0), "kr": (32000.0, 70000.0), "cr": (875.0, 3000.0)}


def test_vehicle_defaults_are_table1():
    v = Vehicle()
    assert (v.mp, v.m, v.m_front, v.m_rear, v.ix, v.iy, v.kt) == (100, 2160, 85, 60, 946, 4140, 200000)
    assert (v.a, v.b, v.xp, v.yp) == (1.524, 1.156, 0.234, 0.375)
    assert 2 * v.w == pytest.approx(1.450)
    assert v.ct == 0.0 and v.wheelbase == pytest.approx(2.68)
    assert set(v.as_dict()) == {"mp", "m", "m_front", "m_rear", "ix", "iy", "kt", "ct", "a", "b", "w", "xp", "yp"}


def test_seat_offsets_may_be_zero_or_negative_but_finite():
    Vehicle(xp=0.0, yp=-0.3)
    with pytest.raises(ParameterError, match="vehicle.xp"):
        Vehicle(xp=float("nan"))
    with pytest.raises(ParameterError, match="vehicle.yp"):
        Vehicle(yp="left")


def test_design_round_trip_and_description():
    d = PAPER_DESIGNS["paper-ga-active"]
    assert Design.from_array(d.as_array()) == d
    assert Design(**d.as_dict()) == d
    assert d.with_(kp=100000.0).kp == 100000.0 and d.with_(kp=100000.0).cp == d.cp
    assert "N s/m" in Design.describe("cp") and "N/m" in Design.describe("kf")
    np.testing.assert_array_equal(design_matrix(d), d.as_array()[None])
    np.testing.assert_array_equal(design_matrix([d, d]), np.stack([d.as_array()] * 2))


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_load_design_preset(name):
    d, label = load_design(name)
    assert d == PAPER_DESIGNS[name] and label == name


# ---------------------------------------------------------------------------
# ROS parameter files
# ---------------------------------------------------------------------------
def test_load_params_file_flattens_ros_parameters(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    vehicle:\n      mp: 90.0\n      m: 2000.0\n    use_sim_time: true\n"
                 "plant:\n  ros__parameters:\n    rate: 500.0\n    vehicle:\n      mp: 95.0\n")
    flat = load_params_file(f)
    # later sections override earlier ones, nested mappings become dotted keys
    assert flat == {"vehicle.mp": 95.0, "vehicle.m": 2000.0, "use_sim_time": True, "rate": 500.0}
    v = vehicle_from_mapping(flat)
    assert v.mp == 95.0 and v.m == 2000.0 and v.kt == Vehicle().kt


def test_vehicle_from_mapping_unknown_key_is_named():
    with pytest.raises(ConfigError, match="unknown key 'vehicle.mass'"):
        vehicle_from_mapping({"vehicle.mass": 3.0})


def test_vehicle_from_mapping_bad_value_is_named():
    with pytest.raises(ParameterError, match="vehicle.kt"):
        vehicle_from_mapping({"vehicle.kt": -1.0})


@pytest.mark.parametrize("text, match", [
    (None, "cannot read"),
    ("a: [1, 2\n", "not valid YAML"),
    ("- 1\n- 2\n", "expected a mapping"),
    ("plant:\n  rate: 3\n", "no 'ros__parameters'"),
    ("plant:\n  ros__parameters: 3\n", "must be a mapping"),
    ("{}\n", "defines no parameters"),
])
def test_load_params_file_errors_name_the_file(tmp_path, text, match):
    f = tmp_path / "bad.yaml"
    if text is not None:
        f.write_text(text)
    with pytest.raises(ConfigError, match=match) as ei:
        load_params_file(f)
    assert "bad.yaml" in str(ei.value)


def test_load_design_requires_a_known_suffix_or_preset():
    with pytest.raises(ConfigError, match="presets"):
        load_design("my_design")


# ---------------------------------------------------------------------------
# the shipped config/ files (if present)
# ---------------------------------------------------------------------------
@pytest.mark.skipif(not CONFIG_FILES, reason="no config/*.yaml in this tree")
@pytest.mark.parametrize("path", CONFIG_FILES, ids=[p.name for p in CONFIG_FILES])
def test_config_file_loads(path):
    flat = load_params_file(path)
    assert flat
    if any(k.startswith("design.") for k in flat):
        d, label = load_design(path)
        preset = path.stem.removeprefix("design_").replace("_", "-")
        if preset in PAPER_DESIGNS:
            assert d == PAPER_DESIGNS[preset]
        check_bounds(d.as_array())
    if any(k.startswith("vehicle.") for k in flat):
        vehicle_from_mapping(flat)
    groups = {k.removeprefix("lqr.log_weight."): v for k, v in flat.items() if k.startswith("lqr.log_weight.")}
    if groups:
        log_weights(groups)


@pytest.mark.skipif(not (CONFIG / "vehicle.yaml").is_file(), reason="no config/vehicle.yaml")
def test_shipped_vehicle_is_table1():
    assert vehicle_from_mapping(load_params_file(CONFIG / "vehicle.yaml")) == Vehicle()


@pytest.mark.skipif(not (CONFIG / "lqr.yaml").is_file(), reason="no config/lqr.yaml")
def test_shipped_lqr_weights_are_the_defaults():
    flat = load_params_file(CONFIG / "lqr.yaml")
    groups = {k.removeprefix("lqr.log_weight."): v for k, v in flat.items() if k.startswith("lqr.log_weight.")}
    assert groups == pytest.approx(DEFAULT_LOG_WEIGHTS)
    np.testing.assert_array_equal(log_weights(groups), log_weights())
