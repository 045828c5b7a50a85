"""Dask across hosts: network namespaces as machines (as tests/nodes/test_distributed.py does for DDS).

A Dask scheduler and its workers in one namespace, started with Dask's own commands on that host's
address; ``susp optimize --dask tcp://HOST:PORT`` or ``susp sweep --dask tcp://HOST:PORT`` in the
other.  Oracles: the same search in this process on the core's batch evaluator (every trial equal,
bit for bit), the same sweep without ``--dask`` (results.csv and samples.csv equal as text, the
summary equal).  A worker killed mid-run (its nanny and worker process together, as a machine that
goes away) is survived: every evaluation is in the trial log once, in the order of the uninterrupted
run; every sample in results.csv once and every work item in the checkpoint once.  Needs root and ``ip netns``; the
namespaces, their veth pair and addresses (10.213.x.0/30) exist only inside them and are removed at
the end, even when the test fails.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from dask_procs import start_scheduler, start_worker, stop
from waiting import poll_until

from susp_ros.config import evaluator_episode_config
from susp_ros.optim import TrialLog, batch_evaluate_fn, read_trial_log, run


@pytest.fixture
def hosts():
    """Two network namespaces joined by a veth pair, as two hosts: (client's, cluster's, cluster's address)."""
    from susp_ros.errors import NetnsError
    from susp_ros.netns import two_hosts

    try:
        cm = two_hosts()
        a, b = cm.__enter__()
    except NetnsError as exc:
        pytest.skip(f"network-namespace tests need root and ip netns (CI runs as root): {exc}")
    try:
        out = subprocess.run(["ip", "-n", b, "-4", "-o", "addr", "show", "dev", "vb"], capture_output=True,
                             text=True, check=True, timeout=30).stdout
        yield a, b, out.split(" inet ")[1].split("/")[0]
    finally:
        cm.__exit__(None, None, None)


def _in(ns: str, argv: list[str]) -> list[str]:
    from susp_ros.netns import in_netns
    return in_netns(ns, argv)


def _reference(tmp_path: Path, budget: int, duration: float) -> Path:
    """The local run the remote one must reproduce: GA seed 1, population 20, in this process."""
    ev = batch_evaluate_fn("passive", evaluator_episode_config({"duration": duration}))
    run("ga", ev, seed=1, budget=budget, pop_size=20, log=TrialLog(tmp_path / "ref.jsonl"))
    return tmp_path / "ref.jsonl"


def _optimize_on(host: str, address: str, log: Path, budget: int, duration: float) -> subprocess.Popen:
    return subprocess.Popen(_in(host, [sys.executable, "-m", "susp_ros.cli", "optimize", "--method", "ga", "--mode",
                                       "passive", "--seed", "1", "--budget", str(budget), "--pop-size", "20",
                                       "--duration", str(duration), "--dask", address, "--log", str(log), "--json"]),
                            env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=log.parent)


def _run_losing_a_worker(tmp_path: Path, cluster: str, ip: str, start: Any,
                         progress: Any) -> tuple[int | None, int, str, str]:
    """A scheduler and two workers on host ``cluster``; ``start(address)`` the run on the other host; once
    ``progress()`` gives a count (not None), worker w2 is SIGKILLed with its nanny (the machine is gone).
    Returns (the count at the kill or None, the run's exit code, its stdout, its stderr)."""
    env = dict(os.environ)
    sched, address = start_scheduler(tmp_path, env, host=ip, wrap=_in(cluster, []))
    workers = [start_worker(address, tmp_path, env, name=w, host=ip, wrap=_in(cluster, [])) for w in ("w1", "w2")]
    killed_at = None
    try:
        slog = tmp_path / "scheduler.log"  # this process cannot reach the other host's scheduler: its log
        assert poll_until(lambda: slog.read_text().count("Register worker") >= 2, 120), slog.read_text()[-2000:]
        p = start(address)
        if poll_until(lambda: p.poll() is not None or progress() is not None, 200, poll=0.01) and p.poll() is None:
            killed_at = progress()
            stop(workers[1], 9)
        out, err = p.communicate(timeout=300)
    finally:
        for w in workers:
            stop(w)
        stop(sched)
    return killed_at, p.returncode, out, err


def _lines(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


def _same_trials(a: Path, b: Path, n: int) -> None:
    _, ta, _ = read_trial_log(a)
    _, tb, _ = read_trial_log(b)
    assert len(ta) == len(tb) == n  # nothing lost, nothing twice
    for x, y in zip(ta, tb, strict=True):
        assert list(x.x) == list(y.x)
        for k in ("objective", "seat_wrms", "travel_max", "tyre_defl_max", "g"):
            assert y.result[k] == x.result[k], k


@pytest.mark.timeout(300)
def test_a_scheduler_and_worker_on_another_host_give_the_local_result(hosts, tmp_path):
    a, b, ip = hosts
    ref = _reference(tmp_path, 40, 1.0)
    env = dict(os.environ)
    sched, address = start_scheduler(tmp_path, env, host=ip, wrap=_in(b, []))
    worker = start_worker(address, tmp_path, env, host=ip, wrap=_in(b, []))
    try:
        p = _optimize_on(a, address, tmp_path / "remote.jsonl", 40, 1.0)
        out, err = p.communicate(timeout=240)
    finally:
        stop(worker)
        stop(sched)
    assert p.returncode == 0, err[-3000:]
    assert json.loads(out)["optimization"]["engine"] == f"dask {address} (1 worker)"
    _same_trials(ref, tmp_path / "remote.jsonl", 40)


@pytest.mark.timeout(400)
def test_a_worker_killed_mid_run_is_survived(hosts, tmp_path):
    a, b, ip = hosts
    budget, duration = 300, 5.0
    ref = _reference(tmp_path, budget, duration)
    log = tmp_path / "remote.jsonl"
    killed_at, code, out, err = _run_losing_a_worker(
        tmp_path, b, ip, lambda address: _optimize_on(a, address, log, budget, duration),
        lambda: _lines(log) - 1 if _lines(log) > 61 else None)  # three generations done
    assert killed_at is not None and killed_at < budget, "the worker was not killed mid-run"
    assert code == 0, err[-3000:]
    assert json.loads(out)["optimization"]["n_evals"] == budget
    _same_trials(ref, log, budget)


# ---------------------------------------------------------------- susp sweep on the other host
SWEEP = ["sweep", "--analysis", "mc", "--factor", "design.kf=75000:100000", "--factor", "design.cf=875:3000",
         "--factor", "payload.mass=lognormal:150:0.3", "--batch", "8", "--quiet", "--json", "--no-plots"]


def _sweep_local(out: Path, samples: int) -> dict:
    """The sweep in this process (no --dask): the reference."""
    import contextlib
    import io

    from susp_ros.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main([*SWEEP, "--samples", str(samples), "--out", str(out)]) == 0
    return json.loads(buf.getvalue())


def _sweep_on(host: str, address: str, out: Path, samples: int) -> subprocess.Popen:
    return subprocess.Popen(_in(host, [sys.executable, "-m", "susp_ros.cli", *SWEEP, "--samples", str(samples),
                                       "--out", str(out), "--dask", address]),
                            env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _same_results(a: Path, b: Path, n: int) -> None:
    ra = (a / "results.csv").read_text().splitlines()
    rb = (b / "results.csv").read_text().splitlines()
    assert len(rb) == n + 1 and [r.split(",")[0] for r in rb[1:]] == [str(i) for i in range(n)]  # each sample once
    assert ra == rb  # the same numbers, as text (repr of every float)
    assert (a / "samples.csv").read_text() == (b / "samples.csv").read_text()


@pytest.mark.timeout(300)
def test_sweep_on_another_hosts_dask_gives_the_local_result(hosts, tmp_path):
    a, b, ip = hosts
    ref = _sweep_local(tmp_path / "local", 24)
    env = dict(os.environ)
    sched, address = start_scheduler(tmp_path, env, host=ip, wrap=_in(b, []))
    worker = start_worker(address, tmp_path, env, host=ip, wrap=_in(b, []))
    try:
        p = _sweep_on(a, address, tmp_path / "remote", 24)
        out, err = p.communicate(timeout=240)
    finally:
        stop(worker)
        stop(sched)
    assert p.returncode == 0, err[-3000:]
    res = json.loads(out)
    assert res["engine"] == f"dask {address} (1 worker)"
    assert res["robustness"] == ref["robustness"]
    _same_results(tmp_path / "local", tmp_path / "remote", 24)


@pytest.mark.timeout(400)
def test_sweep_survives_a_worker_killed_mid_sweep(hosts, tmp_path):
    a, b, ip = hosts
    n = 128
    ref = _sweep_local(tmp_path / "local", n)
    ck = tmp_path / "remote" / "checkpoint.jsonl"
    killed_at, code, out, err = _run_losing_a_worker(
        tmp_path, b, ip, lambda address: _sweep_on(a, address, tmp_path / "remote", n),
        lambda: _lines(ck) if _lines(ck) > 3 else None)  # some work items done, most to come
    assert killed_at is not None and killed_at < n // 8 - 1, "the worker was not killed mid-sweep"
    assert code == 0, err[-3000:]
    assert json.loads(out)["robustness"] == ref["robustness"]
    _same_results(tmp_path / "local", tmp_path / "remote", n)
    def item_ids(path: Path) -> list[int]:
        return [json.loads(line)["item"] for line in path.read_text().splitlines()[1:]]

    items, local = item_ids(ck), item_ids(tmp_path / "local" / "checkpoint.jsonl")
    assert sorted(items) == sorted(local) == sorted(set(local)), "a work item twice (or lost) in the checkpoint"
