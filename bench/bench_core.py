#!/usr/bin/env python3
"""Benchmark of the core's batch evaluator against a plain ``solve_ivp`` baseline.

Episodes per second for full episodes (default 10 s at 1 kHz, the paper's road,
every metric, g1..g17 and the objective), passive and active (the active path
includes the LQR design of every candidate), for several population sizes of
random designs in the Table 2 box.  Measured side by side in the same run with a
plain per-design baseline: ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6,
atol 1e-9, t_eval at the plant rate) on the continuous model with the
continuous road evaluated inside the ODE (active: the same LQR gain designed per
design, F = -K x inside the ODE), followed by the same metric computation
(:class:`~susp_ros.core.metrics.EpisodeAccumulator`).

Not a test: it prints a markdown table (and, with ``--breakdown``, where the
evaluator's time goes).  Usage::

    python bench/bench_core.py            # populations 1, 16, 50, 500
    python bench/bench_core.py --quick    # populations 1, 20; one baseline design
    python bench/bench_core.py --sizes 1,100 --baseline 2 --breakdown
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="populations 1 and 20, one baseline design per mode")
    p.add_argument("--sizes", default=None, help="comma-separated population sizes (default 1,16,50,500)")
    p.add_argument("--method", default="auto", help="evaluate(method=...): auto (the fused numba kernel), "
                   "modal-numpy (the numpy reference path) or stepper")
    p.add_argument("--serial", action="store_true", help="run the fused kernel on one thread (parallel=False)")
    p.add_argument("--modes", default="passive,active", help="comma-separated modes (default passive,active)")
    p.add_argument("--baseline", type=int, default=None, help="designs run through the baseline per mode "
                   "(default 3, --quick 1)")
    p.add_argument("--duration", type=float, default=10.0, help="episode length (s), default 10")
    p.add_argument("--fs", type=float, default=1000.0, help="plant rate (Hz), default 1000")
    p.add_argument("--repeats", type=int, default=None, help="timed repeats per size, best kept "
                   "(default 3 for populations <= 50, else 1)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--blas-threads", type=int, default=None,
                   help="set OPENBLAS/OMP/MKL_NUM_THREADS before numpy loads (default: leave the environment)")
    p.add_argument("--breakdown", action="store_true", help="also time the evaluator's stages")
    return p.parse_args(argv)


ARGS = parse_args() if __name__ == "__main__" else None
if ARGS is not None and ARGS.blas_threads is not None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(ARGS.blas_threads)

sys.path.insert(0, str(ROOT))  # the source tree, not an installed copy

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

import susp_ros.core.evaluate as ev  # noqa: E402
from susp_ros.core import lqr as lqr_mod  # noqa: E402
from susp_ros.core.metrics import NEEDED_OUTPUTS, EpisodeAccumulator  # noqa: E402
from susp_ros.core.model import build_model, output_matrices  # noqa: E402
from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES  # noqa: E402
from susp_ros.core.road import sample_road  # noqa: E402

LO = np.array([DESIGN_BOUNDS[n][0] for n in DESIGN_NAMES])
HI = np.array([DESIGN_BOUNDS[n][1] for n in DESIGN_NAMES])


def random_designs(n: int, seed: int) -> np.ndarray:
    """``n`` designs uniformly distributed in the Table 2 box."""
    return LO + (HI - LO) * np.random.default_rng(seed).random((n, len(DESIGN_NAMES)))


# ---------------------------------------------------------------------------
# baseline: one solve_ivp per design, then the same metrics
# ---------------------------------------------------------------------------
def baseline_episode(x: np.ndarray, cfg: ev.EpisodeConfig) -> dict:
    """One design the plain way: RK45 on the continuous closed loop, then every metric."""
    model = build_model(cfg.vehicle, x[None])
    A, B, G = model.A[0], model.B, model.G
    K = None
    if cfg.mode == "active":
        K = lqr_mod.lqr_gain(A, G, np.asarray(cfg.lqr_log_weights), cfg.lqr_r)
        Acl = A - G @ K
    else:
        Acl = A
    road = cfg.road
    t, q, _ = sample_road(road, cfg.duration, cfg.fs)

    def rhs(tt: float, xx: np.ndarray) -> np.ndarray:
        return Acl @ xx + B @ road.sample(tt)[0]

    sol = solve_ivp(rhs, (0.0, t[-1]), np.zeros(16), method="RK45", rtol=1e-6, atol=1e-9, t_eval=t)
    if not sol.success:
        raise RuntimeError(f"baseline solve_ivp failed: {sol.message}")
    X = sol.y
    F = np.zeros((4, X.shape[1])) if K is None else -(K @ X)
    Cx, Dq, Df = output_matrices(model)
    rows = list(NEEDED_OUTPUTS)
    Y = Cx[0, rows] @ X + Dq[0, rows] @ q.T + Df[0, rows] @ F
    acc = EpisodeAccumulator(1, cfg.fs)
    acc.update(Y[None])
    res = acc.result(model, cfg.limits)
    return {k: v[0] for k, v in res.items()}


def time_baseline(x: np.ndarray, cfg: ev.EpisodeConfig) -> tuple[float, float, list[dict]]:
    t0, c0 = time.perf_counter(), time.process_time()
    out = [baseline_episode(xi, cfg) for xi in x]
    return time.perf_counter() - t0, time.process_time() - c0, out


# ---------------------------------------------------------------------------
# evaluator, optionally with a breakdown of its stages
# ---------------------------------------------------------------------------
class StageTimer:
    """Wraps the evaluator's building blocks (as looked up by evaluate.py) to time them."""

    STAGES = ("discretize", "lqr", "fused kernel (simulation + outputs + metrics)", "modal simulation + outputs",
              "stepper simulation + outputs",
              "metrics (accumulator)", "rest (model, road, eig, ...)")

    def __init__(self) -> None:
        self.t = dict.fromkeys(self.STAGES, 0.0)
        self._saved: list[tuple[object, str, object]] = []

    def _wrap(self, owner: object, name: str, stage: str) -> None:
        fn = getattr(owner, name)
        timer = self

        def wrapped(*a, **kw):
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                timer.t[stage] += time.perf_counter() - t0

        self._saved.append((owner, name, fn))
        setattr(owner, name, wrapped)

    def __enter__(self) -> StageTimer:
        self._wrap(ev, "discretize", "discretize")
        self._wrap(lqr_mod, "lqr_gains", "lqr")
        self._wrap(ev, "modal_response", "modal simulation + outputs")
        self._wrap(ev, "fused_modal_metrics", "fused kernel (simulation + outputs + metrics)")
        self._wrap(EpisodeAccumulator, "update", "metrics (accumulator)")
        self._wrap(EpisodeAccumulator, "result", "metrics (accumulator)")
        return self

    def __exit__(self, *exc: object) -> None:
        for owner, name, fn in reversed(self._saved):
            setattr(owner, name, fn)

    def report(self, total: float, stepper_total: float = 0.0) -> dict[str, float]:
        t = dict(self.t)
        # the accumulator runs inside modal_response's consume callback
        t["modal simulation + outputs"] = max(0.0, t["modal simulation + outputs"]
                                              - t["metrics (accumulator)"])
        t["stepper simulation + outputs"] = stepper_total
        t["rest (model, road, eig, ...)"] = max(0.0, total - sum(v for k, v in t.items()
                                                              if k != "rest (model, road, eig, ...)"))
        return t


EVAL_KW: dict = {}


def time_evaluator(x: np.ndarray, cfg: ev.EpisodeConfig, repeats: int) -> tuple[float, float, ev.BatchResult]:
    """Best wall time and best CPU time (this process, all threads) of ``repeats`` runs."""
    best, best_cpu = np.inf, np.inf
    res = None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        res = ev.evaluate(x, cfg, **EVAL_KW)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best, best_cpu, res


def machine_line(args: argparse.Namespace) -> str:
    try:
        load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "n/a"
    threads = {v: os.environ.get(v) for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS") if os.environ.get(v)}
    return (f"{os.cpu_count()} CPUs, load average {load}; Python {sys.version.split()[0]}, numpy "
            f"{np.__version__}, scipy {scipy.__version__}; BLAS threads: {threads or 'default'}; "
            f"episode {args.duration:g} s at {args.fs:g} Hz; method {args.method}, "
            f"{'serial' if args.serial else 'parallel'} kernel ({_numba_line()})")


def _numba_line() -> str:
    try:
        import numba
    except ImportError:
        return "numba not installed: numpy path"
    return f"numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads"


def main(args: argparse.Namespace) -> int:
    sizes = [int(s) for s in (args.sizes or ("1,20" if args.quick else "1,16,50,500")).split(",")]
    EVAL_KW.update(method=args.method, parallel=not args.serial)
    modes = args.modes.split(",")
    n_base = args.baseline if args.baseline is not None else (1 if args.quick else 3)
    print(f"# bench_core: {machine_line(args)}\n")
    rows = []
    breakdowns = []
    for mode in modes:
        cfg = ev.EpisodeConfig(mode=mode, duration=args.duration, fs=args.fs)
        ev.evaluate(random_designs(2, args.seed + 99), cfg, **EVAL_KW)  # warm-up: imports, numba cache
        xb = random_designs(max(1, n_base), args.seed + 1)
        t_base, c_base, base = time_baseline(xb, cfg)
        eps_base = len(xb) / t_base
        for P in sizes:
            x = np.vstack([xb, random_designs(max(0, P - len(xb)), args.seed + 2)])[:P]
            reps = args.repeats or (3 if P <= 50 else 1)
            t_eval, c_eval, res = time_evaluator(x, cfg, reps)
            eps = P / t_eval
            k = min(len(xb), P)
            diff = max(abs(res.metrics["seat_wrms"][i] / base[i]["seat_wrms"] - 1) for i in range(k))
            n_fail = int(sum(e is not None for e in res.errors))
            rows.append((mode, P, eps, eps_base, eps / eps_base, P / c_eval, len(xb) / c_base, diff, n_fail))
            print(f"  {mode:7s} P={P:<5d} evaluator {eps:9.1f} ep/s   baseline {eps_base:7.2f} ep/s   "
                  f"x{eps / eps_base:8.1f}", flush=True)
            if args.breakdown and P == max(sizes):
                # the stepper path is not used here (LTI loop); time the stages once more
                with StageTimer() as st:
                    t0 = time.perf_counter()
                    ev.evaluate(x, cfg, **EVAL_KW)
                    total = time.perf_counter() - t0
                breakdowns.append((mode, P, total, st.report(total)))
    print("\n| mode | population | evaluator (episodes/s) | solve_ivp baseline (episodes/s) | speed-up "
          "| evaluator (episodes/CPU-s) | baseline (episodes/CPU-s) | seat_wrms vs baseline | failed |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for mode, P, eps, eb, ratio, eps_c, eb_c, diff, n_fail in rows:
        print(f"| {mode} | {P} | {eps:.1f} | {eb:.2f} | {ratio:.0f}x | {eps_c:.1f} | {eb_c:.2f} | {diff:.1e} "
              f"| {n_fail} |")
    print(f"\nBaseline: {n_base} design(s) per mode, RK45 rtol 1e-6 atol 1e-9, t_eval at {args.fs:g} Hz, "
          "continuous road inside the ODE, same metrics; 'seat_wrms vs baseline' is the largest relative "
          "difference of the weighted RMS seat acceleration over the designs both ran.  Episodes/s are "
          "wall-clock (best of the repeats); episodes/CPU-s divide by this process's CPU time (all threads), "
          "which a loaded machine distorts less.")
    for mode, P, total, t in breakdowns:
        print(f"\nWhere the evaluator's time goes ({mode}, P = {P}, {total:.3f} s, "
              f"{1e3 * total / P:.2f} ms per episode):\n")
        print("| stage | s | share |")
        print("|---|---:|---:|")
        for k, v in t.items():
            if v > 0:
                print(f"| {k} | {v:.3f} | {100 * v / total:.0f}% |")
    return 0


if __name__ == "__main__":
    sys.exit(main(ARGS))
