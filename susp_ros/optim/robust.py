"""Robust optimisation: the penalised objective of a design over a set of scenarios (no ROS).

A *scenario* is a mapping of parameter-table names to values (``road.iso8608.road_class: D``,
``road.iso8608.speed: 35``, ``vehicle.m: 1400``) applied over the base episode.  For a population X
(P designs) the :class:`RobustEvaluator` evaluates the whole population once per scenario (one
vectorised :class:`~susp_ros.optim.problem.BatchEvaluator` call each, so S scenarios cost S batch
calls) and combines the S per-scenario penalised objectives Y_s = f_s + alpha sum max(0, g_i,s)
of each design into one number:

``mean-std``
    mean_s Y_s + k std_s Y_s, the *population* standard deviation (``ddof = 0``: divided by S,
    not S - 1; with one scenario it is 0 and the objective is that scenario's);
``worst``
    max_s Y_s.

The combined result dict is what every optimiser reads (the same GA, SA and NSGA-II):

* ``objective``: the combination above; ``feasible``: feasible in every scenario;
* every scalar metric (``seat_wrms`` ...) and every per-corner metric (``travel_max`` ...):
  combined the same way, key by key and corner by corner;
* ``g``: the worst case over the scenarios of each g_i, whatever the combination (a design
  is feasible only when it is feasible in every scenario);
* ``scenarios``: the per-scenario breakdown (:func:`breakdown_row`: objective, seat a_w, the
  largest travel, tyre deflection and tyre load ratio over the corners, the violated g_i).

So NSGA-II (:mod:`.nsga2`) minimises the combined seat a_w, the worst corner of the combined tyre
deflections and the worst corner of the combined travels (with ``worst``: the worst case over
scenarios and corners of each), under the 17 worst-case constraints.

A scenario file (:func:`read_scenarios`) is a YAML list of such mappings, each optionally with a
``name``, or ``draw: N`` scenarios drawn (seeded) from distributions.  Building an
:class:`~susp_ros.core.plan.EpisodeConfig` from a scenario (and drawing them) needs the parameter
table and the payload's model (layers above this one): the caller builds the configs
(``susp optimize --objective robust`` with :func:`susp_ros.studies.space.apply` over
:func:`scenario_flat`) and passes the drawing function.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.metrics import CORNER_KEYS, G_COUNT, METRIC_KEYS
from ..errors import ConfigError, ParameterError
from .engine import Engine, LocalEngine, map_ordered
from .problem import BatchEvaluator, SearchSpace
from .session import objective_of

__all__ = ["COMBINES", "STD_DDOF", "SCENARIO_PREFIXES", "DrawFn", "Scenario", "RobustEvaluator", "combine",
           "check_combine", "read_scenarios", "scenarios_from_data", "scenario_flat", "breakdown_row",
           "BREAKDOWN_COLUMNS", "write_breakdown", "optimize_robust"]

#: how the per-scenario objectives are combined
COMBINES: tuple[str, ...] = ("mean-std", "worst")
#: the standard deviation of ``mean-std`` is the population one (divided by S)
STD_DDOF = 0
#: the families a scenario may set: the parameter table's (the design is what is optimised) and the payload
#: (``payload.mass``, ``payload.x``: :func:`susp_ros.studies.space.payload_vehicle`, applied by the builder)
SCENARIO_PREFIXES: tuple[str, ...] = ("vehicle.", "road.", "lqr.", "payload.")
#: what draws the scenarios of a ``draw:`` file: (distributions by name, N, seed) -> N mappings of values
DrawFn = Callable[[Mapping[str, Any], int, int], list[dict[str, Any]]]


@dataclass(frozen=True)
class Scenario:
    """One scenario: a name and the parameter-table values it sets over the base episode."""

    name: str
    values: Mapping[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "values": dict(self.values)}


def check_combine(how: str, k: float | None) -> float:
    """The k of ``how`` (0 for ``worst``), checked: ``mean-std`` needs a finite k >= 0, ``worst`` none."""
    if how not in COMBINES:
        raise ParameterError(f"unknown robust combination {how!r}; valid: {', '.join(COMBINES)}")
    if how == "worst":
        if k is not None:
            raise ParameterError("k is the weight of the standard deviation of mean-std; the worst case takes none")
        return 0.0
    kv = 1.0 if k is None else k
    try:
        kv = float(kv)
    except (TypeError, ValueError):
        raise ParameterError(f"k must be a number, got {k!r}") from None
    if not (math.isfinite(kv) and kv >= 0.0):
        raise ParameterError(f"k must be finite and >= 0 (mean + k std), got {k!r}")
    return kv


def combine(Y: Any, how: str, k: float = 0.0) -> np.ndarray:
    """Combine per-scenario values Y (S, ...) over the scenarios (axis 0): mean + k std (ddof 0) or max.

    A failed episode's metrics (infinite or NaN: it has none) make the combination infinite or NaN, quietly;
    its objective is the core's finite failed value.
    """
    Y = np.asarray(Y, dtype=float)
    if how == "worst":
        return Y.max(axis=0)
    if how != "mean-std":
        raise ParameterError(f"unknown robust combination {how!r}; valid: {', '.join(COMBINES)}")
    with np.errstate(over="ignore", invalid="ignore"):
        return Y.mean(axis=0) + k * Y.std(axis=0, ddof=STD_DDOF)


# -- scenario files -------------------------------------------------------------------------------
def _scalar(v: Any) -> bool:
    return isinstance(v, bool | int | float | str) or v is None


def _drawn(data: Mapping[str, Any], source: str, prefixes: Sequence[str], draw: DrawFn | None) -> list[Any]:
    """The scenarios of a ``draw: N`` document: N draws of its distributions, seeded."""
    n: Any = data.get("draw")
    seed: Any = data.get("seed", 0)
    dists = data.get("factors", {k: v for k, v in data.items() if k not in ("draw", "seed")})
    extra = sorted(set(data) - {"draw", "seed", "factors"}) if "factors" in data else []
    if extra:
        raise ConfigError(f"{source}: unknown key {extra[0]!r} beside draw, seed and factors")
    for what, v, lo in (("draw", n, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ConfigError(f"{source}: {what} must be an integer >= {lo}, got {v!r}")
    if not isinstance(dists, Mapping) or not dists:
        raise ConfigError(f"{source}: draw: N needs the distributions to draw from (name: spec, or under factors:)")
    bad = [k for k in dists if not isinstance(k, str) or not k.startswith(tuple(prefixes))]
    if bad:
        raise ConfigError(f"{source}: unknown key {bad[0]!r}; a scenario sets "
                          f"{', '.join(p + '*' for p in prefixes)} parameters")
    if draw is None:
        raise ConfigError(f"{source}: drawn scenarios (draw: N) are not available here")
    try:
        rows = draw(dists, int(n), int(seed))
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    return [{"name": f"d{i}", **r} for i, r in enumerate(rows, 1)]


def scenarios_from_data(data: Any, source: str = "scenarios", prefixes: Sequence[str] = SCENARIO_PREFIXES,
                        draw: DrawFn | None = None) -> list[Scenario]:
    """The scenarios of a parsed YAML document, checked in structure.

    The document is a list of mappings (each an optional ``name`` and parameter values), or a mapping
    ``{draw: N, seed: S, factors: {name: distribution}}`` (the distributions may also stand beside
    ``draw`` and ``seed``): N scenarios ``d1`` .. ``dN`` drawn by ``draw`` (the command passes
    :mod:`susp_ros.studies.space`'s distributions, seeded with S; default S = 0).

    Raises
    ------
    ConfigError
        Not a list, an empty list, an entry that is not a mapping, a key outside ``prefixes``
        (``name`` aside), a value that is not a scalar, a repeated name, a bad ``draw`` or ``seed``.
        The message names ``source`` and the scenario.
    """
    if isinstance(data, Mapping) and "scenarios" in data and len(data) == 1:
        data = data["scenarios"]
    if isinstance(data, Mapping) and "draw" in data:
        data = _drawn(data, source, prefixes, draw)
    if not isinstance(data, list):
        raise ConfigError(f"{source}: expected a YAML list of scenarios (mappings of parameter names to values), "
                          f"got {type(data).__name__}")
    if not data:
        raise ConfigError(f"{source}: the list of scenarios is empty")
    out: list[Scenario] = []
    for i, item in enumerate(data, 1):
        if not isinstance(item, Mapping):
            raise ConfigError(f"{source}: scenario {i} is a {type(item).__name__}, expected a mapping of "
                              "parameter names to values")
        name = str(item.get("name", f"s{i}"))
        values: dict[str, Any] = {}
        for key, v in item.items():
            if key == "name":
                continue
            if not isinstance(key, str) or not key.startswith(tuple(prefixes)):
                raise ConfigError(f"{source}: scenario {i} ({name}): unknown key {key!r}; a scenario sets "
                                  f"{', '.join(p + '*' for p in prefixes)} parameters (and an optional name)")
            if not _scalar(v):
                raise ConfigError(f"{source}: scenario {i} ({name}): {key} must be a single value, got {v!r}")
            values[key] = v
        out.append(Scenario(name, values))
    names = [s.name for s in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{source}: scenario names repeat: {', '.join(dup)}")
    return out


def read_scenarios(path: str | Path, prefixes: Sequence[str] = SCENARIO_PREFIXES,
                   draw: DrawFn | None = None) -> list[Scenario]:
    """The scenarios of a YAML file (see :func:`scenarios_from_data`); a missing or unreadable file is a
    :class:`ConfigError` naming it."""
    import yaml

    from ..core.params import yaml_loader

    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f"scenario file {str(p)!r} cannot be read: {exc.strerror or exc}") from None
    try:
        data = yaml.load(text, Loader=yaml_loader())  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"scenario file {str(p)!r} is not valid YAML: {str(exc).splitlines()[0]}") from None
    return scenarios_from_data(data, f"scenario file {str(p)!r}", prefixes, draw)


def scenario_flat(base: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """The flat parameters of a scenario: ``base`` with ``values`` applied.

    A scenario that sets keys of one road type (``road.iso8608.*``) without ``road.type`` runs on that
    road (as ``--road-class`` implies ``iso8608``).  (A key that would not act on the scenario's episode,
    such as a road key of another type, is refused by the builder: :func:`susp_ros.studies.space.check_factors`.)

    Raises
    ------
    ConfigError
        Keys of two road types without ``road.type``.
    """
    out = dict(base)
    out.update(values)
    kinds = sorted({k.split(".")[1] for k in values if k.startswith("road.") and k.count(".") >= 2})
    if "road.type" not in values and kinds:
        if len(kinds) > 1:
            raise ConfigError(f"keys of the roads {' and '.join(kinds)}: set road.type to say which one it runs on")
        out["road.type"] = kinds[0]
    return out


# -- the evaluator ---------------------------------------------------------------------------------
#: columns of the per-scenario breakdown, in order (maxima over the four corners)
BREAKDOWN_COLUMNS: tuple[str, ...] = ("scenario", "objective", "feasible", "seat_wrms", "travel_max",
                                      "tyre_defl_max", "tyre_load_ratio_max", "violated")


def breakdown_row(name: str, r: Mapping[str, Any]) -> dict[str, Any]:
    """One scenario's line of a result: objective, feasible, seat a_w (m/s^2), the largest travel (m),
    tyre deflection (m) and tyre load ratio (-) over the corners, the violated constraints (``g3`` ...)."""
    g = np.asarray(r.get("g", [np.nan] * G_COUNT), dtype=float)
    return {"scenario": name, "objective": objective_of(r), "feasible": bool(r.get("feasible", False)),
            "seat_wrms": float(r["seat_wrms"]), "travel_max": float(max(r["travel_max"])),
            "tyre_defl_max": float(max(r["tyre_defl_max"])),
            "tyre_load_ratio_max": float(max(r["tyre_load_ratio_max"])),
            "violated": [f"g{i + 1}" for i in range(g.size) if not g[i] <= 0.0]}


def _evaluate_scenario(item: tuple[int, np.ndarray], evaluators: Sequence[BatchEvaluator]) -> list[dict[str, Any]]:
    """Scenario ``s``'s results of a population ``X`` (module level: an engine may send it to a worker; the
    scenarios' evaluators are the engine's shared argument, which crosses the network once)."""
    s, X = item
    return evaluators[s](X)


class RobustEvaluator:
    """An :data:`~susp_ros.optim.problem.EvaluateFn` over scenarios (see the module docstring).

    Parameters
    ----------
    mode : "passive" or "active"
    configs : one EpisodeConfig per scenario (at least one)
    names : the scenarios' names (default those of ``scenarios``, else ``s1``, ``s2`` ...)
    how : "mean-std" or "worst";  k : the weight of the standard deviation (mean-std; default 1)
    space : SearchSpace (default the six Table 2 variables)
    engine : what evaluates the scenarios of a population (default this process, one after the other)
    scenarios : the :class:`Scenario` of each config (for the summary and the trial log's header)

    Raises
    ------
    ParameterError
        No scenario, names that do not match, a bad combination or k (:func:`check_combine`), or what
        :class:`~susp_ros.optim.problem.BatchEvaluator` refuses for a scenario's episode.
    """

    def __init__(self, mode: str, configs: Sequence[Any], *, names: Sequence[str] | None = None,
                 how: str = "mean-std", k: float | None = None, space: SearchSpace | None = None,
                 engine: Engine | None = None, scenarios: Sequence[Scenario] | None = None) -> None:
        if not configs:
            raise ParameterError("a robust objective needs at least one scenario")
        self.k = check_combine(how, k)
        self.how = how
        if names is None:
            names = [s.name for s in scenarios] if scenarios is not None else [f"s{i + 1}" for i in range(len(configs))]
        self.names = [str(n) for n in names]
        if len(self.names) != len(configs):
            raise ParameterError(f"{len(self.names)} scenario names for {len(configs)} scenarios")
        self.space = space if space is not None else SearchSpace.default()
        self.evaluators = [BatchEvaluator(mode, c, self.space) for c in configs]
        self.mode = mode
        self.engine: Engine = engine if engine is not None else LocalEngine()
        self.scenarios = list(scenarios) if scenarios is not None else [Scenario(n) for n in self.names]
        self.meta: dict[str, Any] = {
            "objective": "robust", "combine": how, "k": self.k, "std_ddof": STD_DDOF, "mode": mode,
            "scenarios": [s.as_dict() for s in self.scenarios], "episodes": [e.meta for e in self.evaluators]}

    @property
    def size(self) -> int:
        """The number S of scenarios."""
        return len(self.evaluators)

    def per_scenario(self, X: np.ndarray) -> list[list[dict[str, Any]]]:
        """``[s][p]``: the result dict of design p in scenario s (one batch call per scenario)."""
        X = self.space.check(X)
        return map_ordered(self.engine, _evaluate_scenario, [(s, X) for s in range(self.size)],
                           tuple(self.evaluators))

    def __call__(self, X: np.ndarray) -> list[dict[str, Any]]:
        return self.combined(self.per_scenario(X))

    def combined(self, per: Sequence[Sequence[Mapping[str, Any]]]) -> list[dict[str, Any]]:
        """The combined result dict of each design from its per-scenario results ``per[s][p]``."""
        S, P = len(per), len(per[0])
        Y = np.array([[objective_of(r) for r in rs] for rs in per])               # (S, P)
        obj = combine(Y, self.how, self.k)
        out: list[dict[str, Any]] = []
        for p in range(P):
            rs = [per[s][p] for s in range(S)]
            first = rs[0]
            r: dict[str, Any] = {k: v for k, v in first.items()
                                 if k in ("design", "out_of_bounds", "mode", "controller", "lqr_log_weights")}
            for key in METRIC_KEYS:
                if key in first:
                    r[key] = float(combine([x[key] for x in rs], self.how, self.k))
            for key in CORNER_KEYS:
                if key in first:
                    r[key] = [float(v) for v in combine([x[key] for x in rs], self.how, self.k)]
            r["g"] = [float(v) for v in np.max([np.asarray(x["g"], dtype=float) for x in rs], axis=0)]
            r["objective"] = float(obj[p])
            r["feasible"] = all(bool(x.get("feasible", False)) for x in rs)
            errs = [f"{n}: {x['error']}" for n, x in zip(self.names, rs, strict=True) if x.get("error")]
            r["error"] = "; ".join(errs) if errs else None
            val = [f"{n}: {line}" for n, x in zip(self.names, rs, strict=True) for line in x.get("validity", [])]
            if val or "validity" in first:
                r["validity"] = val
            r["scenarios"] = [breakdown_row(n, x) for n, x in zip(self.names, rs, strict=True)]
            out.append(r)
        return out


def write_breakdown(path: str | Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write the per-scenario breakdown: CSV (``.csv``: :data:`BREAKDOWN_COLUMNS`, violated as ``g3 g7``) or
    JSON (any other suffix: the list of rows)."""
    import json

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.suffix.lower() == ".csv":
        with p.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(BREAKDOWN_COLUMNS)
            for row in rows:
                w.writerow([" ".join(row[c]) if c == "violated" else
                            (repr(row[c]) if isinstance(row[c], float) else row[c]) for c in BREAKDOWN_COLUMNS])
    else:
        p.write_text(json.dumps([dict(r) for r in rows], indent=1))
    return p


def optimize_robust(method: str, ev: RobustEvaluator, *, seed: int, budget: int | None,
                    pop_size: int | None = None, log: str | Path | None = None, resume: str | Path | None = None,
                    progress: Callable[..., None] | None = None) -> dict[str, Any]:
    """Run ``method`` (ga, sa, sa-scipy, nsga2) on the robust objective in this process.

    Returns :meth:`~susp_ros.optim.runner.OptResult.as_dict` with ``objective_kind`` "robust", ``robust``
    (the combination, k, the standard deviation's ddof, the scenarios) and ``breakdown`` (the best design's
    per-scenario rows, :func:`breakdown_row`), and ``trial_log``.
    """
    from .runner import run
    from .trial_log import TrialLog

    tl = None
    log_path = resume or log
    if log_path:
        tl = TrialLog(log_path, resume=bool(resume), meta=ev.meta)
    res = run(method, ev, ev.space, seed=seed, budget=budget, log=tl, progress=progress,
              pop_size=None if method == "sa-scipy" else (pop_size or None))
    out = res.as_dict()
    out["objective_kind"] = "robust"
    out["robust"] = {"combine": ev.how, "k": ev.k, "std": "population (ddof 0)" if ev.how == "mean-std" else None,
                     "scenarios": [s.as_dict() for s in ev.scenarios],
                     "constraints": "worst case over the scenarios of each g_i"}
    if method == "nsga2":
        out["robust"]["nsga2_objectives"] = [f"{ev.how} of seat_wrms", f"worst corner of the {ev.how} tyre_defl_max",
                                             f"worst corner of the {ev.how} travel_max"]
    out["breakdown"] = list(res.best.get("scenarios", []))
    out["trial_log"] = None if tl is None else str(Path(tl.path).resolve())
    return out
