#!/usr/bin/env python3
"""Benchmark of the spectral evaluator (frequency domain) beside the time-domain batch evaluator.

Designs per second for the ride-comfort metrics on one ISO 8608 random road
(default class C at 20 m/s): the spectral evaluator
(:func:`susp_ros.core.spectral_comfort.spectral_metrics`: FRFs in modal form,
Wk-weighted quadrature, every RMS metric and the random-road constraints) and,
side by side in the same run on the same road, the time-domain batch evaluator
(:func:`susp_ros.core.evaluate.evaluate`, 10 s episodes at 1 kHz, one road
realisation).  Wall-clock and CPU time are both printed, with the load
average, because the machine is shared.  Not a test.

Usage::

    python bench/bench_frequency.py              # populations 100, 1000, 4000
    python bench/bench_frequency.py --quick      # population 500
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--sizes", default=None, help="comma-separated populations (default 100,1000,4000)")
    p.add_argument("--road-class", default="C")
    p.add_argument("--speed", type=float, default=20.0)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args(argv)

    from susp_ros.core import lqr
    from susp_ros.core import spectral_comfort as sc
    from susp_ros.core.evaluate import EpisodeConfig, evaluate
    from susp_ros.core.model import build_model
    from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES, Vehicle
    from susp_ros.core.road import ISO8608Road

    sizes = [int(s) for s in (a.sizes or ("500" if a.quick else "100,1000,4000")).split(",")]
    v = Vehicle()
    road = ISO8608Road(a.road_class, a.speed, a=v.a, b=v.b, seed=0)
    rng = np.random.default_rng(0)
    lo = np.array([DESIGN_BOUNDS[n][0] for n in DESIGN_NAMES])
    hi = np.array([DESIGN_BOUNDS[n][1] for n in DESIGN_NAMES])
    sc.spectral_metrics(build_model(v, lo[None]), road)  # compile / load the kernel
    evaluate(lo[None], EpisodeConfig(road=road, duration=1.0))

    def timed(fn, n):
        best = (np.inf, np.inf)
        for _ in range(a.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
        return n / best[0], n / best[1]

    print(f"road: ISO 8608 class {a.road_class} at {a.speed:g} m/s; CPUs usable: {len(os.sched_getaffinity(0))}; "
          f"load average {os.getloadavg()[0]:.1f}\n")
    print("| evaluator | mode | P | designs/s (wall) | designs per CPU-second |")
    print("|---|---|---|---|---|")
    for P in sizes:
        X = lo + rng.random((P, 6)) * (hi - lo)
        m = build_model(v, X)
        for th in (1, 2):
            w, c = timed(lambda X=X, th=th: sc.spectral_metrics(build_model(v, X), road, threads=th), P)
            print(f"| spectral, {th} thread{'s' if th > 1 else ''} | passive | {P} | {w:.0f} | {c:.0f} |", flush=True)
        K = lqr.lqr_gains(m.A, m.G, lqr.log_weights())[0]
        w, c = timed(lambda X=X, K=K: sc.spectral_metrics(build_model(v, X), road, K, threads=2), P)
        print(f"| spectral, 2 threads | active, given gains K | {P} | {w:.0f} | {c:.0f} |", flush=True)
    P = min(200, max(sizes))
    X = lo + rng.random((P, 6)) * (hi - lo)
    m = build_model(v, X)
    w, c = timed(lambda: (lambda mm: sc.spectral_metrics(mm, road, lqr.lqr_gains(mm.A, mm.G, lqr.log_weights())[0]))(
        build_model(v, X)), P)
    print(f"| spectral + LQR design per candidate | active | {P} | {w:.0f} | {c:.0f} |", flush=True)
    for mode, n in (("passive", P), ("active", min(P, 50))):
        cfg = EpisodeConfig(road=road, duration=10.0, mode=mode)
        w, c = timed(lambda n=n, cfg=cfg: evaluate(X[:n], cfg), n)
        print(f"| time domain, 10 s episode at 1 kHz | {mode} | {n} | {w:.0f} | {c:.0f} |", flush=True)
    # what one 10 s time-domain episode is worth: spread of seat_wrms^2 over road realisations
    d = X[:1]
    spec = sc.spectral_metrics(build_model(v, d), road).metrics["seat_wrms"][0] ** 2
    ms = [evaluate(d, EpisodeConfig(road=ISO8608Road(a.road_class, a.speed, a=v.a, b=v.b, seed=s, n_components=300),
                                    duration=10.0)).metrics["seat_wrms"][0] ** 2 for s in range(12)]
    print(f"\nOne design, 12 road realisations: 10 s time-domain seat_wrms^2 = {np.mean(ms):.4g} +- "
          f"{np.std(ms, ddof=1):.2g} (1 sigma per episode, {np.std(ms, ddof=1) / spec:.0%} of the spectral "
          f"{spec:.4g}, which is exact to 1e-4 and includes no start-up transient)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
