"""The road's flags of ``susp sim`` and ``susp optimize``, as a user runs them (separate processes over DDS).

Oracle: ``susp eval`` with the same flags (the batch evaluator, tested against a parameter file in
``tests/test_road_flags.py``): the graph's episode on that road, and the optimiser's best design
evaluated on it, must give its numbers; the paper's road must give others (the flags did act).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from nodetest_util import compare_live_batch

from susp_ros.rosenv import ros_env

BUMP = ["--road", "bump", "--road-param", "height=0.03", "--road-param", "length=4.0", "--speed", "12"]


def _susp(*args: str, timeout: float = 300.0) -> dict:
    p = subprocess.run([sys.executable, "-m", "susp_ros.cli", *args, "--json"], env=ros_env(), capture_output=True,
                       text=True, timeout=timeout)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout)


@pytest.mark.timeout(600)
@pytest.mark.parametrize("mode", ["passive", "active"])
def test_sim_runs_the_flags_road(mode):
    design = f"paper-ga-{mode}"
    live = _susp("sim", "--design", design, "--duration", "2", *BUMP)
    batch = _susp("eval", "--design", design, "--duration", "2", *BUMP)
    paper = _susp("eval", "--design", design, "--duration", "2")
    compare_live_batch(live, batch)
    assert batch["seat_wrms"] != pytest.approx(paper["seat_wrms"], rel=1e-3)


@pytest.mark.timeout(600)
def test_sim_flags_override_the_file_road(tmp_path: Path):
    f = tmp_path / "road.yaml"
    f.write_text("/**:\n  ros__parameters:\n    road.type: iso8608\n    road.iso8608.road_class: B\n")
    live = _susp("sim", "--duration", "2", "--params-file", str(f), "--speed", "15")
    batch = _susp("eval", "--duration", "2", "--road-class", "B", "--speed", "15")
    compare_live_batch(live, batch)


@pytest.mark.timeout(900)
@pytest.mark.parametrize("backend", ["batch", "graph"])
def test_optimize_evaluates_on_the_flags_road(tmp_path: Path, backend):
    road = ["--road-class", "B", "--speed", "25", "--road-param", "seed=5"]
    budget = ["--budget", "8", "--pop-size", "4"] if backend == "batch" else ["--budget", "4", "--pop-size", "2"]
    best = _susp("optimize", "--method", "ga", "--seed", "3", *budget, "--duration", "1", "--backend", backend,
                 "--log", str(tmp_path / "trials.jsonl"), *road, timeout=600)
    d = tmp_path / "best.yaml"
    d.write_text("/**:\n  ros__parameters:\n    design:\n"
                 + "".join(f"      {k}: {float(v)!r}\n" for k, v in best["design"].items()))
    on_road = _susp("eval", "--design", str(d), "--duration", "1", *road)
    on_paper = _susp("eval", "--design", str(d), "--duration", "1")
    rtol = 1e-12 if backend == "batch" else 1e-9  # the graph == batch bound of the node tests
    assert best["objective"] == pytest.approx(on_road["objective"], rel=rtol)
    assert best["seat_wrms"] == pytest.approx(on_road["seat_wrms"], rel=rtol)
    assert on_road["seat_wrms"] != pytest.approx(on_paper["seat_wrms"], rel=1e-3)
