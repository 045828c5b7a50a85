"""``susp demo``: the paper reproduction, end to end, on the built-in default configuration."""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ["register", "run_demo"]

#: default budgets of the demo (evaluations): GA 40 x 20 generations, SA 16 chains x 50 steps
DEMO_BUDGET = {"ga": 800, "sa": 800, "nsga2": 800}


def register(sub: Any) -> None:
    p = sub.add_parser("demo", help="reproduce the paper's study end to end (make demo)",
                       description="Run the paper's four Table 3 designs through the ROS 2 node graph "
                                   "(recorded as MCAP bags), GA and SA for passive and active through the "
                                   "optimizer node, NSGA-II for a Pareto front, and write results/report.md "
                                   "with the figures.")
    p.add_argument("--out", default="results", help="output directory (default: results)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--budget-scale", type=float, default=1.0, help="multiply the default budgets")
    p.add_argument("--no-record", action="store_true", help="do not record MCAP bags")
    p.set_defaults(func=run)


def _say(msg: str) -> None:
    print(f"[demo] {msg}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    path = run_demo(Path(args.out), seed=args.seed, scale=args.budget_scale, record=not args.no_record)
    print(f"report: {path.resolve()}")
    print(f"results: {path.parent.resolve()}")
    return 0


def run_demo(out: Path, *, seed: int = 1, scale: float = 1.0, record: bool = True) -> Path:
    from ..core.evaluate import EpisodeConfig, evaluate_one, time_histories
    from ..core.params import PAPER_DESIGNS
    from ..errors import GraphError
    from ..graph import Graph
    from ..report import compare_controllers, studies, write_report
    from .optimize_cmd import optimize

    t_all = time.monotonic()
    out.mkdir(parents=True, exist_ok=True)
    for sub in ("figures", "bags", "logs", "optimize"):
        shutil.rmtree(out / sub, ignore_errors=True)
        (out / sub).mkdir()
    timings: dict[str, float] = {}
    notes: list[str] = []

    # 1. the paper's designs through the node graph
    t0 = time.monotonic()
    graph: dict[str, dict[str, Any]] = {}
    worst = 0.0
    bags: list[Path] = []
    try:
        g = Graph(log_dir=out / "logs", record_dir=(out / "bags") if record else None, view=True)
        g.start(timeout=60.0)
    except GraphError as exc:
        notes.append(f"recording unavailable ({exc}); episodes ran without bags")
        _say(notes[-1])
        g = Graph(log_dir=out / "logs", view=True)
        g.start(timeout=60.0)
    try:
        for i, (name, design) in enumerate(PAPER_DESIGNS.items(), start=1):
            mode = "active" if "active" in name else "passive"
            _say(f"graph episode {i}/4: {name} ({mode}), 10 s")
            g.set_design(design, mode)
            r = g.run_episode(i, 10.0)
            if r["error"]:
                raise GraphError(f"episode {name}: {r['error']}")
            graph[name] = r
            b = evaluate_one(design, EpisodeConfig(mode=mode))
            for k, v in b.items():
                if isinstance(v, float) and v != 0:
                    worst = max(worst, abs(r[k] - v) / abs(v))
    finally:
        g.stop()
    time.sleep(0.5)
    bags = sorted((out / "bags").glob("*.mcap"))
    timings["4 paper designs through the node graph (10 s episodes)"] = time.monotonic() - t0
    notes.append(f"graph episodes vs the batch evaluator: largest relative difference of any metric {worst:.1e}")

    # 2. GA and SA, passive and active, through the optimizer node
    optima: dict[str, dict[str, Any]] = {}
    for method in ("ga", "sa"):
        for mode in ("passive", "active"):
            t0 = time.monotonic()
            budget = int(DEMO_BUDGET[method] * scale)
            _say(f"{method.upper()} {mode}: {budget} evaluations")
            s = optimize(method, mode, seed, budget, evaluators=2, log_dir=out / "logs",
                         log=str(out / "optimize" / f"trials_{method}_{mode}.jsonl"))
            optima[f"{method}-{mode}"] = s
            what = f"{method.upper()} {mode} ({s['n_evals']} evaluations, incl. node start-up)"
            timings[what] = time.monotonic() - t0
    t0 = time.monotonic()
    _say("NSGA-II passive (Pareto front)")
    pareto = optimize("nsga2", "passive", seed, int(DEMO_BUDGET["nsga2"] * scale), evaluators=2,
                      log_dir=out / "logs", log=str(out / "optimize" / "trials_nsga2_passive.jsonl"))
    timings[f"NSGA-II passive ({pareto['n_evals']} evaluations)"] = time.monotonic() - t0
    (out / "optimize" / "summaries.json").write_text(json.dumps({**optima, "nsga2-passive": pareto}, indent=1))

    # 3. the controller comparison: every law optimised (paper-size budget, seeded, in-process evaluator)
    t0 = time.monotonic()
    _say("controller comparison: skyhook, groundhook, hybrid, semi_skyhook optimised; two roads")
    from ..core.params import DESIGN_NAMES
    comparison = compare_controllers([optima["ga-passive"]["best_x"][n] for n in DESIGN_NAMES],
                                     [optima["ga-active"]["best_x"][n] for n in DESIGN_NAMES],
                                     seed=seed, budget=int(DEMO_BUDGET["ga"] * scale))
    timings["controller comparison (4 laws optimised, 7 designs x 2 roads)"] = time.monotonic() - t0

    # 4. studies and figures
    t0 = time.monotonic()
    _say("studies and figures")
    study = studies()
    from .. import plots

    gp, ga = PAPER_DESIGNS["paper-ga-passive"], PAPER_DESIGNS["paper-ga-active"]
    runs = {"passive (paper GA passive design)": time_histories(gp, EpisodeConfig(mode="passive")),
            "active (paper GA active design, LQR)": time_histories(ga, EpisodeConfig(mode="active"))}
    figs = plots.plot_time_histories(runs, out / "figures")
    figs.append(plots.plot_overview(runs, out / "figures" / "overview.png"))
    figs.append(plots.plot_seat_acceleration(comparison["runs"], out / "figures" / "controllers_seat_acc.png"))
    hist = {f"{k.upper()}": (s["history"]["evaluations"], s["history"]["best_objective"]) for k, s in optima.items()}
    figs.append(plots.plot_convergence({k: (list(v[0]), list(v[1])) for k, v in hist.items()},
                                       out / "figures" / "convergence.png", "GA and SA convergence"))
    import numpy as np
    F = np.asarray(pareto["pareto"]["F"], dtype=float)
    if F.size:
        hl = {"paper GA passive (ours)": np.array([graph["paper-ga-passive"]["seat_wrms"],
                                                   max(graph["paper-ga-passive"]["tyre_defl_max"]),
                                                   max(graph["paper-ga-passive"]["travel_max"])])}
        figs.append(plots.plot_pareto(F, out / "figures" / "pareto.png", highlight=hl))
    timings["studies and figures"] = time.monotonic() - t0
    t0 = time.monotonic()
    anim = _animation(out, bags, notes)
    if anim is not None:
        figs.append(anim)
        timings["animation of the GA passive and GA active bags"] = time.monotonic() - t0
    t0 = time.monotonic()
    _say("frequency domain: transmissibility and spectral comfort")
    from ..report_frequency import frequency_study
    freq_lines, freq_figs = frequency_study(out / "figures", optima.get("ga-passive", {}).get("best", {}).get("design"))
    figs += freq_figs
    timings["frequency domain (FRFs, spectral comfort A-E at 10-40 m/s)"] = time.monotonic() - t0
    t0 = time.monotonic()
    _say("the nonlinear car: lift-off, stops, asymmetric damper, actuator lag, a GA on each car")
    from ..report_nonlinear import nonlinear_lines, nonlinear_study
    freq_lines += nonlinear_lines(nonlinear_study(seed=seed, budget=max(20, int(100 * scale))))
    timings["where the linear car stops being true (nonlinear car, batch evaluator, 2 small GAs)"] = \
        time.monotonic() - t0
    t0 = time.monotonic()
    _say("which parameter matters: Sobol indices of the design, the GA passive design under payload and speed")
    from ..report_studies import studies_lines, studies_study
    freq_lines += studies_lines(studies_study(seed=seed, mc_samples=max(20, int(100 * scale))))
    timings["which parameter matters (Sobol, Monte Carlo; time and spectral)"] = time.monotonic() - t0
    timings["whole demo"] = time.monotonic() - t_all
    # figures are referenced relative to report.md
    rel = [Path("figures") / p.name for p in figs]
    md, _ = write_report(out, graph=graph, optima=optima, study=study, figures=rel, timings=timings, bags=bags,
                         pareto=pareto, notes=notes, sections=freq_lines, comparison=comparison)
    (out / "graph_results.json").write_text(json.dumps(graph, indent=1))
    return md


def _animation(out: Path, bags: list[Path], notes: list[str]) -> Path | None:
    """figures/animation.gif: the paper's GA passive design (episode 1) beside GA active (episode 2) on the
    double depression (first 4 s, 8 fps: a few seconds of the demo)."""
    from dataclasses import replace

    from ..animate import track_from_bag, write_animation
    from ..errors import SuspError

    by_id = {p.stem: p for p in bags}
    if "episode_1" not in by_id or "episode_2" not in by_id:
        notes.append("no animation: the episodes were not recorded")
        return None
    try:
        tracks = [replace(track_from_bag(by_id["episode_1"]), label="paper GA passive design"),
                  replace(track_from_bag(by_id["episode_2"]), label="paper GA active design (LQR)")]
        path, _ = write_animation(tracks, out / "figures" / "animation.gif", fps=8.0, dpi=75, end=4.0)
    except SuspError as exc:
        notes.append(f"no animation: {exc}")
        return None
    return path
