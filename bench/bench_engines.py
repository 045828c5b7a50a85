"""Study engines side by side: episodes per second and CPU per episode of a design sweep.

    python bench/bench_engines.py [--samples 10000] [--time-samples N] [--no-netns] [--no-dds]

``susp sweep``'s code (``studies.evaluate.CarModel`` and ``run_samples``, work items of 100 samples,
the model shared) over a scrambled Sobol sample of the six design variables in the Table 2 box
(seed 0), on the paper's GA passive car, evaluated

* in the time domain (the paper's road and 10 s episode at 1 kHz) and
* spectrally (ISO 8608 class C at 20 m/s),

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


def _study(kind: str, n: int) -> tuple[Any, np.ndarray]:
    """``susp sweep``'s car model (time domain or spectral) and ``n`` scrambled Sobol samples of the six
    design variables in the Table 2 box."""
    from scipy.stats import qmc

    from susp_ros.cli import build_parser
    from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES, PAPER_DESIGNS
    from susp_ros.studies.evaluate import CarModel
    from susp_ros.studies.space import base_flat_from_args, space_from

    space = space_from([f"design.{k}={DESIGN_BOUNDS[k][0]}:{DESIGN_BOUNDS[k][1]}" for k in DESIGN_NAMES])
    base = base_flat_from_args(build_parser().parse_args(["eval", "--method", kind]))
    with warnings.catch_warnings():  # n need not be a power of 2 here: a sample, not an integration rule
        warnings.simplefilter("ignore", UserWarning)
        U = qmc.Sobol(6, scramble=True, seed=0).random(n)
    return CarModel(space, base, PAPER_DESIGNS["paper-ga-passive"], kind), space.transform(U)


def run_one(kind: str, n: int, spec: str | None) -> dict[str, Any]:
    """One set-up: start the engine, warm it, run the sweep's samples through it, stop; walls and objectives."""
    from susp_ros.optim.engine import engine_from_spec
    from susp_ros.studies.evaluate import run_samples

    model, X = _study(kind, n)
    t0 = time.perf_counter()
    engine = engine_from_spec(spec)
    try:
        run_samples(model, X[:ITEM * engine.workers], engine=engine, batch=ITEM)  # warm: imports, kernels
        t1 = time.perf_counter()
        Y, _ = run_samples(model, X, engine=engine, batch=ITEM)
        t2 = time.perf_counter()
        name = engine.name
    finally:
        engine.close()
    obj = [float(v) for v in Y[:, list(model.outputs).index("objective")]]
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
                same = "n/a (GA designs)" if r["objectives"] is None else (
                    "yes" if np.array_equal(r["objectives"], ref, equal_nan=True) else "NO")
                print(f"| {kind} | {r['label']} | {r['episodes']} | {r['wall']:.2f} | {r['episodes'] / r['wall']:.0f} "
                      f"| {r['startup']:.2f} | {r['cpu'] / r['episodes']:.5f} | {same} |", flush=True)


if __name__ == "__main__":
    main()
