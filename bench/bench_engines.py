"""Study engines side by side: episodes per second and CPU per episode of a design sweep.

    python bench/bench_engines.py [--samples 10000] [--time-samples N] [--no-netns] [--no-dds]

A scrambled Sobol sample of the six design variables in the Table 2 box (seed 0), evaluated

* in the time domain (the paper's 10 s episode at 1 kHz, passive; work items of 100 designs,
  ``optim.work_items.evaluate_designs`` with the episode shared) and
* spectrally (passive, ISO 8608 class C at 20 m/s; work items of 100 designs,
  ``optim.work_items.evaluate_rows`` with the ``SpectralEvaluator`` shared),

on: this process (``LocalEngine``; numba threads over designs), ``--dask local:1`` and ``local:2``,
a Dask worker in a second network namespace (scheduler and worker started with ``dask scheduler``
/ ``dask worker`` there, the client in the first; root and ip netns), and, time domain only, the DDS
evaluator path (``susp optimize --evaluators 2``: GA with population 100, so the same number of
episodes through two evaluator nodes and the optimizer node's scheduler).

Per row: the evaluation's wall time (engine up, every worker warm: one item each first), episodes/s,
the start-up wall time (engine and warm-up; for the DDS row the nodes' start and discovery), and
CPU seconds per episode = user + system CPU of this process and of every child (workers, scheduler,
nodes; reaped at the end of the row) over the whole row, start-up included, divided by the
episodes.  Every row's results are checked against the in-process ones (bit for bit); the DDS row
evaluates the GA's designs instead, so it is checked only for its count.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
_PATH = os.environ.get("PYTHONPATH", "")
os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, _PATH.split(os.pathsep))])  # workers: this tree
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

ITEM = 100  # designs per work item


def _cpu() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def _designs(n: int) -> np.ndarray:
    from scipy.stats import qmc

    from susp_ros.optim import SearchSpace

    with warnings.catch_warnings():  # n need not be a power of 2 here: a sample, not an integration rule
        warnings.simplefilter("ignore", UserWarning)
        return SearchSpace.default().from_unit(qmc.Sobol(6, scramble=True, seed=0).random(n))


def _work(kind: str, n: int) -> tuple[Any, list[Any], Any]:
    """(fn, items, shared) of ``n`` designs in the time domain or spectrally."""
    from susp_ros.core.evaluate import EpisodeConfig
    from susp_ros.core.params import Vehicle
    from susp_ros.core.road import ISO8608Road
    from susp_ros.optim.spectral import SpectralEvaluator
    from susp_ros.optim.work_items import evaluate_designs, evaluate_rows

    x = _designs(n)
    chunks = [x[i:i + ITEM] for i in range(0, n, ITEM)]
    if kind == "time":
        return evaluate_designs, [(c, None, None, 128) for c in chunks], EpisodeConfig()
    v = Vehicle()
    return evaluate_rows, chunks, SpectralEvaluator("passive", ISO8608Road("C", 20.0, a=v.a, b=v.b), v)


def run_one(kind: str, n: int, spec: str | None) -> dict[str, Any]:
    """One set-up: start the engine, evaluate, stop; walls and the results' objectives."""
    from susp_ros.optim.engine import engine_from_spec, map_ordered

    fn, items, shared = _work(kind, n)
    t0 = time.perf_counter()
    engine = engine_from_spec(spec)
    try:
        map_ordered(engine, fn, [items[0]] * max(1, engine.workers), shared)  # warm: imports, compiled kernels
        t1 = time.perf_counter()
        parts = map_ordered(engine, fn, items, shared)
        t2 = time.perf_counter()
        name = engine.name
    finally:
        engine.close()
    obj = [float(r["objective"]) for p in parts for r in p]
    return {"name": name, "startup": t1 - t0, "wall": t2 - t1, "episodes": len(obj), "objectives": obj}


def _row(label: str, kind: str, n: int, spec: str | None) -> dict[str, Any]:
    c0 = _cpu()
    r = run_one(kind, n, spec)
    r["cpu"] = _cpu() - c0
    r["label"] = label
    return r


def _netns_row(kind: str, n: int, tmp: Path) -> dict[str, Any]:
    """The client in one namespace, ``dask scheduler`` and one ``dask worker`` in the other."""
    from susp_ros.netns import in_netns, two_hosts

    dask = str(Path(sys.executable).parent / "dask")
    c0 = _cpu()
    with two_hosts() as (a, b):
        ip = subprocess.run(["ip", "-n", b, "-4", "-o", "addr", "show", "dev", "vb"], capture_output=True, text=True,
                            check=True).stdout.split(" inet ")[1].split("/")[0]
        sf = tmp / f"sched_{kind}.json"
        procs = [subprocess.Popen(in_netns(b, [dask, "scheduler", "--host", ip, "--port", "0", "--no-dashboard",
                                               "--scheduler-file", str(sf)]), stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)]
        try:
            t_end = time.monotonic() + 60
            while not (sf.exists() and sf.stat().st_size) and time.monotonic() < t_end:
                time.sleep(0.05)
            address = json.loads(sf.read_text())["address"]
            procs.append(subprocess.Popen(in_netns(b, [dask, "worker", address, "--nthreads", "1", "--host", ip,
                                                       "--no-dashboard"]), stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, start_new_session=True))
            p = subprocess.run(in_netns(a, [sys.executable, __file__, "--child", kind, "--samples", str(n),
                                            "--engine", address]), capture_output=True, text=True, timeout=3600)
            if p.returncode != 0:
                raise RuntimeError(p.stderr[-2000:])
            r = json.loads(p.stdout)
        finally:
            for q in procs:
                os.killpg(q.pid, 15)
                q.wait(30)
    r["cpu"] = _cpu() - c0
    r["label"] = "Dask worker in a second namespace"
    return r


def _dds_row(n: int, tmp: Path) -> dict[str, Any]:
    """``susp optimize --evaluators 2``: GA, population 100, ``n`` episodes through the DDS evaluator path."""
    from susp_ros.commands.optimize_cmd import optimize

    c0 = _cpu()
    t0 = time.perf_counter()
    s = optimize("ga", "passive", 0, n, pop_size=100, evaluators=2, log=str(tmp / "dds.jsonl"))
    total = time.perf_counter() - t0
    return {"label": "DDS evaluator path (2 evaluator nodes)", "name": "susp optimize --evaluators 2",
            "startup": total - s["wall_time_s"], "wall": s["wall_time_s"], "episodes": s["n_evals"],
            "objectives": None, "cpu": _cpu() - c0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=10000, help="designs of the sweep (default 10 000)")
    ap.add_argument("--time-samples", type=int, default=None, help="designs of the time-domain sweep "
                    "(default --samples)")
    ap.add_argument("--no-netns", action="store_true", help="skip the second-namespace row")
    ap.add_argument("--no-dds", action="store_true", help="skip the DDS evaluator row")
    ap.add_argument("--child", choices=("time", "spectral"), help=argparse.SUPPRESS)
    ap.add_argument("--engine", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(run_one(a.child, a.samples, a.engine)))
        return
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    print("| evaluation | set-up | episodes | wall (s) | episodes/s | start-up (s) | CPU s per episode (incl. "
          "start-up) | same results |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        for kind in ("time", "spectral"):
            n = a.time_samples or a.samples if kind == "time" else a.samples
            rows = [_row("in-process", kind, n, None), _row("--dask local:1", kind, n, "local:1"),
                    _row("--dask local:2", kind, n, "local:2")]
            if not a.no_netns:
                try:
                    rows.append(_netns_row(kind, n, tmp))
                except Exception as exc:  # noqa: BLE001 - not root: report and go on
                    print(f"| {kind} | second namespace: not run ({exc}) |||||||")
            if kind == "time" and not a.no_dds:
                rows.append(_dds_row(n, tmp))
            ref = rows[0]["objectives"]
            for r in rows:
                same = "n/a (GA designs)" if r["objectives"] is None else ("yes" if r["objectives"] == ref else "NO")
                print(f"| {kind} | {r['label']} | {r['episodes']} | {r['wall']:.2f} | {r['episodes'] / r['wall']:.0f} "
                      f"| {r['startup']:.2f} | {r['cpu'] / r['episodes']:.5f} | {same} |", flush=True)


if __name__ == "__main__":
    main()
