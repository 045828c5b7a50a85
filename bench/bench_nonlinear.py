#!/usr/bin/env python3
"""Benchmark of the nonlinear car's compiled stepper against a solve_ivp-with-events baseline.

Episodes per second for 10 s episodes at 1 kHz with every element on (tyre lift-off, bump and
rebound stops on both axles, an asymmetric damper curve and a progressive spring curve on both
axles, a 10 Hz actuator with a rate limit and a force limit, the skyhook law at the plant rate) on
an ISO 8608 class-D road at 20 m/s, for populations of random designs in the Table 2 box: the
stepper alone (``nonlinear_response``) and with every metric (``nonlinear_metrics``, the
:class:`~susp_ros.core.metrics.EpisodeAccumulator`).  Beside it in the same run, the baseline: the
independent integration of ``tests/core/nl_oracle.py`` (``solve_ivp`` DOP853, rtol 1e-10,
atol 1e-12, an event at every switch, one plant step at a time), over ``--baseline-s`` seconds of
one design, scaled to a 10 s episode.

Not a test: it prints a markdown table with the machine's load.  Usage::

    python bench/bench_nonlinear.py                 # populations 1, 20, 100, 400
    python bench/bench_nonlinear.py --sizes 100 --baseline-s 0.5
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "core"))

import numpy as np

from susp_ros.core.control import make_law
from susp_ros.core.model import build_model
from susp_ros.core.nonlinear import CarOptions, Curve, NonlinearCar, nonlinear_metrics, nonlinear_response
from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES, Design, Vehicle
from susp_ros.core.road import ISO8608Road, sample_road

DAMPER = Curve((-1.0, -0.2, 0.0, 0.3, 1.0), (-0.5, -0.15, 0.0, 0.4, 1.2), source="asymmetric damper")
SPRING = Curve((-0.1, -0.02, 0.0, 0.05), (-0.16, -0.022, 0.0, 0.05), source="progressive spring")
OPTIONS = CarOptions(
    tyre_liftoff=True, damper_curve_front=DAMPER, damper_curve_rear=DAMPER, spring_curve_front=SPRING,
    spring_curve_rear=SPRING, actuator_bandwidth_hz=10.0, actuator_rate_limit=5e4,
    **{f"{end}_stop_{w}_{ax}": val for ax in ("front", "rear")
       for end, w, val in (("bump", "clearance", 0.03), ("bump", "k", 3e4), ("bump", "k3", 2e8),
                           ("rebound", "clearance", 0.03), ("rebound", "k", 5e4), ("rebound", "k3", 1e8))})
LIMIT = 2000.0


def designs(P: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.array([DESIGN_BOUNDS[n][0] for n in DESIGN_NAMES])
    hi = np.array([DESIGN_BOUNDS[n][1] for n in DESIGN_NAMES])
    return lo + (hi - lo) * rng.random((P, len(DESIGN_NAMES)))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="1,20,100,400")
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--baseline-s", type=float, default=1.0, help="seconds of episode the baseline integrates")
    p.add_argument("--repeats", type=int, default=2)
    a = p.parse_args(argv)
    v = Vehicle()
    fs = 1000.0
    _, q, _ = sample_road(ISO8608Road(road_class="D", speed=20.0), a.duration, fs)
    dt = 1.0 / fs
    x = designs(max(int(s) for s in a.sizes.split(",")), 0)
    # compile (cached on disk after the first run) outside the timings
    m1 = build_model(v, x[:1])
    nonlinear_metrics(NonlinearCar(m1, OPTIONS, dt), q[:50], make_law("skyhook", v, 1), limit=LIMIT)
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} CPUs, load average "
          f"{' '.join(f'{z:.2f}' for z in os.getloadavg())} (shared machine)")
    print(f"episode {a.duration:g} s at {fs:g} Hz, ISO 8608 class D at 20 m/s, every element on, skyhook, "
          f"limit {LIMIT:g} N\n")
    print("| designs | stepper episodes/s (wall) | per CPU-second | with metrics episodes/s (wall) | per CPU-second "
          "| wheels that left the road |")
    print("|---:|---:|---:|---:|---:|---:|")
    best_full = best_cpu = 0.0
    for s in (int(z) for z in a.sizes.split(",")):
        m = build_model(v, x[:s])
        law = make_law("skyhook", v, s)
        ts, tf, cs, cf = [], [], [], []
        for _ in range(a.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            car = NonlinearCar(m, OPTIONS, dt)
            nonlinear_response(car, q, lambda *b: None, law, limit=LIMIT, parallel=s > 1)
            ts.append(time.perf_counter() - t0)
            cs.append(time.process_time() - c0)
            t0, c0 = time.perf_counter(), time.process_time()
            car = NonlinearCar(m, OPTIONS, dt)
            acc, contact = nonlinear_metrics(car, q, law, limit=LIMIT, parallel=s > 1)
            acc.result(m)
            tf.append(time.perf_counter() - t0)
            cf.append(time.process_time() - c0)
        best_full = max(best_full, s / min(tf))
        best_cpu = max(best_cpu, s / min(cf))
        print(f"| {s} | {s / min(ts):.1f} | {s / min(cs):.1f} | {s / min(tf):.1f} | {s / min(cf):.1f} "
              f"| {np.mean(contact.liftoffs > 0):.2f} |")
    print("\n(CPU-seconds of this process, every thread: two idle cores give at most twice the per-CPU-second rate)")
    import nl_oracle

    nb = int(round(a.baseline_s * fs))
    d = Design(*x[0])
    law1 = make_law("skyhook", v, 1)
    t0 = time.process_time()
    _, _, _, _, events = nl_oracle.simulate(nl_oracle.Car.of(v, d, OPTIONS), q[:nb + 1], dt, K=law1.K[0],
                                            limit=LIMIT)
    tb = (time.process_time() - t0) * a.duration / a.baseline_s  # one thread: CPU time
    print(f"\nbaseline (solve_ivp DOP853 with events, {len(events)} switches in {a.baseline_s:g} s): "
          f"{1.0 / tb:.4f} episodes per CPU-second ({tb:.0f} CPU-s per {a.duration:g} s episode, scaled from "
          f"{a.baseline_s:g} s); compiled stepper with metrics per CPU-second / baseline = {best_cpu * tb:.0f}x")


if __name__ == "__main__":
    main()
