"""The optimizer node over ROS: back-ends agree, seeds repeat, killed runs resume, faults are clear."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import uuid
from itertools import pairwise
from pathlib import Path

import pytest
from nodetest_util import batch_and_graph_trials
from waiting import poll_until, wait_until

from susp_ros.commands.optimize_cmd import optimize
from susp_ros.optim import read_trial_log
from susp_ros.rosenv import ros_env


def _susp(*args: str, env=None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "susp_ros.cli", *args], env=env or ros_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_batch_and_graph_backends_give_identical_metrics(tmp_path):
    kw = dict(pop_size=4, duration=2.0)
    a, b, ta, tb = batch_and_graph_trials(optimize, tmp_path, **kw)
    for x, y in zip(ta, tb, strict=True):
        assert list(x.x) == list(y.x)
        for k in ("seat_wrms", "body_jerk_max", "objective"):
            assert y.result[k] == pytest.approx(x.result[k], rel=1e-9)
        assert y.result["travel_max"] == pytest.approx(x.result["travel_max"], rel=1e-9)
    assert a["best_objective"] == pytest.approx(b["best_objective"], rel=1e-9)


def test_same_seed_same_result_and_progress_is_published(tmp_path):
    seen = []
    r1 = optimize("sa", "passive", 7, 64, pop_size=8, duration=2.0, log=str(tmp_path / "1.jsonl"),
                  progress=lambda m: seen.append((m.iteration, m.evaluations, m.best_objective)))
    r2 = optimize("sa", "passive", 7, 64, pop_size=8, duration=2.0, log=str(tmp_path / "2.jsonl"))
    r3 = optimize("sa", "passive", 8, 64, pop_size=8, duration=2.0, log=str(tmp_path / "3.jsonl"))
    assert r1["best_x"] == r2["best_x"] and r1["best_objective"] == r2["best_objective"]
    assert r3["best_x"] != r1["best_x"]
    assert seen and seen[-1][1] == 64
    assert all(b[2] <= a[2] for a, b in pairwise(seen)), "best objective must not increase"


@pytest.mark.timeout(900)  # two optimisations, the resumed one may take 300 s
def test_killed_run_resumes_to_the_uninterrupted_result(tmp_path):
    ref = optimize("ga", "passive", 5, 200, pop_size=20, duration=2.0, log=str(tmp_path / "ref.jsonl"))
    log = tmp_path / "killed.jsonl"
    args = ["optimize", "--method", "ga", "--mode", "passive", "--seed", "5", "--budget", "200",
            "--pop-size", "20", "--duration", "2", "--log", str(log), "--json"]
    p = _susp(*args)
    poll_until(lambda: log.exists() and len(log.read_text().splitlines()) > 61, 120)  # header + 3 generations
    p.send_signal(signal.SIGKILL)
    p.wait()
    n_logged = len(read_trial_log(log)[1])
    assert 60 <= n_logged < 200
    r = _susp("optimize", "--method", "ga", "--mode", "passive", "--seed", "5", "--budget", "200",
              "--pop-size", "20", "--duration", "2", "--resume", str(log), "--json")
    out, err = r.communicate(timeout=300)
    assert r.returncode == 0, err
    best = json.loads(out)
    assert best["objective"] == ref["best_objective"]
    assert best["design"] == ref["best"]["design"]
    assert best["optimization"]["n_replayed"] == n_logged
    assert best["optimization"]["n_new"] == 200 - n_logged


def test_corrupt_or_foreign_log_is_refused_untouched(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_bytes(b"not json at all\n{\"x\": 1}\n")
    before = bad.read_bytes()
    p = _susp("optimize", "--method", "ga", "--resume", str(bad))
    out, err = p.communicate(timeout=120)
    assert p.returncode != 0
    assert str(bad) in err and "Traceback" not in err
    assert bad.read_bytes() == before


def test_budget_too_small_is_refused_before_anything_starts():
    p = _susp("optimize", "--method", "ga", "--budget", "3")
    out, err = p.communicate(timeout=60)
    assert p.returncode != 0 and "budget" in err and "Traceback" not in err


@pytest.mark.timeout(600)  # its optimisation may take 300 s
def test_evaluator_death_is_survived_with_the_other_evaluator(tmp_path):
    marker = uuid.uuid4().hex
    env = ros_env()
    env["SUSP_TEST_MARK"] = marker
    log = tmp_path / "t.jsonl"
    p = _susp("optimize", "--method", "ga", "--mode", "passive", "--seed", "2", "--budget", "240",
              "--pop-size", "20", "--duration", "2", "--evaluators", "2", "--log", str(log), "--json", env=env)

    def evaluator_1() -> int | None:
        """The pid of this run's evaluator_1 once two generations are logged, else None."""
        if not (log.exists() and len(log.read_text().splitlines()) > 41):
            return None
        for d in Path("/proc").iterdir():
            try:
                if d.name.isdigit() and marker.encode() in (d / "environ").read_bytes() and \
                        b"__node:=evaluator_1" in (d / "cmdline").read_bytes():
                    return int(d.name)
            except OSError:
                continue
        return None

    wait_until(lambda: evaluator_1() is not None, 120, "two logged generations and evaluator_1's process")
    victim = evaluator_1()
    assert victim is not None
    os.kill(victim, signal.SIGKILL)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    best = json.loads(out)
    assert best["optimization"]["n_evals"] == 240
    assert len(read_trial_log(log)[1]) == 240
