"""``susp sweep``: global sensitivity (Sobol, Morris) and Monte Carlo robustness over the parameter table's
factors and the payload (:mod:`susp_ros.studies`; no ROS).

Outputs in ``--out DIR``: ``samples.csv`` (each sample's factor values), ``results.csv`` (its outputs and
error), ``summary.json`` (the study and its analysis), ``checkpoint.jsonl`` (the finished work items:
``--resume`` skips them) and the figures (``indices.png``: index bars with their intervals, or
``histograms.png``; ``scatter.png``: the two most influential factors).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["register", "run"]

ANALYSES = ("sobol", "morris", "mc")
MODELS = ("car", "ishigami")
#: the outputs the figures and the printed summary show (the car's; an analytic model's is y)
SHOWN = ("seat_wrms", "travel_max", "tyre_load_ratio_max", "objective")


def register(sub: Any) -> None:
    from ..config import add_episode_arguments
    from ..optim.engine import add_engine_arguments

    p = sub.add_parser("sweep", help="global sensitivity (Sobol, Morris) and Monte Carlo robustness (no ROS)",
                       description="A design of experiments over design, vehicle, road and control-law parameters "
                                   "and the payload: Sobol first and total order indices with confidence intervals, "
                                   "Morris screening, or Monte Carlo robustness (distributions of seat a_w, travel "
                                   "and tyre load; P(g_i violated) with binomial intervals).")
    p.add_argument("--analysis", choices=ANALYSES, default="sobol",
                   help="sobol: first and total order indices (N (d + 2) episodes); morris: elementary effects "
                        "(N (d + 1) episodes); mc: Monte Carlo (N episodes); default sobol")
    p.add_argument("--samples", type=int, default=256,
                   help="sobol: base samples N (a power of 2); morris: trajectories; mc: episodes; default 256")
    p.add_argument("--seed", type=int, default=0, help="seed of the samples and of the bootstrap; default 0")
    p.add_argument("--factor", action="append", default=[], metavar="NAME=SPEC",
                   help="a factor: NAME=LO:HI (uniform), NAME=normal:MEAN:SD, NAME=lognormal:MEDIAN:SIGMA, "
                        "NAME=choice:A,B,C (or choice:A=w,B=w), NAME=VALUE (fixed); NAME is a parameter of the "
                        "table (design.kf, vehicle.m, road.iso8608.speed, road.iso8608.road_class, lqr.r, "
                        "skyhook.c_sky ...) or payload.mass [kg], payload.x [m, forward of the CG] (may repeat)")
    p.add_argument("--factors", metavar="FILE.yaml", default=None,
                   help="factors from a YAML file (name: LO:HI, [LO, HI], {dist: normal, mean:, sd:} ...)")
    p.add_argument("--design", default="paper-ga-passive",
                   help="the base design (preset name or a YAML file with design.kp .. design.cr) that design.* "
                        "factors change; default paper-ga-passive")
    add_episode_arguments(p, "eval")
    p.add_argument("--method", choices=("time", "spectral"), default="time",
                   help="time: simulate each episode (default); spectral: ISO 8608 road in the frequency domain "
                        "(travel and tyre load as 3 sigma values)")
    p.add_argument("--model", choices=MODELS, default="car",
                   help="car (default), or the Ishigami function (x1, x2, x3 ~ U(-pi, pi); known indices)")
    p.add_argument("--levels", type=int, default=4, help="Morris grid levels (even); default 4")
    p.add_argument("--conf-level", type=float, default=0.95, help="confidence level of the intervals; default 0.95")
    p.add_argument("--batch", type=int, default=64, help="samples per work item (and per checkpoint line); default 64")
    add_engine_arguments(p)
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write samples.csv, results.csv, summary.json, checkpoint.jsonl and the figures here")
    p.add_argument("--resume", action="store_true",
                   help="continue the study of --out DIR from its checkpoint (the finished work items are skipped)")
    p.add_argument("--no-plots", action="store_true", help="no figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def _study(args: argparse.Namespace) -> tuple[Any, Any, dict[str, Any]]:
    """(space, model, description) of the command line; every check before any episode runs."""
    from ..errors import ConfigError
    from ..studies.evaluate import CarModel
    from ..studies.space import base_flat_from_args, space_from

    if args.model == "ishigami":
        from ..studies.functions import Ishigami

        if args.factor or args.factors:
            raise ConfigError("--model ishigami has its own factors x1, x2, x3 ~ U(-pi, pi); drop --factor/--factors")
        m = Ishigami()
        return m.space(), m, {"model": "ishigami", "a": m.a, "b": m.b}
    from ..core.params import load_design

    space = space_from(args.factor, args.factors)
    design, label = load_design(args.design)
    base = base_flat_from_args(args)
    model = CarModel(space, base, design, args.method)
    # the base sample (each factor at its first value) must make an episode: a bad combination fails here
    from ..studies.space import apply

    _, cfg = apply(base, design, space.values(space.transform(np.full((1, len(space)), 0.5))[0]))
    if args.method == "spectral":
        from ..core.road import ISO8608Road

        if not isinstance(cfg.road, ISO8608Road):
            raise ConfigError(f"--method spectral needs an ISO 8608 road (road.type: iso8608); the parameter "
                              f"file(s) and flags give {type(cfg.road).__name__}")
    return space, model, {"model": "car", "method": args.method, "design": label,
                          "base_design": design.as_dict(), "base": base}


def _design(args: argparse.Namespace, space: Any) -> tuple[np.ndarray, Any]:
    from ..studies import robustness, sensitivity

    if args.analysis == "sobol":
        d = sensitivity.sobol_design(space, args.samples, args.seed)
        return d.X, d
    if args.analysis == "morris":
        m = sensitivity.morris_design(space, args.samples, args.seed, args.levels)
        return m.X, m
    _, X = robustness.mc_design(space, args.samples, args.seed)
    return X, None


def run(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..optim.engine import engine_from_spec
    from ..studies.evaluate import Checkpoint, fingerprint, run_samples

    if not (0 < args.conf_level < 1):
        raise ConfigError(f"--conf-level must be in (0, 1), got {args.conf_level!r}")
    if args.resume and not args.out:
        raise ConfigError("--resume needs --out DIR (the study's checkpoint is DIR/checkpoint.jsonl)")
    if args.batch < 1:
        raise ConfigError(f"--batch must be >= 1, got {args.batch}")
    space, model, desc = _study(args)
    X, design = _design(args, space)
    study = {"analysis": args.analysis, "samples": args.samples, "seed": args.seed, "levels": args.levels,
             "factors": space.as_dict(), "batch": args.batch, **desc}
    out = Path(args.out) if args.out else None
    ck = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        ck = Checkpoint(out / "checkpoint.jsonl", fingerprint(study), resume=args.resume)
    try:
        engine = engine_from_spec(args.dask)
    except ModuleNotFoundError as exc:
        raise ConfigError(f"--dask needs the Dask engine ({exc.name} is not installed)") from None
    bar = _Bar(X.shape[0], args.quiet)
    try:
        Y, errors = run_samples(model, X, engine=engine, batch=args.batch, checkpoint=ck, progress=bar)
    finally:
        bar.close()
        engine.close()
        if ck is not None:
            ck.close()
    summary = _analyse(args, space, model, design, Y, errors)
    summary = _clean({"study": study, "engine": engine.name, **summary})
    if out is not None:
        _write(out, space, model, X, Y, errors, summary)
        if not args.no_plots:
            summary["figures"] = _figures(out, args.analysis, space, model, X, Y, summary)
            (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    failed = sum(e is not None for e in errors)
    if failed:
        first = next(e for e in errors if e is not None)
        print(f"susp sweep: warning: {failed} of {len(errors)} samples failed (first: {first})", file=sys.stderr)
    if args.json:
        print(json.dumps(summary, default=_json_default))
    else:
        print(_format(args.analysis, space, model, summary))
    return 0


def _clean(o: Any) -> Any:
    """``o`` with every NaN or infinite number as None: summary.json is standard JSON (null: none)."""
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    if isinstance(o, float | np.floating) and not math.isfinite(float(o)):
        return None
    return o


def _json_default(o: Any) -> Any:
    if isinstance(o, np.floating | np.integer):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


class _Bar:
    """tqdm on stderr, counting samples."""

    def __init__(self, total: int, quiet: bool) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="episode", file=sys.stderr, disable=quiet, mininterval=0.5,
                        desc="susp sweep")

    def __call__(self, n: int) -> None:
        self.bar.update(n)

    def close(self) -> None:
        self.bar.close()


def _analyse(args: argparse.Namespace, space: Any, model: Any, design: Any, Y: np.ndarray,
             errors: list[str | None]) -> dict[str, Any]:
    from ..studies import robustness, sensitivity

    outputs = tuple(model.outputs)
    failed = sum(e is not None for e in errors)
    if args.analysis == "sobol":
        return {"failed": failed, "indices": sensitivity.sobol_indices(space, Y, outputs, seed=args.seed,
                                                                       conf_level=args.conf_level)}
    if args.analysis == "morris":
        return {"failed": failed, "indices": sensitivity.morris_indices(space, design, Y, outputs, seed=args.seed,
                                                                        conf_level=args.conf_level)}
    return {"robustness": robustness.mc_summary(Y, errors, outputs, conf_level=args.conf_level)}


def _write(out: Path, space: Any, model: Any, X: np.ndarray, Y: np.ndarray, errors: list[str | None],
           summary: dict[str, Any]) -> None:
    with (out / "samples.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["index", *space.names])
        for i, x in enumerate(X):
            w.writerow([i, *space.values(x).values()])
    with (out / "results.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["index", *model.outputs, "error"])
        for i, (y, e) in enumerate(zip(Y, errors, strict=True)):
            w.writerow([i, *(repr(float(v)) for v in y), e or ""])
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")


def _shown(model: Any) -> list[str]:
    return [o for o in SHOWN if o in model.outputs] or list(model.outputs[:4])


def _ranking(analysis: str, space: Any, model: Any, X: np.ndarray, Y: np.ndarray, summary: dict[str, Any],
             output: str) -> list[int]:
    """Factors by influence on ``output``: ST (sobol), mu_star (morris), |Spearman rho| (mc)."""
    k = list(model.outputs).index(output)
    if analysis in ("sobol", "morris"):
        v = np.asarray(summary["indices"][output]["ST" if analysis == "sobol" else "mu_star"], dtype=float)
    else:
        from scipy import stats

        ok = np.isfinite(Y[:, k])
        v = np.zeros(len(space))
        for j in range(len(space)):
            if ok.sum() > 2 and np.ptp(X[ok, j]) > 0:
                v[j] = abs(float(stats.spearmanr(X[ok, j], Y[ok, k]).statistic))
    v = np.where(np.isfinite(v), v, -np.inf)
    return [int(j) for j in np.argsort(-v, kind="stable")]


def _figures(out: Path, analysis: str, space: Any, model: Any, X: np.ndarray, Y: np.ndarray,
             summary: dict[str, Any]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = _shown(model)
    files: list[str] = []
    fig, axes = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 3.8), squeeze=False)
    names = list(space.names)
    pos = np.arange(len(names))
    for ax, o in zip(axes[0], shown, strict=True):
        k = list(model.outputs).index(o)
        r = {key: np.asarray(v, dtype=float) for key, v in summary.get("indices", {}).get(o, {}).items()}
        if analysis == "sobol":
            ax.bar(pos - 0.2, r["S1"], 0.4, yerr=r["S1_conf"], capsize=3, label="S1 (first order)")
            ax.bar(pos + 0.2, r["ST"], 0.4, yerr=r["ST_conf"], capsize=3, label="ST (total)")
            ax.set_ylabel("Sobol index")
        elif analysis == "morris":
            ax.bar(pos, r["mu_star"], 0.6, yerr=r["mu_star_conf"], capsize=3, label="mu* (Morris)")
            ax.set_ylabel("mu*")
        else:
            y = Y[:, k]
            ax.hist(y[np.isfinite(y)], bins=30)
            ax.set_xlabel(o)
            ax.set_ylabel("samples")
        ax.set_title(o)
        if analysis != "mc":
            ax.set_xticks(pos, names, rotation=45, ha="right", fontsize=8)
            ax.legend(fontsize=7)
    fig.tight_layout()
    name = "histograms.png" if analysis == "mc" else "indices.png"
    fig.savefig(out / name, dpi=90)
    plt.close(fig)
    files.append(name)
    if len(space) >= 2:
        o = shown[0]
        k = list(model.outputs).index(o)
        a, b = _ranking(analysis, space, model, X, Y, summary, o)[:2]
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        ok = np.isfinite(Y[:, k])
        sc = ax.scatter(X[ok, a], X[ok, b], c=Y[ok, k], s=8, cmap="viridis")
        fig.colorbar(sc, ax=ax, label=o)
        ax.set_xlabel(names[a])
        ax.set_ylabel(names[b])
        ax.set_title(f"{o} over the two most influential factors")
        fig.tight_layout()
        fig.savefig(out / "scatter.png", dpi=90)
        plt.close(fig)
        files.append("scatter.png")
    return files


def _num(v: float | None) -> str:
    return "nan" if v is None or not math.isfinite(v) else f"{v:.4g}"


def _format(analysis: str, space: Any, model: Any, summary: dict[str, Any]) -> str:
    st = summary["study"]
    unit = {"sobol": "base samples", "morris": "trajectories", "mc": "samples"}[analysis]
    lines = [f"susp sweep: {analysis}, {st['samples']} {unit}, "
             f"seed {st['seed']}, model {st['model']}" + (f" ({st['method']})" if "method" in st else "")
             + f", {summary['engine']}"]
    lines += [f"  {f.describe()}" for f in space.factors]
    width = max(len(n) for n in space.names)
    if analysis in ("sobol", "morris"):
        for o in _shown(model):
            r = summary["indices"][o]
            lines.append(f"{o}:")
            for j, n in enumerate(space.names):
                if analysis == "sobol":
                    lines.append(f"  {n:<{width}}  S1 {_num(r['S1'][j]):>8} +- {_num(r['S1_conf'][j]):<8}"
                                 f"  ST {_num(r['ST'][j]):>8} +- {_num(r['ST_conf'][j])}")
                else:
                    lines.append(f"  {n:<{width}}  mu* {_num(r['mu_star'][j]):>9} +- {_num(r['mu_star_conf'][j]):<9}"
                                 f"  sigma {_num(r['sigma'][j])}")
        if summary.get("failed"):
            lines.append(f"  {summary['failed']} samples failed: indices of outputs they miss are nan")
        return "\n".join(lines)
    r = summary["robustness"]
    lines.append(f"  {r['samples']} samples, {r['failed']} failed")
    for o, s in r["outputs"].items():
        if s.get("n"):
            lines.append(f"  {o:<20} mean {_num(s['mean'])}  sd {_num(s['std'])}  5% {_num(s['q05'])}  "
                         f"median {_num(s['median'])}  95% {_num(s['q95'])}  max {_num(s['max'])}")
    conf = int(round(100 * r["conf_level"]))
    for g, v in r["violation"].items():
        if v["applied"]:
            lines.append(f"  P({g} > 0) = {_num(v['p'])} [{_num(v['lo'])}, {_num(v['hi'])}] ({conf} %, "
                         f"{v['violated']} of {v['n']})")
        else:
            lines.append(f"  P({g} > 0): not applied")
    return "\n".join(lines)
