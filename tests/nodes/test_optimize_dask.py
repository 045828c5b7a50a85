"""Dask under ``susp optimize --dask`` and under the ``evaluator`` node (``dask_scheduler``): the numbers without it.

Oracles: the same seed through the optimizer node and evaluator nodes that evaluate in the node
(GA), and the in-process search on the core's batch evaluator (SA, which the node path equals:
tests/nodes/test_optimizer.py); every trial equal, bit for bit.  The evaluator's cluster is started
with Dask's own commands (``dask scheduler``, ``dask worker``) on 127.0.0.1.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from dask_procs import start_scheduler, start_worker, stop, wait_workers

from susp_ros.commands.optimize_cmd import optimize, optimize_on_engine
from susp_ros.config import evaluator_episode_config
from susp_ros.optim import TrialLog, batch_evaluate_fn, read_trial_log, run
from susp_ros.rosenv import exe_path, ros_env

pytestmark = pytest.mark.timeout(300)


def _same_trials(a: Path, b: Path, n: int) -> None:
    _, ta, _ = read_trial_log(a)
    _, tb, _ = read_trial_log(b)
    assert len(ta) == len(tb) == n
    for x, y in zip(ta, tb, strict=True):
        assert list(x.x) == list(y.x)
        for k in ("objective", "seat_wrms", "travel_max", "tyre_defl_max", "g", "feasible"):
            assert y.result[k] == x.result[k], k


GA = dict(pop_size=6, duration=1.0)  # seed 5, budget 12


@pytest.fixture(scope="module")
def nodes_ref(tmp_path_factory):
    """GA through the optimizer node and two evaluator nodes that evaluate in the node: (summary, trial log)."""
    d = tmp_path_factory.mktemp("nodes")
    return optimize("ga", "passive", 5, 12, log=str(d / "nodes.jsonl"), log_dir=d / "logs", **GA), d / "nodes.jsonl"


def test_ga_on_one_dask_worker_equals_the_evaluator_nodes(nodes_ref, tmp_path):
    ref, ref_log = nodes_ref
    res = optimize_on_engine("ga", "passive", 5, 12, dask="local:1", log=str(tmp_path / "dask.jsonl"), **GA)
    assert res["engine"] == "dask local (1 worker)"
    assert res["best_objective"] == ref["best_objective"] and res["best_x"] == ref["best_x"]
    assert res["history"] == ref["history"]
    _same_trials(ref_log, tmp_path / "dask.jsonl", 12)


def test_evaluator_node_on_a_dask_scheduler_equals_evaluating_in_the_node(nodes_ref, tmp_path):
    """The optimizer node's batch back-end, one real evaluator process whose batches go to a Dask scheduler
    and worker started with Dask's commands: the trials of the evaluators that evaluate in the node."""
    from distributed import Client

    ref, ref_log = nodes_ref
    sched, address = start_scheduler(tmp_path, dict(os.environ))
    worker = start_worker(address, tmp_path, dict(os.environ))
    ev = None
    try:
        wait_workers(address, 1)
        env = ros_env(int(os.environ["ROS_DOMAIN_ID"]))
        with open(tmp_path / "evaluator.log", "ab") as fh:
            ev = subprocess.Popen([sys.executable, exe_path("evaluator"), "--ros-args", "-r", "__node:=evaluator_dask",
                                   "-p", "duration:=1.0", "-p", f"dask_scheduler:={address}"], env=env, stdout=fh,
                                  stderr=subprocess.STDOUT, start_new_session=True)
        res = optimize("ga", "passive", 5, 12, evaluators=0, min_evaluators=1, evaluator_pattern="*evaluator_dask",
                       log=str(tmp_path / "dask.jsonl"), log_dir=tmp_path / "logs", **GA)
        with Client(address, timeout=30) as c:
            executed = sum(c.run(lambda dask_worker: dask_worker.state.executed_count).values())
    finally:
        if ev is not None:
            stop(ev, 2)  # SIGINT: the node shuts down as a user's Ctrl-C would
        stop(worker)
        stop(sched)
    assert res["best_objective"] == ref["best_objective"] and res["best_x"] == ref["best_x"]
    _same_trials(ref_log, tmp_path / "dask.jsonl", 12)
    log = (tmp_path / "evaluator.log").read_text()
    assert f"evaluating on dask {address} (1 worker)" in log, log[-2000:]
    assert executed >= 2, "the Dask worker evaluated nothing"  # two generations, at least one item each
    assert "Traceback" not in log


def test_sa_cli_on_two_dask_workers_equals_the_in_process_search(tmp_path):
    """``susp optimize --dask local:2 --json``: stdout is the JSON alone (the cluster is quiet)."""
    log = tmp_path / "dask.jsonl"
    p = subprocess.run([sys.executable, "-m", "susp_ros.cli", "optimize", "--method", "sa", "--mode", "passive",
                        "--seed", "2", "--budget", "8", "--pop-size", "4", "--duration", "1", "--dask", "local:2",
                        "--log", str(log), "--json"], capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    best = json.loads(p.stdout)
    assert best["optimization"]["engine"] == "dask local (2 workers)"
    ev = batch_evaluate_fn("passive", evaluator_episode_config({"duration": 1.0}))
    ref = run("sa", ev, seed=2, budget=8, pop_size=4, log=TrialLog(tmp_path / "ref.jsonl"))
    assert best["objective"] == ref.best_objective
    _same_trials(tmp_path / "ref.jsonl", log, 8)


def test_dask_with_the_graph_backend_is_refused():
    p = subprocess.run([sys.executable, "-m", "susp_ros.cli", "optimize", "--backend", "graph", "--dask", "local"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip() == ("susp optimize: error: --dask evaluates the batch back-end's episodes; the graph "
                                "back-end runs node graphs")


def test_spectral_objective_on_dask_equals_in_process(tmp_path):
    """``--objective spectral --dask local:1``: the search of ``--objective spectral`` in this process."""
    from susp_ros.core.params import Vehicle
    from susp_ros.core.road import ISO8608Road
    from susp_ros.optim.spectral import optimize_spectral

    p = subprocess.run([sys.executable, "-m", "susp_ros.cli", "optimize", "--objective", "spectral", "--method", "ga",
                        "--seed", "4", "--budget", "24", "--pop-size", "8", "--json", "--log",
                        str(tmp_path / "b.jsonl"), "--dask", "local:1"],
                       capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    b = json.loads(p.stdout)
    v = Vehicle()  # the command's default road: class C at 20 m/s
    a = optimize_spectral("ga", "passive", 4, 24, ISO8608Road("C", 20.0, a=v.a, b=v.b), pop_size=8,
                          log=tmp_path / "a.jsonl")
    assert b["optimization"]["engine"] == "dask local (1 worker)"
    assert a["best_objective"] == b["objective"] and a["best"]["design"] == b["design"]
    _, ta, _ = read_trial_log(tmp_path / "a.jsonl")
    _, tb, _ = read_trial_log(tmp_path / "b.jsonl")
    assert [list(t.x) for t in ta] == [list(t.x) for t in tb] and len(ta) == 24
    assert [t.result["objective"] for t in ta] == [t.result["objective"] for t in tb]
