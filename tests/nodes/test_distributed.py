"""Evaluators found on the network, several graphs for the graph back-end, hosts as network namespaces.

Oracles: the same optimisation with local evaluators (seeded: every trial must be equal), and the
batch evaluator for the graph episodes.  The network-namespace tests need root and ``ip netns``
(CI runs as root); the namespaces, veth pair and addresses (10.213.x.0/30) exist only inside the
namespaces the test creates and are removed when it ends, even when it fails.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from dask_procs import stop
from waiting import poll_until

from susp_ros.commands.optimize_cmd import optimize
from susp_ros.config import config_dir
from susp_ros.optim import read_trial_log
from susp_ros.rosenv import exe_path, ros_env

PARAMS = [str(config_dir() / n) for n in ("vehicle.yaml", "road_paper.yaml", "lqr.yaml", "sim.yaml")]


def _evaluator_args(name: str, namespace: str = "", duration: float = 10.0) -> list[str]:
    args = [sys.executable, exe_path("evaluator"), "--ros-args", "-r", f"__node:={name}"]
    if namespace:
        args += ["-r", f"__ns:={namespace}"]
    for f in PARAMS:
        args += ["--params-file", f]
    return args + ["-p", f"duration:={duration}"]


def _start(argv: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    fh = open(log, "ab")  # noqa: SIM115 - closed with the process by the OS
    return subprocess.Popen(argv, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(p: subprocess.Popen) -> int:
    """End ``p``'s process group with SIGINT (SIGKILL after 10 s)."""
    return stop(p, signal.SIGINT)


def _same_trials(a: Path, b: Path) -> None:
    _, ta, _ = read_trial_log(a)
    _, tb, _ = read_trial_log(b)
    assert len(ta) == len(tb)
    for x, y in zip(ta, tb, strict=True):
        assert list(x.x) == list(y.x)
        assert y.result["objective"] == x.result["objective"]
        assert y.result["seat_wrms"] == x.result["seat_wrms"]


def test_split_is_proportional_to_speed():
    from susp_ros.optim.scheduler import split as _split

    chunks = _split(20, [3.0, 1.0])
    assert [len(c) for c in chunks] == [15, 5]
    assert np.concatenate(chunks).tolist() == list(range(20))
    assert [len(c) for c in _split(10, [0.0, 0.0, 0.0])] == [4, 3, 3]  # unmeasured: equal shares
    assert [len(c) for c in _split(9, [2.0, 0.0, 1.0])] == [4, 3, 2]  # unmeasured = mean of the measured
    assert sum(len(c) for c in _split(7, [5.0, 1e-9])) == 7


def test_discovered_evaluators_give_the_local_result_and_a_late_one_is_used(tmp_path):
    """--evaluators 0: two evaluators already running (any names matching the pattern, in a namespace),
    a third joins mid-run; the trials equal a run with the optimizer's own evaluators."""
    ref_log, log = tmp_path / "ref.jsonl", tmp_path / "disc.jsonl"
    kw = dict(pop_size=20, duration=10.0)
    ref = optimize("ga", "passive", 1, 1200, log=str(ref_log), **kw)
    env = ros_env(int(os.environ["ROS_DOMAIN_ID"]))
    procs = [_start(_evaluator_args(n, "/h1"), env, tmp_path / f"{n}.log") for n in ("evaluator_a", "worker_evaluator")]
    late = None
    try:
        import threading

        def join_late() -> None:
            nonlocal late
            if poll_until(lambda: log.exists() and len(log.read_text().splitlines()) > 41, 120,  # two generations
                          poll=0.02):
                late = _start(_evaluator_args("evaluator_late", "/h2"), env, tmp_path / "late.log")

        th = threading.Thread(target=join_late)
        th.start()
        res = optimize("ga", "passive", 1, 1200, evaluators=0, min_evaluators=2, log=str(log),
                       log_dir=tmp_path / "logs", **kw)
        th.join()
    finally:
        for p in procs + ([late] if late else []):
            _stop(p)
    assert res["best_objective"] == ref["best_objective"]
    assert res["best_x"] == ref["best_x"]
    _same_trials(ref_log, log)
    opt_log = (tmp_path / "logs" / "optimizer.log").read_text()
    assert "/h1/evaluator_a" in opt_log and "/h1/worker_evaluator" in opt_log
    assert late is not None
    assert "evaluator(s) joined: /h2/evaluator_late" in opt_log, opt_log[-2000:]
    joined = opt_log.index("evaluator(s) joined: /h2/evaluator_late")
    assert "iteration" in opt_log[joined:], "the late evaluator joined only after the last batch"


def test_too_few_evaluators_is_a_clear_bounded_error(tmp_path):
    from susp_ros.errors import GraphError

    t0 = time.monotonic()
    with pytest.raises(GraphError, match=r"only 0 of 2 evaluator\(s\) matching '\*nobody\*'"):
        optimize("ga", "passive", 1, 40, pop_size=10, duration=2.0, evaluators=0, min_evaluators=2,
                 evaluator_pattern="*nobody*", discovery_timeout=2.0, log=str(tmp_path / "t.jsonl"),
                 log_dir=tmp_path / "logs")
    assert "waiting up to 2 s for 2 evaluator(s)" in (tmp_path / "logs" / "optimizer.log").read_text()
    assert time.monotonic() - t0 < 120


def test_graph_backend_over_two_graphs_equals_one_graph(tmp_path):
    kw = dict(pop_size=4, duration=2.0, backend="graph")
    one = optimize("ga", "active", 3, 8, log=str(tmp_path / "one.jsonl"), **kw)
    two = optimize("ga", "active", 3, 8, graphs=2, log=str(tmp_path / "two.jsonl"), log_dir=tmp_path / "logs", **kw)
    assert two["best_objective"] == pytest.approx(one["best_objective"], rel=1e-12)
    _, ta, _ = read_trial_log(tmp_path / "one.jsonl")
    _, tb, _ = read_trial_log(tmp_path / "two.jsonl")
    assert len(ta) == len(tb) == 8
    for x, y in zip(ta, tb, strict=True):
        assert list(x.x) == list(y.x)
        for k in ("objective", "seat_wrms", "body_jerk_max", "travel_max"):
            assert y.result[k] == pytest.approx(x.result[k], rel=1e-12)
    # both graphs ran episodes (each plant logs the episodes it ran)
    for ns in ("g0", "g1"):
        assert (tmp_path / "logs" / ns / "plant.log").exists()


# ---------------------------------------------------------------- network namespaces as hosts
@pytest.fixture
def hosts():
    """Two network namespaces joined by a veth pair, as two hosts (removed at the end, even on failure)."""
    from susp_ros.errors import NetnsError
    from susp_ros.netns import two_hosts

    try:
        cm = two_hosts()
        names = cm.__enter__()
    except NetnsError as exc:
        pytest.skip(f"network-namespace tests need root and ip netns (CI runs as root): {exc}")
    try:
        yield names
    finally:
        cm.__exit__(None, None, None)


def _host_env(domain: int) -> dict[str, str]:
    env = ros_env(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    return env


def _in(ns: str, argv: list[str]) -> list[str]:
    from susp_ros.netns import in_netns
    return in_netns(ns, argv)


def _optimize_on(host: str, env: dict[str, str], log: Path, budget: int, extra: list[str] = ()) -> subprocess.Popen:
    return subprocess.Popen(_in(host, [sys.executable, "-m", "susp_ros.cli", "optimize", "--method", "ga",
                                       "--mode", "passive", "--seed", "1", "--budget", str(budget), "--pop-size",
                                       "20", "--duration", "10", "--evaluators", "0", "--log", str(log), "--json",
                                       *extra]),
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _local_reference(tmp_path: Path, budget: int) -> tuple[Path, Path, dict]:
    """The run on one machine the remote runs must reproduce: its trial log, the remote run's log path, result."""
    ref_log, log = tmp_path / "ref.jsonl", tmp_path / "remote.jsonl"
    return ref_log, log, optimize("ga", "passive", 1, budget, pop_size=20, duration=10.0, log=str(ref_log))


@pytest.mark.timeout(600)  # its optimisation may take 300 s
def test_remote_evaluators_only_give_the_local_result(hosts, tmp_path):
    a, b = hosts
    ref_log, log, ref = _local_reference(tmp_path, 400)
    env = _host_env(46)
    ev = _start(_in(b, _evaluator_args("evaluator_h2", duration=10.0)), env, tmp_path / "h2.log")
    try:
        p = _optimize_on(a, env, log, 400)
        out, err = p.communicate(timeout=300)
    finally:
        code = _stop(ev)
    assert p.returncode == 0, err[-3000:]
    best = json.loads(out)
    assert best["objective"] == ref["best_objective"]
    assert best["design"] == ref["best"]["design"]
    _same_trials(ref_log, log)
    assert code == 0
    assert "Traceback" not in (tmp_path / "h2.log").read_text()


@pytest.mark.timeout(600)  # its optimisation may take 300 s
def test_remote_evaluator_killed_mid_run_is_survived(hosts, tmp_path):
    a, b = hosts
    ref_log, log, ref = _local_reference(tmp_path, 800)
    env = _host_env(47)
    evs = [_start(_in(b, _evaluator_args(n, duration=10.0)), env, tmp_path / f"{n}.log")
           for n in ("evaluator_h2a", "evaluator_h2b")]
    killed_at = None
    try:
        p = _optimize_on(a, env, log, 800, ["--min-evaluators", "2"])
        if poll_until(lambda: p.poll() is not None or (log.exists() and len(log.read_text().splitlines()) > 101),
                      200, poll=0.01) and p.poll() is None:  # five generations done
            killed_at = len(log.read_text().splitlines()) - 1
            os.killpg(evs[1].pid, signal.SIGKILL)
        out, err = p.communicate(timeout=300)
    finally:
        for e in evs:
            _stop(e)
    assert killed_at is not None and killed_at < 800, "the evaluator was not killed mid-run"
    assert p.returncode == 0, err[-3000:]
    best = json.loads(out)
    assert best["objective"] == ref["best_objective"]
    assert best["optimization"]["n_evals"] == 800
    _same_trials(ref_log, log)
