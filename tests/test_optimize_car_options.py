"""``susp optimize --car-option``: both back-ends run the nonlinear car (issue 19).

Batch back-end: the optimiser's best design, evaluated again in this process on the same episode with the
same elements, has the same metrics (to round-off of the message fields), and they are not the linear
car's: the options reached the evaluator nodes over DDS.

Graph back-end: the options reach the plant of the graph through its parameter file (a curve given by a
path relative to the working directory, made absolute by the command); the same seed and budget give the
batch back-end's run, trial by trial: the same candidates and, to 1e-9, the same objectives.  The oracle is
the batch back-end's evaluator (the nonlinear car's compiled stepper over the whole episode, the law
inside it), an implementation independent of the plant's step-by-step lockstep and iso_metrics' streamed
metrics.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.nonlinear import CarOptions, load_curve
from susp_ros.core.params import Design
from susp_ros.core.road import Bump
from susp_ros.optim import read_trial_log

ROOT = Path(__file__).resolve().parent.parent
ROAD = ("--road", "bump", "--road-param", "height=0.12", "--road-param", "length=0.5", "--road-param",
        "start_time=0.1")
#: lift-off, a front bump stop and an asymmetric front damper (a path relative to the working directory)
CAR = ("--car-option", "tyre_liftoff=true", "--car-option", "bump_stop_k_front=50000",
       "--car-option", "bump_stop_clearance_front=0.02",
       "--car-option", "damper_curve_front=config/damper_asymmetric.csv")
#: a tiny GA (one population of 4, then one more) on 1 s episodes: the graph run stays short
RUN = ("optimize", "--method", "ga", "--seed", "3", "--budget", "8", "--pop-size", "4", "--duration", "1", *ROAD,
       *CAR, "--json")


def susp(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "susp_ros.cli", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=timeout)


def _run(tmp: Path, backend: str) -> tuple[dict, list]:
    log = tmp / f"trials_{backend}.jsonl"
    p = susp(*RUN, "--backend", backend, "--log", str(log), *(("--evaluators", "1") if backend == "batch" else ()))
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout), read_trial_log(log)[1]


@pytest.fixture(scope="module")
def batch_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, list]:
    return _run(tmp_path_factory.mktemp("batch"), "batch")


@pytest.mark.e2e
def test_the_evaluators_run_the_nonlinear_car_of_the_flags(batch_run):
    best, _ = batch_run
    d = Design(**best["design"])
    road = Bump(height=0.12, length=0.5, start_time=0.1)
    opts = CarOptions(tyre_liftoff=True, bump_stop_k_front=5e4, bump_stop_clearance_front=0.02,
                      damper_curve_front=load_curve(ROOT / "config" / "damper_asymmetric.csv"))
    ref = evaluate_one(d, EpisodeConfig(road=road, duration=1.0, options=opts))
    lin = evaluate_one(d, EpisodeConfig(road=road, duration=1.0))
    for k in ("seat_wrms", "seat_acc_max", "objective"):
        assert best[k] == pytest.approx(ref[k], rel=1e-12), k
    assert best["validity"] == ref["validity"] and best["liftoffs"] == ref["liftoffs"]
    assert sum(ref["liftoffs"]) > 0, "the road is too gentle: no wheel left it"
    assert abs(lin["seat_wrms"] - ref["seat_wrms"]) > 1e-6 * ref["seat_wrms"]


@pytest.mark.e2e
def test_the_graph_backend_runs_the_nonlinear_car_as_the_batch_backend(batch_run, tmp_path):
    best_b, trials_b = batch_run
    best_g, trials_g = _run(tmp_path, "graph")
    assert len(trials_g) == len(trials_b) == 8
    for tg, tb in zip(trials_g, trials_b, strict=True):  # the same candidates, proposed from the same results
        np.testing.assert_array_equal(tg.x, tb.x)
        assert tg.result["objective"] == pytest.approx(tb.result["objective"], rel=1e-9), tg.index
    assert best_g["design"] == best_b["design"]
    for k in ("seat_wrms", "seat_acc_max", "objective", "tyre_load_ratio_max", "time_airborne", "travel_max"):
        np.testing.assert_allclose(best_g[k], best_b[k], rtol=1e-9, err_msg=k)
    assert best_g["validity"] == best_b["validity"] and best_g["liftoffs"] == best_b["liftoffs"]


def test_a_bad_option_is_refused_before_starting_anything():
    """Only the options' own rules remain (both back-ends take every element): a rate limit needs a bandwidth."""
    p = susp("optimize", "--backend", "graph", "--car-option", "actuator_rate_limit=1e5", timeout=120)
    assert p.returncode == 2
    assert "needs vehicle.actuator_bandwidth_hz" in p.stderr.strip().splitlines()[-1], p.stderr
