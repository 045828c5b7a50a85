#!/usr/bin/env python3
"""Benchmark of the nonlinear car's compiled stepper against a solve_ivp-with-events baseline and the linear fast path.

Episodes per second for 10 s episodes at 1 kHz with every element on (tyre lift-off, bump and
rebound stops on both axles, an asymmetric damper curve and a progressive spring curve on both
axles, a 10 Hz actuator with a rate limit and a force limit, the skyhook law at the plant rate) on
an ISO 8608 class-D road at 20 m/s, for populations of random designs in the Table 2 box, each
both in wall time on every core (numba's threads over the designs) and per CPU-second (every
thread's CPU time: on a shared machine the wall time also counts the other processes): the stepper
alone (``nonlinear_response``), with every metric (``nonlinear_metrics``: the compiled accumulator),
and, beside them, the linear fast path on the same designs and road (the same skyhook gain on the
linear car, no limit: the fused modal kernel of ``evaluate_plan``, plan and discretisation included
as the nonlinear car's are).  In the same run, the baseline: the independent integration of
``tests/core/nl_oracle.py`` (``solve_ivp`` DOP853, rtol 1e-10, atol 1e-12, an event at every switch,
one plant step at a time), over ``--baseline-s`` seconds of one design, scaled to a 10 s episode
(one thread: its CPU time is its wall time on an idle core); the ratios compare the compiled
stepper with metrics against it.

Not a test: it prints a markdown table with the machine's load.  Usage::

    python bench/bench_nonlinear.py                 # populations 1, 20, 100, 400
    python bench/bench_nonlinear.py --sizes 100 --baseline-s 0.5
"""
from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "core"))

import numba
import numpy as np

from susp_ros.core.control import make_law
from susp_ros.core.evaluate import evaluate_plan
from susp_ros.core.model import build_model
from susp_ros.core.nonlinear import CarOptions, Curve, NonlinearCar, nonlinear_metrics, nonlinear_response
from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES, Design, Vehicle
from susp_ros.core.plan import EpisodePlan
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


def _timed(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Best wall time and best CPU time (s, every thread of the process) of ``repeats`` calls."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu)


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
    sizes = [int(z) for z in a.sizes.split(",")]
    x = designs(max(sizes), 0)
    # compile (cached on disk after the first run) outside the timings, both variants
    m1 = build_model(v, x[:1])
    for par in (False, True):
        # a last block shorter than the others (another array layout, another compilation) as in the timings
        nonlinear_metrics(NonlinearCar(m1, OPTIONS, dt), q[:1500], make_law("skyhook", v, 1), limit=LIMIT, parallel=par)
        evaluate_plan(_linear_plan(v, x[:2], a.duration), q[:1500], parallel=par)
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} CPUs, numba threads {numba.config.NUMBA_NUM_THREADS}, "
          f"load average {' '.join(f'{z:.2f}' for z in os.getloadavg())} (shared machine)")
    print(f"episode {a.duration:g} s at {fs:g} Hz, ISO 8608 class D at 20 m/s, every element on, skyhook, "
          f"limit {LIMIT:g} N; episodes/s in wall time on every core and per CPU-second\n")
    print("| designs | stepper, wall | stepper, per CPU-s | with metrics, wall | with metrics, per CPU-s "
          "| linear fast path, wall | linear, per CPU-s | wheels that left the road |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    best = {"wall": 0.0, "cpu": 0.0}
    for s in sizes:
        m = build_model(v, x[:s])
        law = make_law("skyhook", v, s)
        par = s > 1
        ts, cs = _timed(functools.partial(_stepper, m, q, law, par), a.repeats)
        out: list[Any] = []
        tf, cf = _timed(functools.partial(_with_metrics, m, q, law, par, out), a.repeats)
        contact = out[0]
        tl, cl = _timed(functools.partial(_linear, v, x[:s], q, a.duration, par), a.repeats)
        best["wall"] = max(best["wall"], s / tf)
        best["cpu"] = max(best["cpu"], s / cf)
        print(f"| {s} | {s / ts:.1f} | {s / cs:.1f} | {s / tf:.1f} | {s / cf:.1f} | {s / tl:.1f} | {s / cl:.1f} "
              f"| {np.mean(contact.liftoffs > 0):.2f} |")
    print(f"\nload average after: {' '.join(f'{z:.2f}' for z in os.getloadavg())}")
    import nl_oracle

    nb = int(round(a.baseline_s * fs))
    d = Design(*x[0])
    law1 = make_law("skyhook", v, 1)
    t0, c0 = time.perf_counter(), time.process_time()
    _, _, _, _, events = nl_oracle.simulate(nl_oracle.Car.of(v, d, OPTIONS), q[:nb + 1], dt, K=law1.K[0],
                                            limit=LIMIT)
    scale = a.duration / a.baseline_s
    tbw, tbc = (time.perf_counter() - t0) * scale, (time.process_time() - c0) * scale
    print(f"\nbaseline (solve_ivp DOP853 with events, {len(events)} switches in {a.baseline_s:g} s, one thread): "
          f"{1.0 / tbw:.4f} episodes/s wall, {1.0 / tbc:.4f} per CPU-second ({tbc:.0f} CPU-s per {a.duration:g} s "
          f"episode, scaled from {a.baseline_s:g} s)")
    print(f"compiled stepper with metrics / baseline: {best['wall'] * tbw:.0f}x in wall time (every core against "
          f"one), {best['cpu'] * tbc:.0f}x per CPU-second")


def _stepper(m: Any, q: np.ndarray, law: Any, par: bool) -> None:
    nonlinear_response(NonlinearCar(m, OPTIONS, 1e-3), q, lambda *b: None, law, limit=LIMIT, parallel=par)


def _with_metrics(m: Any, q: np.ndarray, law: Any, par: bool, out: list[Any]) -> None:
    acc, contact = nonlinear_metrics(NonlinearCar(m, OPTIONS, 1e-3), q, law, limit=LIMIT, parallel=par)
    acc.result(m)
    out[:] = [contact]


def _linear(v: Vehicle, x: np.ndarray, q: np.ndarray, duration: float, par: bool) -> None:
    evaluate_plan(_linear_plan(v, x, duration), q, parallel=par)


def _linear_plan(v: Vehicle, x: np.ndarray, duration: float) -> EpisodePlan:
    """The linear car with the same skyhook gain at the plant rate and no limit: the evaluator's fused kernel."""
    return EpisodePlan.build(v, x, mode="active", law="skyhook", fs=1000.0, duration=duration)


if __name__ == "__main__":
    main()
