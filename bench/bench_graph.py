"""Real-time factor of a 10 s episode through the separate node processes (lockstep), and start-up.

    python bench/bench_graph.py [--duration 10] [--repeat 2] [--startup 3] [--startup-only] [--composed] [--view]

Starts road_profile, plant, controller and iso_metrics as processes over DDS
(localhost, own domain id), runs passive and active episodes with the
controller at 1 kHz and at 100 Hz, and prints simulated / wall time.
Baseline side by side: the same episode with the core's stepper in one
process (no ROS).  ``--view``: the same processes with the car_view node (markers at 50 Hz of sim
time) beside them, which is not part of the lockstep: what it costs the episode on a loaded machine.

Start-up (``--startup N``, N runs): wall time from ``Graph()`` (processes not yet
started) to the graph being up (``Graph.start`` returned), to the first
episode's first feedback (the plant has reset every node and stepped), and to
the result of a 0.1 s passive episode of paper-ga-passive; then the whole
``susp sim --design paper-ga-passive --duration 0.1`` command as a user runs it,
and each graph node's module import time (``python -X importtime``).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from susp_ros.core.evaluate import EpisodeConfig, evaluate
from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.graph import GRAPH_NODES, Graph, design_params_file


def startup_once(tmp: Path) -> dict[str, float]:
    """One start-up: seconds from Graph() to up / first feedback / result of a 0.1 s passive episode."""
    d = PAPER_DESIGNS["paper-ga-passive"]
    dfile = design_params_file(d, "passive", tmp / "design.yaml")
    first: list[float] = []
    t0 = time.perf_counter()
    with Graph(params_files=[dfile]) as g:
        up = time.perf_counter() - t0
        r = g.run_episode(1, 0.1, feedback=lambda _fb: first or first.append(time.perf_counter() - t0))
        done = time.perf_counter() - t0
    assert r["error"] is None, r["error"]
    return {"up": up, "first_feedback": first[0] if first else float("nan"), "result": done}


def import_seconds(module: str) -> float:
    """Cumulative import time of ``module`` in a fresh interpreter (``-X importtime``), in s."""
    p = subprocess.run([sys.executable, "-X", "importtime", "-c", f"import {module}"], capture_output=True,
                       text=True, check=True)
    last = [ln for ln in p.stderr.splitlines() if ln.rstrip().endswith(f"| {module}")][-1]
    return int(last.split("|")[1]) / 1e6


def startup(n: int) -> None:
    rows = []
    for _ in range(n):
        with tempfile.TemporaryDirectory() as tmp:
            rows.append(startup_once(Path(tmp)))
        t0 = time.perf_counter()
        subprocess.run([os.path.join(sys.prefix, "bin", "susp"), "sim", "--design", "paper-ga-passive",
                        "--duration", "0.1", "--json"], check=True, capture_output=True)
        rows[-1]["susp_sim"] = time.perf_counter() - t0
    print(f"start-up ({n} runs, median [min-max] s; load average {os.getloadavg()[0]:.1f}):")
    print("| Graph() -> up | -> first episode's first feedback | -> 0.1 s episode result | `susp sim --duration 0.1` |")
    print("|---|---|---|---|")
    cells = []
    for k in ("up", "first_feedback", "result", "susp_sim"):
        v = [r[k] for r in rows]
        cells.append(f"{statistics.median(v):.2f} [{min(v):.2f}-{max(v):.2f}]")
    print("| " + " | ".join(cells) + " |")
    imports = {n: import_seconds(f"susp_ros.nodes.{n}") for n in GRAPH_NODES}
    print("import time of each node module (s): " + ", ".join(f"{k} {v:.2f}" for k, v in imports.items()))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--startup", type=int, default=3, help="start-up runs (0: none)")
    ap.add_argument("--startup-only", action="store_true", help="measure start-up only")
    ap.add_argument("--composed", action="store_true",
                    help="also the four nodes composed in one process (graph_container), side by side")
    ap.add_argument("--view", action="store_true", help="also the processes with car_view running, side by side")
    a = ap.parse_args()
    if a.startup:
        startup(a.startup)
    if a.startup_only:
        return
    d = PAPER_DESIGNS["paper-ga-active"]
    cases = (("passive", 1000.0), ("active", 1000.0), ("active", 100.0))
    walls: dict[tuple[str, str, float], float] = {}
    layouts = ["processes"] + (["composed"] if a.composed else []) + (["view"] if a.view else [])
    # the layouts alternate, round by round, so that a change in the machine's load hits all alike
    for _round in range(a.repeat):
        for layout in layouts:
            with Graph(composed=layout == "composed", view=layout == "view") as g:
                for eid, (mode, rate) in enumerate(cases, start=1):
                    g.set_design(d, mode)
                    g.set_parameters("controller", {"rate": rate})
                    t0 = time.perf_counter()
                    r = g.run_episode(eid, a.duration)
                    w = time.perf_counter() - t0
                    assert r["error"] is None, r["error"]
                    key = (layout, mode, rate)
                    walls[key] = min(walls.get(key, float("inf")), w)
    print(f"best of {a.repeat} (load average {os.getloadavg()[0]:.1f})")
    print("| mode | controller (Hz) | processes: wall (s) / RTF | composed: wall (s) / RTF "
          "| processes + car_view: wall (s) / RTF | in-process stepper RTF |")
    print("|---|---|---|---|---|---|")
    for mode, rate in cases:
        t0 = time.perf_counter()
        evaluate([d], EpisodeConfig(mode=mode, duration=a.duration, controller_rate=rate), method="stepper")
        base = time.perf_counter() - t0
        sep = walls[("processes", mode, rate)]
        cells = []
        for layout in ("composed", "view"):
            w = walls.get((layout, mode, rate))
            cells.append(f"{w:.2f} / {a.duration / w:.2f}x" if w else "-")
        print(f"| {mode} | {rate:g} | {sep:.2f} / {a.duration / sep:.2f}x | {cells[0]} | {cells[1]} "
              f"| {a.duration / base:.0f}x |")


if __name__ == "__main__":
    main()
