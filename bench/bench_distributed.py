"""Distributed evaluation: evaluations/s and CPU seconds per evaluation.

    sudo python bench/bench_distributed.py [--budget 800] [--graph-budget 16]

Batch back-end, GA passive, 10 s episodes at 1 kHz: 1 local evaluator (the optimizer's own), 1
and 2 remote evaluators (in a second network namespace joined by a veth pair, discovered by
``susp optimize --evaluators 0``).  Graph back-end, GA active, 2 s episodes: 1 and 2 graph
instances (``--graphs``).  CPU per evaluation = user + system CPU of this process and every child
(optimizer, evaluators, graph nodes; all are children, also those in the namespace) during the run,
divided by the evaluations: on a machine with more cores the evaluations/s of n evaluators can be
read off as about min(n, cores) / (CPU per evaluation).  The remote rows need root (ip netns).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from susp_ros.commands.optimize_cmd import optimize
from susp_ros.config import config_dir
from susp_ros.rosenv import exe_path, ros_env


def _cpu() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def _evaluator(name: str, duration: float) -> list[str]:
    args = [sys.executable, exe_path("evaluator"), "--ros-args", "-r", f"__node:={name}"]
    for n in ("vehicle.yaml", "road_paper.yaml", "lqr.yaml", "sim.yaml"):
        args += ["--params-file", str(config_dir() / n)]
    return args + ["-p", f"duration:={duration}"]


def _remote(n: int, budget: int, tmp: Path) -> tuple[float, float, float]:
    from susp_ros.netns import in_netns, two_hosts

    env = ros_env(46)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    with two_hosts() as (a, b):
        c0 = _cpu()
        evs = [subprocess.Popen(in_netns(b, _evaluator(f"evaluator_h2_{i}", 10.0)), env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
               for i in range(n)]
        try:
            p = subprocess.run(in_netns(a, [sys.executable, "-m", "susp_ros.cli", "optimize", "--method", "ga",
                                            "--seed", "1", "--budget", str(budget), "--evaluators", "0",
                                            "--min-evaluators", str(n), "--log", str(tmp / f"remote{n}.jsonl"),
                                            "--json"]),
                               env=env, capture_output=True, text=True, timeout=900)
        finally:
            for e in evs:
                os.killpg(e.pid, signal.SIGINT)
                e.wait(20)
        if p.returncode != 0:
            raise RuntimeError(p.stderr[-2000:])
        o = json.loads(p.stdout)
        return o["optimization"]["wall_time_s"], _cpu() - c0, o["objective"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=int, default=800)
    ap.add_argument("--graph-budget", type=int, default=16)
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        c0 = _cpu()
        s = optimize("ga", "passive", 1, a.budget, evaluators=1, log=str(tmp / "local.jsonl"))
        rows.append(("batch, 1 local evaluator", a.budget, s["wall_time_s"], _cpu() - c0, s["best_objective"]))
        for n in (1, 2):
            try:
                wall, cpu, best = _remote(n, a.budget, tmp)
                rows.append((f"batch, {n} remote evaluator(s) (netns)", a.budget, wall, cpu, best))
            except Exception as exc:  # noqa: BLE001 - not root: report and go on
                rows.append((f"batch, {n} remote evaluator(s): not run ({exc})", 0, float("nan"), float("nan"),
                             float("nan")))
        for g in (1, 2):
            c0 = _cpu()
            s = optimize("ga", "active", 1, a.graph_budget, backend="graph", graphs=g, pop_size=8, duration=2.0,
                         log=str(tmp / f"graph{g}.jsonl"))
            rows.append((f"graph back-end, {g} graph(s), 2 s active episodes", a.graph_budget, s["wall_time_s"],
                         _cpu() - c0, s["best_objective"]))
    print(f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    print("| set-up | evaluations | search wall (s) | evaluations/s | CPU s per evaluation (incl. start-up) | best |")
    print("|---|---|---|---|---|---|")
    for name, n, wall, cpu, best in rows:
        print(f"| {name} | {n} | {wall:.2f} | {n / wall if n else float('nan'):.1f} | "
              f"{cpu / n if n else float('nan'):.4f} | {best:.8g} |")


if __name__ == "__main__":
    main()
