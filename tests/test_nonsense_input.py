"""Nonsense input through ``susp eval`` and ``susp optimize`` (issue 10).

Each input gives either a correct result (checked against the core called directly)
or exit code 2 with one line on stderr naming the parameter, the value and the rule;
never a traceback, never a silent zero.  The nodes refuse the same values with the
same words (their :class:`ParamSpec.check` asks the same core validator).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from susp_ros.cli import main
from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS, Design, Vehicle
from susp_ros.core.road import PaperDoubleDepression

ROOT = Path(__file__).resolve().parent.parent
D = PAPER_DESIGNS["paper-ga-passive"]


def _yaml(tmp_path: Path, name: str, body: str) -> str:
    f = tmp_path / name
    f.write_text("/**:\n  ros__parameters:\n" + "".join(f"    {line}\n" for line in body.splitlines()))
    return str(f)


def _design_file(tmp_path: Path, **over: object) -> str:
    kw = {**D.as_dict(), **over}
    return _yaml(tmp_path, "design.yaml", "\n".join(f"design.{k}: {v}" for k, v in kw.items()))


def _run(capsys, argv: list[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = int(exc.code)
    out, err = capsys.readouterr()
    return code, out, err


def _refused(code: int, err: str, *words: str) -> None:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


# --------------------------------------------------------------------------- susp eval: refused
EVAL_REFUSED = [
    # (id, argv builder, words in the one line: parameter, value, rule)
    ("duration zero", lambda t: ["--duration", "0"], ("duration = 0.0", "must be in [1, 3600] s")),
    ("duration negative", lambda t: ["--duration", "-3"], ("duration = -3.0", "[1, 3600]")),
    ("duration nan", lambda t: ["--duration", "nan"], ("duration = nan", "must be finite")),
    ("duration inf", lambda t: ["--duration", "inf"], ("duration = inf", "must be finite")),
    ("one sample", lambda t: ["--duration", "0.0005"], ("duration = 0.0005", "MTVV")),
    ("duration not a number", lambda t: ["--duration", "ten"], ("--duration", "invalid float value: 'ten'")),
    ("rate zero", lambda t: ["--rate", "0"], ("rate = 0.0", "must be in [100, 100000] Hz")),
    ("rate absurd", lambda t: ["--rate", "1e40"], ("rate = 1e+40", "[100, 100000]")),
    ("controller rate not a divisor", lambda t: ["--rate", "1000", "--controller-rate", "300"],
     ("controller_rate = 300.0", "must divide the plant rate")),
    ("force limit negative", lambda t: ["--mode", "active", "--force-limit", "-5"],
     ("force_limit = -5.0", "(0, 1e+12] N")),
    ("unknown preset", lambda t: ["--design", "paper-xx"], ("unknown design 'paper-xx'",)),
    ("mode", lambda t: ["--mode", "semi"], ("--mode", "invalid choice: 'semi'")),
    ("kp absurd", lambda t: ["--design", _design_file(t, kp=1e40)], ("design.kp = 1e+40", "(0, 1e+10] N/m")),
    ("kp zero", lambda t: ["--design", _design_file(t, kp=0.0)], ("design.kp = 0.0", "(0, 1e+10] N/m")),
    ("cf negative", lambda t: ["--design", _design_file(t, cf=-100.0)], ("design.cf = -100.0",)),
    ("kf nan", lambda t: ["--design", _design_file(t, kf=".nan")], ("design.kf = nan", "must be finite")),
    ("cp wrong type", lambda t: ["--design", _design_file(t, cp="soft")], ("design.cp = 'soft'", "must be a number")),
    ("design unknown key", lambda t: ["--design", _design_file(t, kz=1.0)], ("unknown key 'design.kz'",)),
    ("kt negative", lambda t: ["--params-file", _yaml(t, "v.yaml", "vehicle.kt: -1.0")],
     ("vehicle.kt = -1.0", "[10000, 5e+06] N/m")),
    ("mp inf", lambda t: ["--params-file", _yaml(t, "v.yaml", "vehicle.mp: .inf")], ("vehicle.mp = inf", "finite")),
    ("mp string", lambda t: ["--params-file", _yaml(t, "v.yaml", "vehicle.mp: heavy")],
     ("vehicle.mp = 'heavy'", "must be a number")),
    ("ct negative", lambda t: ["--params-file", _yaml(t, "v.yaml", "vehicle.ct: -10.0")], ("vehicle.ct = -10.0",)),
    ("seat off the car", lambda t: ["--params-file", _yaml(t, "v.yaml", "vehicle.yp: 5.0")],
     ("vehicle.yp = 5.0", "must be in [-2, 2] m")),
    ("seat off the body", lambda t: ["--params-file", _yaml(t, "v.yaml", "vehicle.yp: 1.0")],
     ("vehicle.yp = 1.0", "[-0.725, 0.725] m", "the seat is on the body")),
    ("vehicle unknown key", lambda t: ["--params-file", _yaml(t, "v.yaml", "vehicle.mass: 3.0")],
     ("unknown key 'vehicle.mass'",)),
    ("unknown top-level key", lambda t: ["--params-file", _yaml(t, "v.yaml", "gravity: 9.81")],
     ("unknown parameter 'gravity'",)),
    ("misplaced road key", lambda t: ["--params-file", _yaml(t, "r.yaml", "road.right_delay: 0.1")],
     ("'road.right_delay'", "did you mean road.paper.right_delay")),
    ("unknown csv key", lambda t: ["--params-file", _yaml(t, "r.yaml", "road.csv.foo: 1")],
     ("'road.csv.foo'", "valid keys for road type 'csv'")),
    ("negative start time", lambda t: ["--params-file", _yaml(t, "r.yaml", "road.paper.start_time: -1.0")],
     ("road.paper.start_time = -1.0", "must be >= 0")),
    ("road type", lambda t: ["--params-file", _yaml(t, "r.yaml", "road.type: gravel")], ("road.type = 'gravel'",)),
    ("csv without path", lambda t: ["--params-file", _yaml(t, "r.yaml", "road.type: csv")], ("road.csv.path",)),
    ("csv missing file", lambda t: ["--params-file", _yaml(t, "r.yaml", "road.type: csv\nroad.csv.path: /no/such.csv")],
     ("/no/such.csv",)),
    ("lqr r zero", lambda t: ["--mode", "active", "--params-file", _yaml(t, "l.yaml", "lqr.r: 0.0")],
     ("lqr.r = 0.0", "[1e-12, 1e+12]")),
    ("lqr r string", lambda t: ["--mode", "active", "--params-file", _yaml(t, "l.yaml", "lqr.r: big")],
     ("lqr.r = 'big'", "must be a number")),
    ("lqr weight absurd",
     lambda t: ["--mode", "active", "--params-file", _yaml(t, "l.yaml", "lqr.log_weight.seat_disp: 40")],
     ("lqr.log_weight.seat_disp = 40", "[-6, 16]")),
    ("lqr unknown", lambda t: ["--mode", "active", "--params-file", _yaml(t, "l.yaml", "lqr.q: 1")], ("'lqr.q'",)),
    ("params file missing", lambda t: ["--params-file", "/no/such.yaml"], ("/no/such.yaml",)),
]


@pytest.mark.parametrize("argv, words", [c[1:] for c in EVAL_REFUSED], ids=[c[0] for c in EVAL_REFUSED])
def test_susp_eval_refuses_with_one_line(tmp_path, capsys, argv, words):
    code, out, err = _run(capsys, ["eval", *argv(tmp_path)])
    _refused(code, err, *words)
    assert out == ""


# --------------------------------------------------------------------------- susp eval: correct results
def _eval_json(capsys, argv: list[str]) -> tuple[dict, str]:
    code, out, err = _run(capsys, ["eval", "--json", "--duration", "2", *argv])
    assert code == 0, err
    assert "Traceback" not in err
    return json.loads(out), err


def _same(r: dict, ref: dict) -> None:
    for k in ("seat_wrms", "objective", "seat_jerk_max", "tyre_load_ratio_max", "feasible"):
        np.testing.assert_allclose(r[k], ref[k], rtol=1e-12, atol=0)


def test_out_of_bounds_design_evaluated_flagged_and_warned(tmp_path, capsys):
    r, err = _eval_json(capsys, ["--design", _design_file(tmp_path, kp=1.0, kf=1e9)])
    assert r["out_of_bounds"] == ["kp", "kf"]
    assert "susp eval: warning: design.kp = 1 N/m is outside the paper's Table 2 bounds [90000, 120000]" in err
    assert "design.kf = 1e+09 N/m is outside" in err
    _same(r, evaluate_one(Design(**{**D.as_dict(), "kp": 1.0, "kf": 1e9}), EpisodeConfig(duration=2.0)))


def test_road_that_never_reaches_the_car_is_warned_not_silent(tmp_path, capsys):
    r, err = _eval_json(capsys, ["--params-file", _yaml(tmp_path, "r.yaml", "road.paper.start_time: 5.0")])
    assert "warning: the road never reaches the car within the 2 s episode" in err
    assert r["seat_wrms"] == 0.0  # correct: the car is at rest, and the user was told why


def test_low_plant_rate_warned_with_the_filter_error(capsys):
    r, err = _eval_json(capsys, ["--rate", "200"])
    assert "warning: rate = 200 Hz is below 270 Hz" in err and "off by up to 9" in err
    _same(r, evaluate_one(D, EpisodeConfig(duration=2.0, fs=200.0, controller_rate=200.0)))


def test_tyre_damping_through_the_cli(tmp_path, capsys):
    r, err = _eval_json(capsys, ["--params-file", _yaml(tmp_path, "v.yaml", "vehicle.ct: 300.0")])
    ref = evaluate_one(D, EpisodeConfig(duration=2.0, vehicle=Vehicle(ct=300.0)))
    _same(r, ref)
    assert r["tyre_defl_max"] != evaluate_one(D, EpisodeConfig(duration=2.0))["tyre_defl_max"]
    assert err == ""


def test_negative_right_delay_through_the_cli(tmp_path, capsys):
    r, _ = _eval_json(capsys, ["--params-file", _yaml(tmp_path, "r.yaml", "road.paper.right_delay: -0.2")])
    _same(r, evaluate_one(D, EpisodeConfig(duration=2.0, road=PaperDoubleDepression(right_delay=-0.2))))
    assert r["error"] is None and r["g"][15] < 0  # the seat jerk is not blown up by a step at t = 0


def test_csv_keys_through_the_cli(tmp_path, capsys):
    f = tmp_path / "road.csv"
    x = np.linspace(0.0, 40.0, 81)
    f.write_text("x,z\n" + "".join(f"{a},{0.03 * math.sin(a / 4.0)}\n" for a in x))
    base = f"road.type: csv\nroad.csv.path: {f}\nroad.csv.speed: 15.0"
    r0, _ = _eval_json(capsys, ["--params-file", _yaml(tmp_path, "a.yaml", base)])
    r1, _ = _eval_json(capsys, ["--params-file", _yaml(tmp_path, "b.yaml", base + "\nroad.csv.start_time: 0.5")])
    assert r0["seat_wrms"] > 0 and r1["seat_wrms"] > 0 and r0["seat_wrms"] != r1["seat_wrms"]


# --------------------------------------------------------------------------- susp optimize: refused
OPT_REFUSED = [
    ("budget zero", ["--budget", "0"], ("budget 0 is too small",)),
    ("budget negative", ["--budget", "-5"], ("budget -5",)),
    ("budget float", ["--budget", "2.5"], ("--budget", "invalid int value: '2.5'")),
    ("pop size negative", ["--pop-size", "-1"], ("pop_size = -1", "must be an integer >= 0")),
    ("seed negative", ["--seed", "-1"], ("seed = -1", ">= 0")),
    ("evaluators negative", ["--evaluators", "-1"], ("evaluators = -1", ">= 0")),  # 0: discover them
    ("duration zero", ["--duration", "0"], ("duration = 0.0", "[1, 3600] s")),
    ("duration nan", ["--duration", "nan"], ("duration = nan", "finite")),
    ("bounds inverted", ["--bounds", "kp=120000:90000"], ("kp", "inverted")),
    ("bounds nan", ["--bounds", "kp=nan:100000"], ("design.kp = nan", "finite")),
    ("bounds absurd", ["--bounds", "kf=1e40:1e41"], ("design.kf = 1e+40", "(0, 1e+10] N/m")),
    ("bounds zero", ["--bounds", "cp=0:900"], ("design.cp = 0.0",)),
    ("bounds unknown variable", ["--bounds", "kz=1:2"], ("--bounds 'kz=1:2'", "NAME=LO:HI")),
    ("bounds malformed", ["--bounds", "kp"], ("--bounds 'kp'", "NAME=LO:HI")),
    ("bounds not numbers", ["--bounds", "kp=a:b"], ("--bounds 'kp=a:b'", "numbers")),
    ("method", ["--method", "pso"], ("--method", "invalid choice: 'pso'")),
    ("resume missing", ["--resume", "/no/such.jsonl"], ("/no/such.jsonl", "does not exist")),
]


@pytest.mark.parametrize("argv, words", [c[1:] for c in OPT_REFUSED], ids=[c[0] for c in OPT_REFUSED])
def test_susp_optimize_refuses_with_one_line_before_any_process(capsys, argv, words):
    code, out, err = _run(capsys, ["optimize", *argv])
    _refused(code, err, *words)


def test_optimize_default_budget_is_the_papers(capsys):
    from susp_ros.commands import demo_cmd
    from susp_ros.nodes.optimizer import SPECS
    from susp_ros.optim.runner import DEFAULT_BUDGET

    assert DEFAULT_BUDGET["ga"] == DEFAULT_BUDGET["sa"] == 40 * 50
    assert {s.name: s.default for s in SPECS}["budget"] == 2000
    assert demo_cmd.DEMO_BUDGET["ga"] == 800  # the demo keeps its own
    # without --budget, susp optimize plans 2000 evaluations: a population of 3000 cannot fit
    code, _, err = _run(capsys, ["optimize", "--pop-size", "3000"])
    _refused(code, err, "budget 2000 is too small for ga with population 3000")


# --------------------------------------------------------------------------- the nodes: same words
SAME_WORDS = [
    ("vehicle.kt", -1.0), ("vehicle.mp", math.inf), ("vehicle.ct", -5.0), ("vehicle.yp", 5.0),
    ("design.kp", 1e40), ("design.cf", 0.0), ("design.kf", math.nan), ("lqr.r", 0.0),
    ("lqr.log_weight.seat_disp", 40.0), ("road.paper.start_time", -1.0), ("road.bump.speed", 0.0),
    ("road.csv.method", "spline"), ("road.type", "gravel"),
]


@pytest.mark.parametrize("name, value", SAME_WORDS)
def test_nodes_refuse_with_the_words_of_susp_eval(tmp_path, capsys, name, value):
    from susp_ros.nodes.road_profile import SPECS as ROAD_SPECS
    from susp_ros.nodes.schemas import DESIGN_SPECS, LQR_SPECS, VEHICLE_SPECS

    spec = {s.name: s for s in VEHICLE_SPECS + DESIGN_SPECS + LQR_SPECS + ROAD_SPECS}[name]
    node_reason = spec.check(value)
    assert node_reason
    # the same value through susp eval
    yaml_value = value
    if isinstance(value, float) and not math.isfinite(value):
        yaml_value = ".nan" if math.isnan(value) else ".inf"
    if name.startswith("design."):
        argv = ["--design", _design_file(tmp_path, **{name[7:]: yaml_value})]
    else:
        argv = ["--mode", "active", "--params-file", _yaml(tmp_path, "p.yaml", f"{name}: {yaml_value}")]
    code, _, err = _run(capsys, ["eval", *argv])
    _refused(code, err, node_reason)
    # and the descriptor carries no range of its own (rclpy would refuse first, with other words)
    d = spec.descriptor()
    assert not d.floating_point_range and not d.integer_range


# --------------------------------------------------------------------------- the real command
def test_installed_susp_gives_one_line_and_no_traceback(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    for argv, words in ((["eval", "--duration", "0.0005"], "duration = 0.0005"),
                        (["eval", "--design", _design_file(tmp_path, kp=1e40)], "design.kp = 1e+40"),
                        (["optimize", "--bounds", "kp=5:1"], "inverted")):
        p = subprocess.run([sys.executable, "-m", "susp_ros.cli", *argv], cwd=ROOT, env=env, capture_output=True,
                           text=True, timeout=120)
        assert p.returncode == 2 and p.stdout == ""
        assert len(p.stderr.strip().splitlines()) == 1 and words in p.stderr, p.stderr
