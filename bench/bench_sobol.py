#!/usr/bin/env python3
"""Benchmark of a Sobol analysis of the six design variables (``susp sweep``'s machinery), spectral, beside a
simple baseline.

The study: the six Table 2 variables uniform on their bounds, 1024 base samples (Saltelli's scheme, first
and total order: 1024 x 8 = 8192 episodes), ``--method spectral`` on ISO 8608 class C at 20 m/s, the paper's
passive car, every output (seat a_w, travel, tyre load, objective, g1..g17) analysed (SALib, 100 bootstrap
resamples), in this process (:class:`~susp_ros.optim.engine.LocalEngine`).  Timed end to end: sampling,
evaluation (work items of ``--batch`` samples, vectorised over designs), analysis.  The baseline, in the
same run: one ``evaluate`` call per sample in a loop (``EpisodePlan.from_config`` and ``spectral_metrics``
for one design), over the first ``--baseline-samples`` samples (its episodes per second extrapolated to the
8192).  Wall-clock and CPU time with the load average, because the machine is shared.  Not a test.

Usage::

    python bench/bench_sobol.py                 # N = 1024, baseline on 512 samples
    python bench/bench_sobol.py --n 256 --baseline-samples 128
    python bench/bench_sobol.py --method time --n 64 --baseline-samples 64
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
    p.add_argument("--n", type=int, default=1024, help="base samples (power of 2); default 1024")
    p.add_argument("--batch", type=int, default=1024, help="samples per work item; default 1024")
    p.add_argument("--baseline-samples", type=int, default=512, help="samples of the per-sample loop; default 512")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--method", choices=("spectral", "time"), default="spectral",
                   help="spectral (default) or time (10 s episodes at 1 kHz on the paper's road; try --n 64)")
    a = p.parse_args(argv)

    from susp_ros.cli import build_parser
    from susp_ros.core.evaluate import evaluate
    from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES, PAPER_DESIGNS
    from susp_ros.core.plan import EpisodePlan
    from susp_ros.core.spectral_comfort import spectral_metrics
    from susp_ros.studies.evaluate import CarModel, run_samples
    from susp_ros.studies.sensitivity import sobol_design, sobol_indices
    from susp_ros.studies.space import apply, base_flat_from_args, space_from

    space = space_from([f"design.{n}={DESIGN_BOUNDS[n][0]}:{DESIGN_BOUNDS[n][1]}" for n in DESIGN_NAMES])
    base = base_flat_from_args(build_parser().parse_args(["eval", "--method", a.method]))
    design = PAPER_DESIGNS["paper-ga-passive"]
    model = CarModel(space, base, design, a.method)
    run_samples(model, sobol_design(space, 2, 0).X)  # load the compiled kernels

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    t0, c0 = time.perf_counter(), time.process_time()
    d = sobol_design(space, a.n, a.seed)
    t1 = time.perf_counter()
    Y, errors = run_samples(model, d.X, batch=a.batch)
    t2 = time.perf_counter()
    r = sobol_indices(space, Y, model.outputs, seed=a.seed)
    t3, c3 = time.perf_counter(), time.process_time()
    n_ep = d.X.shape[0]
    print(f"Sobol, 6 design variables, N = {a.n} ({n_ep} episodes, {a.method}), in-process: {t3 - t0:.2f} s wall "
          f"({c3 - c0:.2f} s CPU): sampling {t1 - t0:.2f} s, evaluation {t2 - t1:.2f} s "
          f"({n_ep / (t2 - t1):.0f} episodes/s), analysis of {len(model.outputs)} outputs {t3 - t2:.2f} s; "
          f"{sum(e is not None for e in errors)} failed")
    st = r["seat_wrms"]
    print("  seat_wrms ST: " + ", ".join(f"{n} {v:.3f}+-{c:.3f}" for n, v, c in zip(DESIGN_NAMES, st["ST"],
                                                                                     st["ST_conf"], strict=True)))

    k = min(a.baseline_samples, n_ep)
    t0, c0 = time.perf_counter(), time.process_time()
    yb = []
    for x in d.X[:k]:
        dd, cfg = apply(base, design, space.values(x))
        if a.method == "spectral":
            res = spectral_metrics(EpisodePlan.from_config(cfg, [dd]), cfg.road)
        else:
            res = evaluate([dd], cfg)
        yb.append(res.metrics["seat_wrms"][0])
    t1, c1 = time.perf_counter(), time.process_time()
    rate = k / (t1 - t0)
    print(f"baseline, one evaluate call per sample in a loop: {k} samples in {t1 - t0:.2f} s wall ({c1 - c0:.2f} s "
          f"CPU), {rate:.0f} episodes/s: {n_ep / rate:.0f} s for the {n_ep} episodes (extrapolated)")
    dev = float(np.max(np.abs(np.array(yb) - Y[:k, 0])))
    print(f"  the same seat_wrms as the sweep's to {dev:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
