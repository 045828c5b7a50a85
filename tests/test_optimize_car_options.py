"""``susp optimize --car-option``: the batch back-end's evaluator processes run the nonlinear car (issue 19).

The optimiser's best design, evaluated again in this process on the same episode with the same
elements, has the same metrics (to round-off of the message fields), and they are not the linear
car's: the options reached the evaluator nodes over DDS.  The graph back-end refuses the options
before any process starts (its plant does not step the elements yet).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.nonlinear import CarOptions
from susp_ros.core.params import Design
from susp_ros.core.road import Bump

ROOT = Path(__file__).resolve().parent.parent
ROAD = ("--road", "bump", "--road-param", "height=0.12", "--road-param", "length=0.5", "--road-param",
        "start_time=0.1")


def susp(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "susp_ros.cli", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.e2e
def test_the_evaluators_run_the_nonlinear_car_of_the_flags():
    p = susp("optimize", "--method", "ga", "--budget", "20", "--pop-size", "10", "--evaluators", "1",
             "--duration", "2", *ROAD, "--car-option", "tyre_liftoff=true", "--car-option", "bump_stop_k_front=50000",
             "--car-option", "bump_stop_clearance_front=0.02", "--json")
    assert p.returncode == 0, p.stderr
    best = json.loads(p.stdout)
    d = Design(**best["design"])
    road = Bump(height=0.12, length=0.5, start_time=0.1)
    opts = CarOptions(tyre_liftoff=True, bump_stop_k_front=5e4, bump_stop_clearance_front=0.02)
    ref = evaluate_one(d, EpisodeConfig(road=road, duration=2.0, options=opts))
    lin = evaluate_one(d, EpisodeConfig(road=road, duration=2.0))
    for k in ("seat_wrms", "seat_acc_max", "objective"):
        assert best[k] == pytest.approx(ref[k], rel=1e-12), k
    assert abs(lin["seat_wrms"] - ref["seat_wrms"]) > 1e-6 * ref["seat_wrms"]


def test_the_graph_backend_refuses_the_options_before_starting_anything():
    p = susp("optimize", "--backend", "graph", "--car-option", "tyre_liftoff=true", timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines()[-1] == ("susp optimize: error: --car-option: the graph back-end's plant "
                                                 "does not step the nonlinear car yet; use --backend batch")
