"""``susp eval`` of failed, degenerate and not-quite-linear episodes, as a new user runs it (issue 19).

The issue's three reproductions, each through the command in a subprocess: a CSV road with a huge
bump (finite, so computed: no fixed threshold), an unstable sampled LQR (failed: exit 1, one line
why, no metric as a number, no comfort verdict) and a design whose static wheel load is not
positive (refused with its reason).  Then the nonlinear car's options from a parameter file and
``--car-option``, the validity line of a linear episode, and ``--method spectral`` with an element on.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from susp_ros.core.evaluate import RESULT_KEYS, EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.core.road import MeasuredRoad

ROOT = Path(__file__).resolve().parent.parent
GA_P = PAPER_DESIGNS["paper-ga-passive"]
BUMP = ("--road", "bump", "--road-param", "height=0.12", "--road-param", "length=0.5", "--road-param", "start_time=0.1")


def susp(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "susp_ros.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def _params(path: Path, section: dict) -> Path:
    import yaml

    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": section}}))
    return path


def _errors(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ": error:" in ln]


def test_a_huge_but_finite_bump_is_computed_not_called_diverged(tmp_path):
    """Reproduction 1: a 1e6 m bump in a CSV road; the response is finite and linear in the bump height."""
    csv = tmp_path / "bump.csv"
    csv.write_text("x,z\n0,0\n10,0\n10.5,1000000\n11,0\n100,0\n")
    p = susp("eval", "--road", "csv", "--road-param", f"path={csv}", "--road-param", "method=linear",
             "--duration", "2", "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["error"] is None and r["seat_acc_max"] > 1e7 and r["seat_wrms"] > 0.0
    # the oracle: the linear car's response to a 1 m bump of the same shape, times 1e6
    small = tmp_path / "small.csv"
    small.write_text("x,z\n0,0\n10,0\n10.5,1\n11,0\n100,0\n")
    ref = evaluate_one(GA_P, EpisodeConfig(road=MeasuredRoad.from_csv(small, method="linear"), duration=2.0))
    for k in ("seat_acc_max", "seat_wrms", "seat_vdv", "body_acc_max"):
        assert r[k] == pytest.approx(1e6 * ref[k], rel=1e-9), k
    assert any("linear model invalid" in v for v in r["validity"])  # and it says what the car would really do
    assert any("linear model invalid" in ln for ln in p.stderr.splitlines())


@pytest.mark.parametrize("lqr", [{"r": 1e-12},
                                 {"log_weight": {"seat_disp": 16.0, "body_vel": 16.0, "roll": 16.0, "pitch": 16.0}}])
@pytest.mark.parametrize("json_out", [True, False])
def test_an_unstable_sampled_lqr_fails_saying_why_with_no_metric_and_no_verdict(tmp_path, lqr, json_out):
    """Reproduction 2: exit 1, one error line on stderr, every metric null (JSON) or absent (table)."""
    f = _params(tmp_path / "lqr.yaml", {"lqr": lqr})
    p = susp("eval", "--design", "paper-ga-active", "--params-file", str(f), "--duration", "2",
             *(["--json"] if json_out else []))
    assert p.returncode == 1, (p.stdout, p.stderr)
    errs = _errors(p.stderr)
    assert len(errs) == 1 and "unstable" in errs[0] and "diverged" in errs[0], p.stderr
    if json_out:
        r = json.loads(p.stdout)
        assert "unstable" in r["error"] and r["feasible"] is False
        assert all(r[k] is None for k in RESULT_KEYS if k != "feasible")
    else:
        assert "FAILED" in p.stdout and "comfort" not in p.stdout.replace("no comfort verdict", "")
        assert "uncomfortable" not in p.stdout
        assert "m/s^2" not in p.stdout


def test_a_design_whose_static_wheel_load_is_not_positive_is_refused(tmp_path):
    """Reproduction 3: design.kr = 1e-300 leaves the front left wheel with a negative static load."""
    d = dict(GA_P.as_dict(), kr=1e-300)
    f = _params(tmp_path / "kr.yaml", {"design": d})
    p = susp("eval", "--design", str(f), "--duration", "2", "--json")
    assert p.returncode == 1
    r = json.loads(p.stdout)
    assert r["error"].startswith("refused: the static load of wheel FL is -") and "not positive" in r["error"]
    assert r["tyre_load_ratio_max"] is None and r["natural_freq_hz"] is None
    assert _errors(p.stderr) == [f"susp eval: error: the episode failed: {r['error']}"]


def test_car_options_from_a_parameter_file_and_the_flag_are_the_same_episode(tmp_path):
    (tmp_path / "curves").mkdir()
    (tmp_path / "curves" / "damper.csv").write_text("v,f\n-1,-0.6\n0,0\n1,1.4\n")
    f = _params(tmp_path / "car.yaml", {"vehicle": {"tyre_liftoff": True, "bump_stop_k_front": 50000.0,
                                                    "damper_curve_front": "curves/damper.csv"}})
    a = susp("eval", "--params-file", str(f), *BUMP, "--duration", "2", "--json")
    b = susp("eval", "--car-option", "tyre_liftoff=true", "--car-option", "bump_stop_k_front=50000",
             "--car-option", f"damper_curve_front={tmp_path / 'curves' / 'damper.csv'}", *BUMP,
             "--duration", "2", "--json")
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    ra, rb = json.loads(a.stdout), json.loads(b.stdout)
    assert ra == rb
    lin = json.loads(susp("eval", *BUMP, "--duration", "2", "--json").stdout)
    assert ra["seat_wrms"] != lin["seat_wrms"]  # the elements act
    bad = susp("eval", "--car-option", "bump_stop_k_front=-1")
    assert bad.returncode == 2 and "vehicle.bump_stop_k_front = -1" in bad.stderr
    unknown = susp("eval", "--car-option", "tyre_lift=true")
    assert unknown.returncode == 2 and "not an option of the car" in unknown.stderr


def test_spectral_with_an_element_on_says_it_uses_the_linearisation():
    p = susp("eval", "--method", "spectral", "--car-option", "tyre_liftoff=true", "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert "uses the linearisation" in r["linearised"] and "vehicle.tyre_liftoff" in r["linearised"]
    assert "uses the linearisation" in p.stderr
    plain = susp("eval", "--method", "spectral", "--json")
    assert "linearised" not in json.loads(plain.stdout) and "linearisation" not in plain.stderr


def test_spectral_optimisation_with_an_element_on_says_it_uses_the_linearisation():
    p = susp("optimize", "--objective", "spectral", "--method", "ga", "--budget", "20", "--pop-size", "10",
             "--car-option", "bump_stop_k_front=50000", "--json")
    assert p.returncode == 0, p.stderr
    assert "--objective spectral uses the linearisation" in p.stderr and "vehicle.bump_stop_k_front" in p.stderr
