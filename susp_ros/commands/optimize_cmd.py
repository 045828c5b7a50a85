"""``susp optimize``: GA / SA / NSGA-II through the optimizer node and its back-end nodes."""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["register", "optimize"]


def register(sub: Any) -> None:
    p = sub.add_parser("optimize", help="optimise the design (GA, SA, NSGA-II) through the optimizer node",
                       description="Start the evaluator nodes (batch back-end) or the node graph (graph "
                                   "back-end) and the optimizer node as separate processes, show progress, "
                                   "print the best design with its metrics and stop every process.")
    from ..parameters import add_flags
    add_flags(p, "optimize")  # the optimizer node's (--method, --seed, ...) and the road's
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="custom bounds of a design variable (kp, cp, kf, cf, kr, cr; N/m, N s/m), "
                        "e.g. kf=80000:95000 (may repeat; default: the paper's Table 2)")
    p.add_argument("--evaluators", type=int, default=2,
                   help="evaluator processes to start for the batch back-end; 0 = start none and use the "
                        "evaluator nodes running on the network (--min-evaluators, --evaluator-pattern)")
    p.add_argument("--graphs", type=int, default=1,
                   help="graph back-end: node graphs to start (namespaces /g0, /g1, ...; 1 = one graph in /)")
    p.add_argument("--log", default=None, help="trial log to write (JSON lines; default: a temporary file)")
    p.add_argument("--resume", metavar="LOG", default=None, help="continue the run recorded in LOG")
    p.add_argument("--out", default=None, help="also write the summary JSON here")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _robust_arguments(p)
    p.add_argument("--objective", choices=("time", "spectral", "robust"), default="time",
                   help="time: the paper's episode through the nodes (default); robust: the penalised objective "
                        "over the scenarios of --scenarios, in this process; spectral: ride comfort on an "
                        "ISO 8608 random road from the frequency responses, in this process (ga, sa, sa-scipy)")
    from ..optim.engine import add_engine_arguments
    add_engine_arguments(p)  # --dask: the batch evaluator in this process, each population spread over Dask
    p.set_defaults(func=run)


def _robust_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``--objective robust`` (:mod:`susp_ros.optim.robust`)."""
    p.add_argument("--scenarios", metavar="YAML", default=None,
                   help="--objective robust: a YAML list of scenarios, each a mapping of parameter names to values "
                        "over the base episode (e.g. road.iso8608.road_class: D, road.iso8608.speed: 35, "
                        "vehicle.m: 1400, payload.mass: 300; an optional name), or draw: N seeded draws of "
                        "distributions (docs/robust.md)")
    p.add_argument("--robust", choices=("mean-std", "worst"), default=None,
                   help="--objective robust: mean + k x (population) std of the scenarios' penalised objectives "
                        "(default), or their worst case")
    p.add_argument("--k", type=float, default=None, help="--robust mean-std: the weight k of the std (>= 0; "
                   "default 1)")
    p.add_argument("--breakdown", metavar="FILE", default=None,
                   help="--objective robust: write the best design's per-scenario breakdown (.csv, else JSON)")


def parse_bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    """``["kf=80000:95000", ...]`` -> ``{"kf": (80000.0, 95000.0)}``; raises :class:`ParameterError` naming the item."""
    from ..core.params import DESIGN_NAMES
    from ..errors import ParameterError

    out: dict[str, tuple[float, float]] = {}
    for item in items:
        name, _, rng = item.partition("=")
        lo, sep, hi = rng.partition(":")
        if name not in DESIGN_NAMES or not sep:
            raise ParameterError(f"--bounds {item!r} must be NAME=LO:HI with NAME one of {', '.join(DESIGN_NAMES)}")
        try:
            out[name] = (float(lo), float(hi))
        except ValueError:
            raise ParameterError(f"--bounds {item!r}: LO and HI must be numbers") from None
    return out


def optimize(  # noqa: C901 - the command's steps in order: every check before any process starts, then the run
        method: str, mode: str, seed: int, budget: int | None = None, *, backend: str = "batch",
        evaluators: int = 2, min_evaluators: int = 1, evaluator_pattern: str = "*evaluator*",
        discovery_timeout: float = 60.0, graphs: int = 1, pop_size: int = 0, with_lqr: bool = False,
        controller: str = "lqr",
        duration: float = 10.0,
        log: str | None = None, resume: str | None = None, log_dir: str | Path | None = None,
        progress: Any = None, timeout: float = 3600.0,
        bounds: dict[str, tuple[float, float]] | None = None, road: dict[str, Any] | None = None,
        car: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run one optimisation through the nodes; return the optimizer's JSON summary.

    ``budget`` None is the paper's (:data:`~susp_ros.optim.runner.DEFAULT_BUDGET`, 2000);
    ``bounds`` overrides the Table 2 bounds of some design variables; ``road`` (``road.type``,
    ``road.<type>.<key>``) replaces the paper's road on the evaluators (batch) or the road_profile nodes (graph).
    ``car`` (``vehicle.<option>`` values, :mod:`~susp_ros.core.nonlinear`; curve paths absolute) puts the nonlinear
    car's elements on the evaluators (batch) or the plant of every graph (graph back-end, in its parameter file).
    ``evaluators=0`` (batch back-end) starts no evaluator: the optimizer discovers the evaluator nodes
    of this process's ROS domain whose fully qualified name matches ``evaluator_pattern`` and waits for
    ``min_evaluators`` of them.  ``graphs=N`` (graph back-end) starts N graphs in namespaces /g0 ... and
    spreads each generation over them.

    Raises
    ------
    GraphError
        If a node cannot start or the optimizer fails (its log tail is in the message).
    """
    import rclpy
    from susp_interfaces.msg import OptimizerProgress

    from ..core.rules import require
    from ..errors import ConfigError, GraphError, ParameterError
    from ..graph import Graph
    from ..nodes.qos import progress_qos
    from ..optim import SearchSpace, read_trial_log
    from ..optim.runner import DEFAULT_BUDGET, DEFAULT_POP_SIZE, min_budget
    from ..rosenv import NodeProcess
    from ..topics import GRAPH_NODES, TOPIC_OPT_PROGRESS

    # everything that can be checked here is checked before any process starts
    require("duration", duration)
    if car:
        from ..core.nonlinear import car_options_from_mapping
        car_options_from_mapping(car)  # a bad option (or a rate limit without a bandwidth) raises here
    for name, value, least in (("seed", seed, 0), ("pop_size", pop_size, 0), ("evaluators", evaluators, 0),
                               ("min_evaluators", min_evaluators, 1), ("graphs", graphs, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ParameterError(f"{name} = {value!r} must be an integer >= {least}")
    if budget is not None and (isinstance(budget, bool) or not isinstance(budget, int)):
        raise ParameterError(f"budget = {budget!r} must be an integer")
    for n, (lo, hi) in (bounds or {}).items():
        require(f"design.{n}", lo)
        require(f"design.{n}", hi)
    # raises DesignError naming the variable
    space = SearchSpace.default(with_lqr=with_lqr, design_bounds=bounds or {},
                                controller=controller if mode == "active" else None)
    budget = DEFAULT_BUDGET[method] if budget is None else budget
    if resume:
        if not Path(resume).exists():
            raise ConfigError(f"trial log {resume!r} to resume does not exist")
        read_trial_log(resume)  # raises TrialLogError naming the file and line; never writes
    ps = pop_size or DEFAULT_POP_SIZE.get(method)
    need = min_budget(method, ps)
    if budget < need:
        raise ParameterError(f"budget {budget} is too small for {method} with population {ps}: it needs >= {need}")
    if log and not resume and Path(log).exists():
        raise ConfigError(f"trial log {log!r} exists; give --resume {log} to continue it, or another --log")
    tmp = tempfile.TemporaryDirectory(prefix="susp_opt_")
    logs = Path(log_dir or tmp.name)
    logs.mkdir(parents=True, exist_ok=True)
    result_file = logs / f"optimizer_{method}_{mode}_{seed}.json"
    result_file.unlink(missing_ok=True)
    if graphs < 1 or evaluators < 0:
        raise ParameterError(f"--graphs must be >= 1 and --evaluators >= 0, got {graphs} and {evaluators}")
    discover = backend == "batch" and evaluators == 0
    names = [f"evaluator_{i}" for i in range(evaluators)]
    nodes = () if backend == "batch" else GRAPH_NODES
    # a fresh domain per run (unless this process already has a ROS context, or the evaluators are
    # discovered in the user's domain): processes of an earlier run whose DDS participants have not
    # timed out yet can never answer this one
    from ..rosenv import pick_domain_id
    domain = None if (rclpy.ok() or discover) else pick_domain_id()
    namespaces = [f"/g{i}" for i in range(graphs)] if backend == "graph" and graphs > 1 else [""]
    road_files = [_graph_file(road, car, logs / "episode.yaml")] if (road or car) and backend == "graph" else []
    g = Graph(log_dir=logs / namespaces[0].strip("/") if namespaces[0] else logs, nodes=nodes, domain_id=domain,
              namespace=namespaces[0], params_files=road_files)
    more = [Graph(log_dir=logs / ns.strip("/"), nodes=nodes, domain_id=int(g.env["ROS_DOMAIN_ID"]), namespace=ns,
                  params_files=road_files) for ns in namespaces[1:]]
    opt = None
    try:
        g.start() if nodes else _start_client(g)
        for h in more:
            h.start()
        extra = []
        if backend == "batch":
            for n in names:
                g.procs[n] = NodeProcess("evaluator", g._args(["-r", f"__node:={n}", "-p", f"duration:={duration}",
                                                               *_road_overrides(road), *_road_overrides(car)]),
                                         g.env, logs / f"{n}.log")
        if not (resume or log):
            stamp = time.strftime("%Y%m%d-%H%M%S")
            Path("results/optimize").mkdir(parents=True, exist_ok=True)
            log = f"results/optimize/trials_{method}_{mode}_seed{seed}_{stamp}.jsonl"
        tl = str(Path(resume or log or "").resolve())  # one of them is set by now
        params = {"method": method, "mode": mode, "seed": seed, "budget": budget, "pop_size": pop_size,
                  "backend": backend, "with_lqr": with_lqr, "controller": controller,
                  "trial_log": tl, "resume": bool(resume),
                  "result_file": str(result_file), "episode_duration": duration, "progress_subscribers": 1}
        for k, v in params.items():
            extra += ["-p", f"{k}:={json.dumps(v) if isinstance(v, bool) else v}"]
        if discover:
            extra += ["-p", f"evaluator_pattern:={json.dumps(evaluator_pattern)}", "-p",
                      f"min_evaluators:={min_evaluators}", "-p", f"discovery_timeout:={discovery_timeout}"]
        elif backend == "batch":
            extra += ["-p", "evaluators:=[" + ",".join(names) + "]"]
        if backend == "graph":
            extra += ["-p", "graphs:=[" + ",".join(ns or "/" for ns in namespaces) + "]"]
        for j, n in enumerate(space.names[:6]):
            extra += ["-p", f"bounds.{n}.lower:={float(space.lower[j])!r}", "-p",
                      f"bounds.{n}.upper:={float(space.upper[j])!r}"]
        g._node.create_subscription(OptimizerProgress, TOPIC_OPT_PROGRESS,
                                    progress or (lambda m: None), progress_qos())
        opt = NodeProcess("optimizer", ["--ros-args", *extra], g.env, logs / "optimizer.log")
        t0 = time.monotonic()
        while opt.alive():
            rclpy.spin_once(g._node, timeout_sec=0.1)
            if time.monotonic() - t0 > timeout:
                opt.stop()
                raise GraphError(f"optimisation did not finish within {timeout:.0f} s")
            for n, p in g.procs.items():
                if not p.alive() and n not in ("optimizer",):
                    pass  # the optimizer retries other evaluators; it reports if none is left
        code = opt.stop()
        if code != 0 or not result_file.exists():
            tail = (logs / "optimizer.log").read_text(errors="replace").strip().splitlines()[-6:]
            err = result_file.with_suffix(".error")
            why = err.read_text().strip() if err.exists() else " | ".join(tail)
            raise GraphError(f"optimizer failed (exit {code}): {why}")
        summary = json.loads(result_file.read_text())
        summary["trial_log"] = tl
        return summary
    finally:
        if opt is not None:
            opt.stop()  # Ctrl-C in the middle: the optimizer goes first (its own session gets no SIGINT)
        for h in more:
            h.stop()
        g.stop()
        tmp.cleanup()


def optimize_on_engine(method: str, mode: str, seed: int, budget: int | None = None, *, dask: str,
                       pop_size: int = 0, with_lqr: bool = False, controller: str = "lqr", duration: float = 10.0,
                       log: str | None = None, resume: str | None = None, progress: Any = None,
                       bounds: dict[str, tuple[float, float]] | None = None, road: dict[str, Any] | None = None,
                       car: dict[str, Any] | None = None) -> dict[str, Any]:
    """``susp optimize --dask``: the optimizer node's search in this process, no node; each population is
    split into work items evaluated on the engine ``dask`` names (:func:`~susp_ros.optim.engine.engine_from_spec`)
    on the episode an evaluator node with these settings evaluates.  Same seed, same numbers as
    :func:`optimize` (whose trial logs it resumes and writes: same header)."""
    from ..config import evaluator_episode_config
    from ..core.rules import require
    from ..errors import ConfigError, ParameterError
    from ..optim import SearchSpace, TrialLog, batch_evaluate_fn, run
    from ..optim.engine import engine_from_spec
    from ..optim.runner import DEFAULT_POP_SIZE, min_budget
    from ..optim.work_items import EngineEvaluateFn
    from ..parameters import spec

    require("duration", duration)
    for n, (lo, hi) in (bounds or {}).items():
        require(f"design.{n}", lo)
        require(f"design.{n}", hi)
    space = SearchSpace.default(with_lqr=with_lqr, design_bounds=bounds or {},
                                controller=controller if mode == "active" else None)
    ps = pop_size or DEFAULT_POP_SIZE.get(method)
    if budget is not None and budget < min_budget(method, ps):
        raise ParameterError(f"budget {budget} is too small for {method} with population {ps}: it needs >= "
                             f"{min_budget(method, ps)}")
    evaluate = batch_evaluate_fn(mode, evaluator_episode_config({**(road or {}), **(car or {}), "duration": duration},
                                                                mode, controller), space)
    if resume and not Path(resume).exists():
        raise ConfigError(f"trial log {resume!r} to resume does not exist")
    if log and not resume and Path(log).exists():
        raise ConfigError(f"trial log {log!r} exists; give --resume {log} to continue it, or another --log")
    if not (resume or log):
        Path("results/optimize").mkdir(parents=True, exist_ok=True)
        log = f"results/optimize/trials_{method}_{mode}_seed{seed}_{time.strftime('%Y%m%d-%H%M%S')}.jsonl"
    path = str(resume or log)
    tl = TrialLog(path, resume=bool(resume), meta={"mode": mode, "backend_independent": True})  # the node's
    engine = engine_from_spec(dask)
    try:
        res = run(method, EngineEvaluateFn(evaluate, engine), space, seed=seed, budget=budget, log=tl,
                  progress=progress, pop_size=pop_size or None, retries=int(spec("optimizer", "retries").default))
    finally:
        engine.close()
    summary = res.summary(mode, "batch", controller if mode == "active" else None)
    summary.update(engine=engine.name, trial_log=str(Path(path).resolve()))
    return summary


def _road_overrides(road: dict[str, Any] | None) -> list[str]:
    """``-p road.<...>:=value`` arguments (strings JSON-quoted, read back as strings by rcl's YAML)."""
    out: list[str] = []
    for k, v in (road or {}).items():
        text = json.dumps(v) if isinstance(v, str | bool) else repr(v)
        out += ["-p", f"{k}:={text}"]
    return out


def _graph_file(road: dict[str, Any] | None, car: dict[str, Any] | None, path: Path) -> Path:
    """A parameter file giving ``road`` to the road_profile node and the car's elements ``car`` (``vehicle.<option>``,
    curve paths absolute) to the plant of every graph (``/**/road_profile``, ``/**/plant``)."""
    import yaml

    data = {f"/**/{node}": {"ros__parameters": dict(values)}
            for node, values in (("road_profile", road), ("plant", car)) if values}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _road_from_args(args: argparse.Namespace) -> dict[str, Any] | None:
    """The road flags as ``road.*`` parameters (None without any), checked on the paper's vehicle."""
    from ..config import road_flags_given, road_flat, road_from_flat
    from ..core.params import Vehicle

    if not road_flags_given(args):
        return None
    flat = road_flat(args, {})
    road_from_flat(flat, Vehicle().a, Vehicle().b)  # a bad key or value fails here, before any process starts
    return flat


def _car_from_args(args: argparse.Namespace) -> dict[str, Any] | None:
    """The ``--car-option`` flags as ``vehicle.<option>`` parameters (None without any); curve paths absolute."""
    from ..config import car_option_flags

    car = car_option_flags(args)
    for k, v in car.items():
        if k.endswith(("_curve_front", "_curve_rear")) and isinstance(v, str) and v:
            car[k] = str(Path(v).resolve())  # the evaluators may run elsewhere than this directory
        elif isinstance(v, int) and not isinstance(v, bool):
            car[k] = float(v)  # a double parameter of the node: rcl refuses an integer for it
    return car or None


def _start_client(g: Any) -> None:
    import os

    import rclpy
    if not rclpy.ok():
        rclpy.init()
        g._rclpy_owned = True
    g._node = rclpy.create_node(f"susp_client_{os.getpid()}")


def run(args: argparse.Namespace) -> int:
    if getattr(args, "objective", "time") == "robust":
        return run_robust(args)
    if any(getattr(args, a, None) is not None for a in ("scenarios", "robust", "k", "breakdown")):
        from ..errors import ConfigError
        raise ConfigError("--scenarios, --robust, --k and --breakdown belong to --objective robust")
    if getattr(args, "objective", "time") == "spectral":
        from .freq_cmd import run_spectral_optimize
        return run_spectral_optimize(args)
    bar = _Bar(quiet=args.json)
    mode = "active" if args.controller else args.mode
    s = _on_engine(args, mode, bar) if args.dask else optimize(
        args.method, mode, args.seed, args.budget, backend=args.backend, evaluators=args.evaluators,
                 min_evaluators=args.min_evaluators, evaluator_pattern=args.evaluator_pattern,
                 discovery_timeout=args.discovery_timeout, graphs=args.graphs,
                 pop_size=args.pop_size, with_lqr=args.with_lqr, controller=args.controller or "lqr",
                 duration=args.duration, log=args.log, resume=args.resume, progress=bar,
                 bounds=parse_bounds(args.bounds), road=_road_from_args(args), car=_car_from_args(args))
    bar.close()
    best = dict(s["best"])
    best["optimization"] = {k: s[k] for k in ("method", "seed", "budget", "pop_size", "n_evals", "n_new",
                                              "n_replayed", "wall_time_s", "feasible_any", "backend",
                                              "trial_log", "controller", "engine") if k in s}
    if args.out:
        Path(args.out).write_text(json.dumps(s, indent=1))
    if args.json:
        print(json.dumps(best, indent=2))
    else:
        from .eval_cmd import format_table
        best.setdefault("mode", mode)
        print(format_table(best))
        o = best["optimization"]
        print(f"  {o['method']} seed {o['seed']}: {o['n_evals']} evaluations in {o['wall_time_s']:.1f} s "
              f"(trial log {o['trial_log']})")
    return 0


def _on_engine(args: argparse.Namespace, mode: str, bar: Any) -> dict[str, Any]:
    """``--dask``: :func:`optimize_on_engine` with the command's flags (no node started)."""
    from ..errors import ConfigError

    if args.backend != "batch":
        raise ConfigError("--dask evaluates the batch back-end's episodes; the graph back-end runs node graphs")
    return optimize_on_engine(args.method, mode, args.seed, args.budget, dask=args.dask, pop_size=args.pop_size,
                              with_lqr=args.with_lqr, controller=args.controller or "lqr", duration=args.duration,
                              log=args.log, resume=args.resume, progress=bar, bounds=parse_bounds(args.bounds),
                              road=_road_from_args(args), car=_car_from_args(args))


class _Bar:
    """Progress bar on stderr from /optimizer/progress messages."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.shown = False

    def __call__(self, m: Any) -> None:
        if self.quiet:
            return
        frac = m.evaluations / max(m.budget, 1)
        n = int(frac * 30)
        print(f"\r  [{'#' * n}{'.' * (30 - n)}] {m.evaluations}/{m.budget} eval, best {m.best_objective:.4g}, "
              f"feasible {m.feasible_fraction:4.0%}, {m.evaluations_per_second:6.0f} eval/s",
              end="", file=sys.stderr, flush=True)
        self.shown = True

    def close(self) -> None:
        if self.shown:
            print(file=sys.stderr)


def run_robust(args: argparse.Namespace) -> int:
    """``susp optimize --objective robust``: GA / SA / NSGA-II in this process on the scenarios' objective."""
    from ..errors import ConfigError
    from ..optim import SearchSpace
    from ..optim.engine import engine_from_spec
    from ..optim.robust import RobustEvaluator, check_combine, optimize_robust, read_scenarios

    if not args.scenarios:
        raise ConfigError("--objective robust needs --scenarios FILE (a YAML list of scenarios)")
    how = args.robust or "mean-std"
    k = check_combine(how, args.k)
    scenarios = read_scenarios(args.scenarios, draw=_draw_scenarios)
    mode = "active" if args.controller else args.mode
    law = args.controller or "lqr"
    base: dict[str, Any] = {**(_road_from_args(args) or {}), **(_car_from_args(args) or {}), "mode": mode,
                            "duration": float(args.duration), **({"law": law} if args.controller else {})}
    configs = scenario_configs(base, scenarios, f"scenario file {args.scenarios!r}")
    space = SearchSpace.default(with_lqr=args.with_lqr, design_bounds=parse_bounds(args.bounds),
                                controller=law if mode == "active" else None)
    engine = engine_from_spec(getattr(args, "dask", None))
    bar = _Bar(quiet=args.json)  # a ProgressInfo has the progress message's fields
    try:
        ev = RobustEvaluator(mode, configs, names=[s.name for s in scenarios], how=how, k=k, space=space,
                             engine=engine, scenarios=scenarios)
        s = optimize_robust(args.method, ev, seed=args.seed, budget=args.budget, pop_size=args.pop_size or None,
                            log=args.log, resume=args.resume, progress=bar)
    finally:
        bar.close()
        engine.close()
    return _robust_output(args, s, mode)


def scenario_configs(base: dict[str, Any], scenarios: Any, source: str = "scenarios") -> list[Any]:
    """The EpisodeConfig of each scenario: its values over the ``base`` flat mapping (the table's names and
    ``mode``, ``duration``, ``law``: :func:`susp_ros.studies.space.config_from_flat`), its road type inferred
    (:func:`~susp_ros.optim.robust.scenario_flat`), a payload put on the vehicle; a key that would not act on
    the episode (a road key of another road, ``lqr.*`` without the LQR) is refused as a study's factor is
    (:func:`~susp_ros.studies.space.check_factors`)."""
    from ..core.params import PAPER_DESIGNS
    from ..errors import ConfigError, SuspError
    from ..optim.robust import scenario_flat
    from ..studies.space import Factor, FactorSpace, apply, check_factors

    def fixed(k: str, v: Any) -> Factor:
        number = isinstance(v, int | float) and not isinstance(v, bool)
        return Factor(k, "const", (float(v),)) if number else Factor(k, "const", choices=(v,))

    out = []
    for i, sc in enumerate(scenarios, 1):
        try:
            flat = scenario_flat(base, sc.values)
            values = {**sc.values, **({"road.type": flat["road.type"]} if "road.type" in flat else {})}
            if sc.values:
                check_factors(FactorSpace(tuple(fixed(k, v) for k, v in values.items())), base)
            out.append(apply(base, PAPER_DESIGNS["paper-ga-passive"], values)[1])  # the design is not used
        except SuspError as exc:
            raise ConfigError(f"{source}: scenario {i} ({sc.name}): {exc}") from None
    return out


def _draw_scenarios(dists: Any, n: int, seed: int) -> list[dict[str, Any]]:
    """N scenarios drawn from the distributions of a ``draw:`` file (:mod:`susp_ros.studies.space`), seeded."""
    import numpy as np

    from ..studies.space import FactorSpace, factor_from_yaml

    space = FactorSpace(tuple(factor_from_yaml(k, v) for k, v in dists.items()))
    return [space.values(x) for x in space.transform(np.random.default_rng(seed).random((n, len(space))))]


def _robust_output(args: argparse.Namespace, s: dict[str, Any], mode: str) -> int:
    from ..optim.robust import write_breakdown

    if args.out:
        Path(args.out).write_text(json.dumps(s, indent=1))
    if args.breakdown:
        write_breakdown(args.breakdown, s["breakdown"])
    best = dict(s["best"])
    best["optimization"] = {k: s[k] for k in ("method", "seed", "budget", "pop_size", "n_evals", "wall_time_s",
                                              "feasible_any", "trial_log", "objective_kind", "robust") if k in s}
    if args.json:
        print(json.dumps(best, indent=2))
        return 0
    from .eval_cmd import format_table
    r = s["robust"]
    what = f"mean + {r['k']:g} std (population)" if r["combine"] == "mean-std" else "worst case"
    best.setdefault("mode", mode)
    print(f"robust objective: {what} over {len(r['scenarios'])} scenarios; metrics below combined the same way, "
          "g the worst case")
    print(format_table(best))
    print(f"  {'scenario':<16} {'objective':>10} {'a_w m/s^2':>10} {'travel mm':>10} {'tyre defl mm':>12} "
          f"{'tyre load':>10}  violated")
    for row in s["breakdown"]:
        print(f"  {row['scenario']:<16} {row['objective']:>10.4g} {row['seat_wrms']:>10.4f} "
              f"{1000 * row['travel_max']:>10.1f} {1000 * row['tyre_defl_max']:>12.2f} "
              f"{row['tyre_load_ratio_max']:>10.3f}  {' '.join(row['violated']) or '-'}")
    print(f"  {s['method']} seed {s['seed']}: {s['n_evals']} evaluations x {len(r['scenarios'])} scenarios in "
          f"{s['wall_time_s']:.1f} s")
    return 0
