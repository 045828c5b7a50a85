"""The one parameter table: every ROS parameter of every node, its rule, its ``susp`` flag (no ROS imports).

Each row of :func:`table` is a :class:`ParamSpec`: name, default (its Python type is the
parameter's type), description with the unit in brackets, range, owning nodes, the ``susp``
flag that sets it and the commands that have that flag.  Derived from it, and from nowhere
else:

- each node's declarations and descriptors (:func:`node_specs`, ``SPECS = node_specs("plant")``;
  the descriptors are built in :mod:`susp_ros.nodes.params`);
- the start-up check of ``--params-file`` and ``-p`` (:func:`susp_ros.nodes.params.check_params_files`),
  which also knows the parameters rclpy declares itself (rows with ``declared_by="rclpy"``);
- the ``susp`` flags (:func:`add_flags`);
- the node-level keys a shared parameter file may hold for ``susp eval`` (:func:`node_keys`) and the
  parsing of ``lqr.*`` and ``<law>.*`` (:func:`lqr_groups`, :func:`law_values`);
- the README's parameter table (:func:`markdown_table`, checked by ``tests/core/test_params.py``).

Ranges and units are the core's one validator's (:mod:`susp_ros.core.rules`, the road registry,
:data:`susp_ros.core.control.LAW_PARAMS`); a row only says which rule applies.
"""
from __future__ import annotations

import functools
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .core.rules import LOG_WEIGHT_RULE, RULES, Rule
from .core.rules import reason as core_reason
from .errors import ConfigError
from .topics import RECORDED_TOPICS

if TYPE_CHECKING:
    import argparse

# the modules giving the rows' defaults (core.control, core.lqr, core.params, core.road, optim, bag) are
# imported by the sections that need them: a node builds only its own (the recorder needs no road registry)

__all__ = ["ParamSpec", "table", "NODES", "GRAPH_NODES", "node_specs", "node_keys", "extra_specs",
           "spec", "add_flags", "flag_rows", "lqr_groups", "law_values", "markdown_table", "README_BEGIN",
           "README_END", "readme_section", "DEFAULT_DESIGN", "ROAD_FLAGS"]

#: parameter families whose every member is validated by the core (the same words as ``susp eval``)
_CORE_PREFIXES = ("vehicle.", "design.", "lqr.", "road.")
#: the nodes whose parameters are in the table, in the order the README lists them
NODES: tuple[str, ...] = ("plant", "road_profile", "controller", "iso_metrics", "evaluator", "optimizer",
                          "recorder", "player", "car_view")
#: the four nodes of one episode graph
GRAPH_NODES: tuple[str, ...] = NODES[:4]
#: the design a plant starts with: the paper's GA passive optimum (Table 3)
DEFAULT_DESIGN = "paper-ga-passive"


@dataclass(frozen=True)
class ParamSpec:
    """One row of the parameter table: the schema of one ROS parameter of one or more nodes.

    Attributes
    ----------
    name : dotted parameter name
    default : default value (its Python type sets the parameter type)
    description : text, with the unit in brackets
    lo, hi : inclusive range for numbers (None = unbounded)
    positive : reject values <= 0
    read_only : cannot be changed after start-up
    choices : allowed values for strings
    core : validated by the core's rule of the same name (:func:`susp_ros.core.rules.reason`);
        always so for ``vehicle.*``, ``design.*``, ``lqr.*`` and ``road.*``
    nodes : the nodes that own (declare) it
    flag : the ``susp`` flag that sets it (None = none)
    commands : the ``susp`` commands that have ``flag``
    cli_default : the flag's default when it differs from ``default`` (e.g. None = "from the file, else ...")
    flag_help : text of the flag's help when the description alone would mislead on the command line
    declared_by : ``"susp_ros"``, or ``"rclpy"`` for the parameters every rclpy node declares itself
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    positive: bool = False
    read_only: bool = False
    choices: tuple[str, ...] | None = None
    core: bool = False
    nodes: tuple[str, ...] = ()
    flag: str | None = None
    commands: tuple[str, ...] = ()
    cli_default: Any = "<default>"
    flag_help: str = ""
    declared_by: str = "susp_ros"

    @property
    def by_core(self) -> bool:
        """Checked by the core's rule of this name (:func:`susp_ros.core.rules.reason`)."""
        return self.core or self.name.startswith(_CORE_PREFIXES)

    @property
    def unit(self) -> str:
        """The unit given in brackets at the end of the description ("" if none)."""
        units = re.findall(r"\[([^\]]*)\]", self.description)
        return units[-1] if units else ""

    @property
    def type_name(self) -> str:
        """ROS parameter type: bool, integer, double, string, string_array."""
        return {bool: "bool", int: "integer", float: "double", str: "string", list: "string_array"}.get(
            type(self.default), type(self.default).__name__)

    def rule(self) -> Rule:
        """This number parameter's range as a core :class:`~susp_ros.core.rules.Rule` (the one validator)."""
        lo, lo_open = self.lo, False
        if self.positive and (lo is None or lo <= 0):
            lo, lo_open = 0.0, True
        return Rule(lo, self.hi, lo_open=lo_open, unit=self.unit, integer=isinstance(self.default, int))

    def core_rule(self) -> Rule | None:
        """The core's rule of a ``by_core`` parameter (None for road keys and names without one)."""
        return RULES.get(self.name) or (LOG_WEIGHT_RULE if self.name.startswith("lqr.log_weight.") else None)

    def check(self, value: Any) -> str | None:
        """Reason why ``value`` is not acceptable, or None.

        A parameter with a rule in the core (:data:`susp_ros.core.rules.RULES`, ``lqr.*``, ``road.*``)
        is answered by that rule, a number by :meth:`rule`: the core's one validator, with the words
        ``susp eval`` uses.
        """
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f"{self.name} = {value!r} must be a bool"
        if self.by_core:
            if self.name.startswith("road."):
                from .core.road import parameter_reason  # the road classes answer their keys

                return parameter_reason(self.name, value)
            if self.name.endswith(("_curve_front", "_curve_rear")):
                from .core.nonlinear import option_reason  # a curve file: readable, a valid curve

                return option_reason(self.name, value)
            return core_reason(self.name, value)
        if isinstance(self.default, int | float):
            return self.rule().reason(self.name, value)
        if isinstance(self.default, str) and self.choices and value not in self.choices:
            return f"{self.name} = {value!r} must be one of {', '.join(self.choices)}"
        return None

    def describe_rule(self) -> str:
        """The rule in words with its unit (``(0, 5e+06] N/m``, ``one of: ga, sa``, ``bool`` ...)."""
        if isinstance(self.default, bool):
            return "true or false"
        if self.by_core:
            if (r := self.core_rule()) is not None:
                return r.describe()
            from .core.road import ROAD_TYPES

            kind, _, key = self.name[len("road."):].partition(".")
            road = ROAD_TYPES.get(kind)
            fr = road.cls.FLOAT_RULES.get(key) if road is not None else None
            if fr is not None:
                return fr.describe()
            if self.choices:
                return "one of: " + ", ".join(self.choices)
            return f"checked by {ROAD_TYPES[kind].cls.__name__}" if road is not None else ""
        if isinstance(self.default, int | float):
            return self.rule().describe()
        if self.choices:
            return "one of: " + ", ".join(self.choices)
        return ""


def _core(name: str, default: Any, description: str, **kw: Any) -> ParamSpec:
    """A row whose range is the core rule's (:data:`~susp_ros.core.rules.RULES`)."""
    rule = RULES[name]
    return ParamSpec(name, default, description, rule.lo, rule.hi, positive=rule.lo_open and rule.lo == 0.0,
                     core=True, **kw)


def _qos_depth(topics: str, nodes: tuple[str, ...]) -> ParamSpec:
    return ParamSpec("qos_depth", 10000, f"history depth of {topics} [-]", 10, 1000000, read_only=True, nodes=nodes)


_EPISODE = ("eval", "sim", "optimize")
#: ``susp bag play`` (the player node in this process)
_PLAY = ("bag play",)
#: the commands of one batch episode and its frequency responses
_BATCH = ("eval", "freq")
#: the flags of the road (both methods of eval, sim and optimize; see :func:`road_flat`)
ROAD_FLAGS = ("--road", "--road-class", "--speed", "--road-param")


def _road_rows() -> list[ParamSpec]:
    from .core.road import road_parameters

    out = []
    for p in road_parameters():
        kind, _, key = p.name[len("road."):].partition(".")
        if p.name == "road.type":
            flag, help_ = "--road", ("road type (road.type); default: the parameter file's, else paper "
                                     "(the spectral method: iso8608); --road-class alone implies iso8608")
        elif key == "road_class":
            flag, help_ = "--road-class", "ISO 8608 class A..H (road.iso8608.road_class; implies --road iso8608)"
        elif key == "speed":
            flag, help_ = "--speed", "vehicle speed over the road of road.type (road.<type>.speed) [m/s]"
        else:
            flag, help_ = "--road-param", ""
        out.append(ParamSpec(p.name, p.default, p.description, choices=p.choices,
                             nodes=("road_profile", "evaluator", "car_view"),
                             flag=flag, commands=_EPISODE, cli_default=None, flag_help=help_))
    return out


def _car_rows() -> list[ParamSpec]:
    """``vehicle.*`` (plant, evaluator), ``design.*`` (plant), ``lqr.*`` (controller, evaluator), the laws."""
    from .core.control import LAW_PARAMS, LAWS
    from .core.lqr import ACTUATOR_MODELS, DEFAULT_LOG_WEIGHTS, WEIGHT_GROUPS
    from .core.params import DESIGN_BOUNDS, DESIGN_NAMES, PAPER_DESIGNS, Design, Vehicle

    car = ("plant", "evaluator", "car_view")
    rows: list[ParamSpec] = []
    for k, val in Vehicle().as_dict().items():
        rule = RULES[f"vehicle.{k}"]
        rows.append(_core(f"vehicle.{k}", float(val), f"{rule.text} [{rule.unit}]", nodes=car))
    rows += _option_rows()
    rows += [_core(f"design.{n}", float(PAPER_DESIGNS[DEFAULT_DESIGN].as_dict()[n]),
                   Design.describe(n).replace("(", "[").replace(")", "]")
                   + f" (paper Table 2 bounds [{DESIGN_BOUNDS[n][0]:g}, {DESIGN_BOUNDS[n][1]:g}]: outside them a "
                   "design is evaluated and flagged)", nodes=("plant",))
             for n in DESIGN_NAMES]
    lqr_nodes = ("controller", "evaluator")
    rows += [ParamSpec(f"lqr.log_weight.{g}", float(DEFAULT_LOG_WEIGHTS[g]),
                       f"log10 of the LQR state weight of {g} (states {list(WEIGHT_GROUPS[g])}) [-]",
                       LOG_WEIGHT_RULE.lo, LOG_WEIGHT_RULE.hi, nodes=lqr_nodes)
             for g in WEIGHT_GROUPS]
    rows.append(_core("lqr.r", 1.0, "LQR control weight R = r I on forces in N [1/N^2]", nodes=lqr_nodes))
    rows.append(ParamSpec("lqr.actuator_model", "ideal", "what the LQR is designed on: the ideal actuator, or the "
                          "plant with the actuator's lag (vehicle.actuator_bandwidth_hz > 0; the gain then also "
                          "feeds back the delivered forces) [-]", choices=ACTUATOR_MODELS, nodes=lqr_nodes))
    rows.append(ParamSpec("law", "lqr", "control law of active episodes", choices=LAWS, nodes=("controller",),
                          flag="--controller", commands=(*_BATCH, "sim"), cli_default=None,
                          flag_help="control law of the active episode (implies --mode active; default lqr)"))
    rows += [ParamSpec(f"{law}.{q.name}", float(q.default), f"{law}: {q.description} [{q.unit}]", q.lo, q.hi,
                       nodes=("controller",), flag="--controller-param", commands=(*_BATCH, "sim"))
             for law, qs in LAW_PARAMS.items() for q in qs]
    return rows


def _option_rows() -> list[ParamSpec]:
    """The nonlinear car's elements (``vehicle.<option>``, :mod:`susp_ros.core.nonlinear`), every one off by
    default: the batch evaluator's and the plant's (which sends them to the other nodes with each reset),
    ``--car-option KEY=VALUE``."""
    from dataclasses import fields

    from .core.nonlinear import CarOptions

    out: list[ParamSpec] = []
    kw: dict[str, Any] = {"nodes": ("plant", "evaluator"), "flag": "--car-option",
                          "commands": ("eval", "optimize", "sim")}
    for f in fields(CarOptions):
        name = f"vehicle.{f.name}"
        if f.name == "tyre_liftoff":
            out.append(ParamSpec(name, False, "unilateral tyre: it pushes, never pulls, and a wheel that leaves "
                                 "the road flies until it lands", **kw))
        elif f.name.endswith(("_curve_front", "_curve_rear")):
            kind, _, axle = f.name.partition("_curve_")
            what = ("damper force per unit of the design's c against the extension rate (m/s; negative = bump)"
                    if kind == "damper" else "spring force per unit of the design's k against the extension (m)")
            out.append(ParamSpec(name, "", f"{axle} {kind} curve: CSV file of x, y points, the {what}, "
                                 "piecewise linear through (0, 0); empty = the linear element", **kw))
        else:
            rule = RULES[name]
            out.append(_core(name, float(f.default), f"{rule.text} [{rule.unit}]", **kw))  # type: ignore[arg-type]
    return out


def _node_rows() -> list[ParamSpec]:
    """The settings of the graph nodes and the evaluator."""
    rows: list[ParamSpec] = []
    plant, ctl, iso, road, ev = ("plant",), ("controller",), ("iso_metrics",), ("road_profile",), ("evaluator",)
    rows += [
        ParamSpec("rate", 1000.0, "plant integration rate 1/dt [Hz]", 10.0, 100000.0, positive=True, read_only=True,
                  nodes=plant),
        _core("duration", 10.0, "default episode duration when a goal gives 0 [s]", nodes=plant),
        ParamSpec("mode", "passive", "passive (no actuator) or active (actuator commands from the controller node)",
                  choices=("passive", "active"), nodes=plant, flag="--mode", commands=(*_BATCH, "sim"),
                  cli_default=None, flag_help="passive (no actuator) or active; default: from the design name, "
                                              "else passive"),
        ParamSpec("lockstep", True, "advance a step only when its inputs arrived (deterministic)", read_only=True,
                  nodes=plant),
        ParamSpec("realtime", False, "pace the clock against wall time (watch a run live)", nodes=plant,
                  flag="--realtime", commands=("sim",)),
        ParamSpec("rate_factor", 1.0, "sim seconds per wall second in realtime mode [-]", 0.01, 100.0,
                  positive=True, nodes=plant, flag="--rate-factor", commands=("sim",)),
        ParamSpec("input_timeout", 5.0, "max wall time to wait for a road sample or command [s]", 0.05, 600.0,
                  positive=True, nodes=plant),
        ParamSpec("reset_timeout", 10.0, "max wall time for the other nodes to answer a reset [s]", 0.1, 600.0,
                  positive=True, nodes=plant),
        ParamSpec("result_timeout", 20.0, "max wall time for iso_metrics to publish the result [s]", 0.1, 600.0,
                  positive=True, nodes=plant),
        ParamSpec("clock_period", 0.1, "sim time between /clock messages [s] (0.1: ten per sim second, the rate "
                  "gazebo_ros publishes at); the step dt gives one per step, waking every sim-time node at the "
                  "plant rate",
                  1e-6, 10.0, positive=True, nodes=plant),
        ParamSpec("feedback_period", 0.1, "sim time between action feedback messages [s]", 0.001, 100.0,
                  positive=True, nodes=plant),
        ParamSpec("qos_depth", 10000, "history depth of the lockstep topics [-]", 10, 1000000, read_only=True,
                  nodes=plant),
        ParamSpec("reset_nodes", ["road_profile", "controller", "iso_metrics"],
                  "nodes reset at each episode start (their /<name>/reset_episode services)", read_only=True,
                  nodes=plant),
        ParamSpec("lookahead", 200, "road samples published ahead of the clock [steps]", 1, 100000, nodes=road),
        ParamSpec("qos_depth", 10000, "history depth of /road_input [-]", 10, 1000000, read_only=True, nodes=road),
        ParamSpec("rate", 1000.0, "rate at which the force is recomputed [Hz]; must divide the plant rate", 1.0,
                  100000.0, positive=True, nodes=ctl),
        ParamSpec("force_limit", 0.0, "actuator force limit per corner [N]; 0 = unlimited", 0.0, 1e7, nodes=ctl),
        _qos_depth("the lockstep topics", ctl),
        ParamSpec("alpha", 10000.0, "penalty factor alpha of eq. 17 [m/s^2 per unit of g]", 0.0, 1e9,
                  nodes=iso + ev),
        ParamSpec("progress_period", 0.1, "sim time between progress messages [s]", 0.001, 100.0, positive=True,
                  nodes=iso),
        ParamSpec("block", 100, "samples accumulated per core update [-]", 1, 100000, nodes=iso),
        _qos_depth("/vehicle_state", iso),
        ParamSpec("flush_timeout", 1.0, "at an episode's end, max wall time to wait until every matched reliable "
                  "reader (recorder, topic echo) acknowledged this node's messages; 0 = do not wait [s]", 0.0, 60.0,
                  nodes=GRAPH_NODES),
        _core("duration", 10.0, "episode duration [s]", nodes=ev, flag="--duration", commands=(*_BATCH, "sim")),
        _core("rate", 1000.0, "plant rate [Hz]", nodes=ev, flag="--rate", commands=_BATCH),
        ParamSpec("controller_rate", 1000.0, "LQR update rate [Hz]; must divide the plant rate", 1.0, 100000.0,
                  positive=True, nodes=ev, flag="--controller-rate", commands=_BATCH, cli_default=None,
                  flag_help="control law update rate [Hz], dividing the plant rate; default: the plant rate"),
        ParamSpec("force_limit", 0.0, "actuator force limit [N]; 0 = unlimited", 0.0, 1e7, nodes=ev,
                  flag="--force-limit", commands=_BATCH, cli_default=None,
                  flag_help="actuator force limit [N]; default none"),
        ParamSpec("chunk", 128, "designs simulated together (memory vs speed) [-]", 1, 100000, nodes=ev),
        ParamSpec("dask_scheduler", "", "Dask scheduler that evaluates this node's batches, its designs spread over "
                  "the scheduler's workers (started with 'dask scheduler' and 'dask worker'; 'local[:N]' = a local "
                  "cluster of N processes); empty = evaluate in this node [tcp://HOST:PORT]", read_only=True,
                  nodes=ev),
    ]
    return rows


def _optimizer_rows() -> list[ParamSpec]:
    from .core.control import LAWS
    from .core.params import DESIGN_BOUNDS, DESIGN_NAMES
    from .optim.runner import METHODS

    opt = ("optimizer",)
    rows = [
        ParamSpec("method", "ga", "search method", choices=METHODS, nodes=opt, flag="--method",
                  commands=("optimize",)),
        ParamSpec("mode", "passive", "suspension evaluated: passive or active (LQR)", choices=("passive", "active"),
                  nodes=opt, flag="--mode", commands=("optimize",)),
        ParamSpec("seed", 0, "random seed; the same seed gives the same result [-]", 0, 2**31 - 1, nodes=opt,
                  flag="--seed", commands=("optimize",)),
        ParamSpec("budget", 2000, "maximum number of evaluations; default the paper's 40 x 50 [-]", 1, 10**9,
                  nodes=opt, flag="--budget", commands=("optimize",), cli_default=None,
                  flag_help="maximum evaluations (default: the paper's 2000 = 40 x 50; the demo uses its own 800)"),
        ParamSpec("pop_size", 0, "population (GA, NSGA-II) or chains (SA); 0 = the method's default [-]", 0, 100000,
                  nodes=opt, flag="--pop-size", commands=("optimize",)),
        ParamSpec("backend", "batch", "evaluation back-end", choices=("batch", "graph"), nodes=opt,
                  flag="--backend", commands=("optimize",)),
        ParamSpec("evaluators", ["evaluator"], "evaluator node names served at /<name>/evaluate (batch back-end)",
                  nodes=opt),
        ParamSpec("graphs", ["/"], "namespaces of the node graphs of the graph back-end, e.g. [/g0, /g1] "
                  "(/ = the root namespace); candidates are spread over them", nodes=opt),
        ParamSpec("evaluator_pattern", "", "discover evaluators: fnmatch pattern on the fully qualified node name "
                  "of nodes serving <node>/evaluate, e.g. *evaluator*; empty = use the evaluators list", nodes=opt,
                  flag="--evaluator-pattern", commands=("optimize",), cli_default="*evaluator*",
                  flag_help="with --evaluators 0: fnmatch pattern on the evaluators' fully qualified node names"),
        ParamSpec("min_evaluators", 1, "with evaluator_pattern: wait for this many evaluators before the run [-]",
                  1, 100000, nodes=opt, flag="--min-evaluators", commands=("optimize",),
                  flag_help="with --evaluators 0: wait for this many evaluator nodes before starting"),
        ParamSpec("discovery_timeout", 60.0, "with evaluator_pattern: max wait for min_evaluators [s]", 0.1,
                  86400.0, positive=True, nodes=opt, flag="--discovery-timeout", commands=("optimize",),
                  flag_help="with --evaluators 0: max wait for --min-evaluators [s]"),
        ParamSpec("with_lqr", False, "also optimise the LQR log10 weights (active mode)", nodes=opt,
                  flag="--with-lqr", commands=("optimize",)),
        ParamSpec("controller", "lqr", "control law of the active mode; a law other than lqr has its parameters "
                  "optimised with the design (bounds: core.control.OPT_BOUNDS)", choices=LAWS, nodes=opt,
                  flag="--controller", commands=("optimize",), cli_default=None,
                  flag_help="control law (implies --mode active); a law other than lqr has its parameters "
                            "optimised with the six design variables (bounds in docs/core.md)"),
        ParamSpec("trial_log", "", "JSON-lines trial log; empty = none", nodes=opt),
        ParamSpec("resume", False, "continue the run recorded in trial_log", nodes=opt),
        ParamSpec("result_file", "", "where the JSON summary is written; empty = none", nodes=opt),
        ParamSpec("episode_duration", 10.0, "episode duration for the graph back-end [s]", 0.001, 3600.0,
                  positive=True, nodes=opt, flag="--duration", commands=("optimize",),
                  flag_help="episode duration [s] (both back-ends)"),
        ParamSpec("eval_timeout", 60.0, "max wall time for one batch or graph episode [s]", 0.1, 86400.0,
                  positive=True, nodes=opt),
        ParamSpec("retries", 2, "extra attempts of a failed batch [-]", 0, 100, nodes=opt),
        ParamSpec("backend_timeout", 30.0, "at start-up, max wall time to wait for the back-end (batch: every "
                  "evaluator's /<name>/evaluate action; graph: the plant's /run_episode action and the parameter "
                  "services of the nodes it sets); then the node exits with code 1 naming what is missing [s]",
                  0.1, 86400.0, positive=True, nodes=opt),
        ParamSpec("exit_when_done", True, "shut the node down after the run", nodes=opt),
        ParamSpec("progress_subscribers", 0, "wait (max 10 s) for this many /optimizer/progress subscribers [-]",
                  0, 1000, nodes=opt),
    ]
    rows += [ParamSpec(f"bounds.{n}.{end}", float(DESIGN_BOUNDS[n][k]),
                       f"{end} bound of design variable {n} searched (default: the paper's Table 2) "
                       f"[{'N/m' if n.startswith('k') else 'N s/m'}]", 0.0, 1e10, positive=True, read_only=True,
                       nodes=opt)
             for n in DESIGN_NAMES for k, end in enumerate(("lower", "upper"))]
    return rows


def _bag_rows() -> list[ParamSpec]:
    from .bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE

    rec, ply = ("recorder",), ("player",)
    return [
        ParamSpec("topics", list(RECORDED_TOPICS), "topics to record, 'name' or 'name:pkg/msg/Type' [-]",
                  read_only=True, nodes=rec),
        ParamSpec("output_dir", "bags", "directory of the per-episode bags [path]", read_only=True, nodes=rec),
        ParamSpec("per_episode", True, "one bag per episode, episode_<id>.mcap [-]", read_only=True, nodes=rec),
        ParamSpec("output", "", "the bag file when per_episode is false; '' = output_dir/recording_<time>.mcap "
                  "[path]", read_only=True, nodes=rec),
        ParamSpec("chunk_size", DEFAULT_CHUNK_SIZE, "MCAP chunk size before compression [bytes]", 1024, 1 << 30,
                  read_only=True, nodes=rec),
        ParamSpec("compression", "zstd", "chunk compression [-]", read_only=True, choices=tuple(COMPRESSIONS),
                  nodes=rec),
        ParamSpec("close_delay", 1.0, "wait between an episode's result and closing its bag [s]", 0.0, 60.0,
                  nodes=rec),
        ParamSpec("idle_close", 30.0, "close an episode's bag after this long without messages, 0 = never [s]",
                  0.0, 86400.0, nodes=rec),
        ParamSpec("trial_params", "", "JSON object of flat episode parameters stored in each trial record [-]",
                  nodes=rec),
        ParamSpec("bag", "", "bag file (.mcap) or rosbag2 bag directory to play [path]", read_only=True, nodes=ply),
        ParamSpec("rate", 1.0, "playback speed factor [-]", 1e-3, 1e3, positive=True,
                  read_only=True, nodes=ply, flag="--rate", commands=_PLAY),
        ParamSpec("loop", False, "play again from the start at the end [-]",
                  read_only=True, nodes=ply, flag="--loop", commands=_PLAY),
        ParamSpec("start_offset", 0.0, "bag time skipped at the start [s]", 0.0, 1e9,
                  read_only=True, nodes=ply, flag="--start-offset", commands=_PLAY),
        ParamSpec("clock", 0.0, "publish /clock with the bag time at this rate, 0 = off [Hz]", 0.0, 1e4,
                  read_only=True, nodes=ply),
        ParamSpec("delay", 0.0, "wait before playing [s]", 0.0, 3600.0,
                  read_only=True, nodes=ply, flag="--delay", commands=_PLAY),
        ParamSpec("wait_for_subscribers", 0, "subscribers every topic needs before playing starts [-]", 0, 1000,
                  read_only=True, nodes=ply, flag="--wait-for-subscribers", commands=_PLAY),
        ParamSpec("wait_timeout", 10.0, "longest wait for those subscribers [s]", 0.0, 3600.0, read_only=True,
                  nodes=ply, flag="--wait-timeout", commands=_PLAY),
        ParamSpec("match_timeout", 2.0, "before the first message, longest wait until every subscriber shown in "
                  "the ROS graph has matched this player's publishers (0 = do not wait) [s]", 0.0, 3600.0,
                  read_only=True, nodes=ply),
        ParamSpec("ack_timeout", 5.0, "after the last message, longest wait for reliable subscribers to "
                  "acknowledge everything (0 = exit at once) [s]", 0.0, 3600.0,
                  read_only=True, nodes=ply, flag="--ack-timeout", commands=_PLAY),
        ParamSpec("topics", [""], "only these topics; [''] (the default) = every topic of the bag [-]",
                  read_only=True, nodes=ply),
    ]


def _view_rows() -> list[ParamSpec]:
    """The car_view node's drawing settings (its vehicle and road rows are the car's and the road's)."""
    view = ("car_view",)
    return [
        ParamSpec("rate", 50.0, "marker arrays per second of sim time [Hz]", 0.1, 10000.0, positive=True,
                  nodes=view),
        ParamSpec("force_scale", 1e-4, "arrow length per newton of actuator force [m/N]", 0.0, 1.0, nodes=view),
        ParamSpec("frame_id", "car", "frame of the markers, moving along the road with the car [-]", read_only=True,
                  nodes=view),
        ParamSpec("fixed_frame", "road", "fixed frame of /tf in which the car frame moves (x = speed t) [-]",
                  read_only=True, nodes=view),
        ParamSpec("road_behind", 15.0, "road drawn behind each wheel [m]", 0.0, 10000.0, nodes=view),
        ParamSpec("road_ahead", 4.0, "road drawn ahead of each wheel, as far as received [m]", 0.0, 10000.0,
                  nodes=view),
        ParamSpec("road_stride", 20, "one road point per this many road samples [-]", 1, 100000, nodes=view),
    ]


def _rclpy_rows() -> list[ParamSpec]:
    return [
        # declared by rclpy for every node (rclpy/time_source.py, rclpy/type_description_service.py): a
        # parameter dump holds them, so a file and -p may set them
        ParamSpec("use_sim_time", False, "take the node's clock from /clock (rclpy's time source)", nodes=NODES,
                  declared_by="rclpy"),
        ParamSpec("start_type_description_service", True, "start the ~/get_type_description service (rclpy)",
                  read_only=True, nodes=NODES, declared_by="rclpy"),
    ]


#: the table in sections, each with the nodes owning some of its rows: a node builds only its own
#: sections (the optimizer's and the bag nodes' import their modules' defaults)
_SECTIONS: tuple[tuple[tuple[str, ...], Callable[[], list[ParamSpec]]], ...] = (
    (("plant", "evaluator", "controller", "car_view"), _car_rows),
    (("road_profile", "evaluator", "car_view"), _road_rows),
    (GRAPH_NODES + ("evaluator",), _node_rows),
    (("optimizer",), _optimizer_rows),
    (("recorder", "player"), _bag_rows),
    (("car_view",), _view_rows),
    (NODES, _rclpy_rows),
)


@functools.cache
def _section(i: int) -> tuple[ParamSpec, ...]:
    return tuple(_SECTIONS[i][1]())


def table() -> tuple[ParamSpec, ...]:
    """Every parameter of every node, one row per (name, owners), in the README's order."""
    return tuple(s for i in range(len(_SECTIONS)) for s in _section(i))


def _rows_of(node: str, rows: Iterable[ParamSpec] | None) -> Iterable[ParamSpec]:
    if rows is not None:
        return rows
    return (s for i, (owners, _) in enumerate(_SECTIONS) if node in owners for s in _section(i))


def node_specs(node: str, rows: Iterable[ParamSpec] | None = None) -> list[ParamSpec]:
    """The rows ``node`` declares from the table (not those rclpy declares itself), in table order."""
    return [s for s in _rows_of(node, rows) if node in s.nodes and s.declared_by == "susp_ros"]


def extra_specs(node: str, rows: Iterable[ParamSpec] | None = None) -> list[ParamSpec]:
    """The rows of ``node`` that rclpy declares itself (``use_sim_time``, ``start_type_description_service``)."""
    return [s for s in _rows_of(node, rows) if node in s.nodes and s.declared_by != "susp_ros"]


def spec(node: str, name: str) -> ParamSpec:
    """The row of parameter ``name`` of ``node`` (KeyError if it has none)."""
    for s in _rows_of(node, None):
        if node in s.nodes and s.name == name:
            return s
    raise KeyError(f"node {node!r} has no parameter {name!r}")


def node_keys(rows: Iterable[ParamSpec] | None = None) -> frozenset[str]:
    """Every node-level key (not ``vehicle.*``, ``design.*``, ``lqr.*``, ``road.*``) of any node.

    A parameter file shared with the nodes may hold them; ``susp eval`` takes their values from its
    own flags (``law`` and ``<law>.*`` from ``--controller`` / ``--controller-param``).
    """
    return frozenset(s.name for s in (table() if rows is None else rows) if not s.name.startswith(_CORE_PREFIXES))


def lqr_groups(flat: Mapping[str, Any]) -> dict[str, Any]:
    """The ``lqr.log_weight.<group>`` values of a flat mapping, by group (a file's or a node's)."""
    p = "lqr.log_weight."
    return {k[len(p):]: v for k, v in flat.items() if k.startswith(p)}


def law_values(flat: Mapping[str, Any], law: str) -> dict[str, float]:
    """The ``<law>.<name>`` values of ``law`` present in a flat mapping (the controller node's parameters)."""
    from .core.control import LAW_PARAMS

    return {q.name: float(flat[f"{law}.{q.name}"]) for q in LAW_PARAMS[law] if f"{law}.{q.name}" in flat}


# --- the susp flags ----------------------------------------------------------------------------------------

def flag_rows(command: str, rows: Iterable[ParamSpec] | None = None) -> dict[str, list[ParamSpec]]:
    """The rows of each flag of ``command``, in table order (several rows may share one flag)."""
    out: dict[str, list[ParamSpec]] = {}
    for s in (table() if rows is None else rows):
        if s.flag and command in s.commands:
            out.setdefault(s.flag, []).append(s)
    return out


def _help(s: ParamSpec) -> str:
    text = s.flag_help or s.description
    default = s.default if s.cli_default == "<default>" else s.cli_default
    if default is not None and not isinstance(default, bool) and "default" not in text:
        text += f"; default {default:g}" if isinstance(default, float) else f"; default {default}"
    return text.replace("%", "%%")


def add_flags(p: argparse.ArgumentParser, command: str, *, only: Iterable[str] | None = None,
              rows: Iterable[ParamSpec] | None = None) -> None:
    """Add the flags of ``command`` (all, or those in ``only``) from the table to parser ``p``.

    Type, choices, default and help come from the row; a bool is a switch; ``--road-param`` and
    ``--controller-param`` (many rows each) take repeatable ``KEY=VALUE``.
    """
    keep = None if only is None else set(only)
    for flag, same in flag_rows(command, rows).items():
        if keep is not None and flag not in keep:
            continue
        s = same[0]
        dest = flag.lstrip("-").replace("-", "_")
        if flag == "--car-option":
            p.add_argument(flag, action="append", default=[], metavar="KEY=VALUE", dest=dest,
                           help=f"an element of the nonlinear car, vehicle.KEY (e.g. tyre_liftoff=true, "
                                f"bump_stop_k_front=50000; may repeat; {len(same)} keys with units in the README's "
                                "parameter table; default every element off: the linear car)")
            continue
        if flag in ("--road-param", "--controller-param"):
            family = "road.<type>.KEY" if flag == "--road-param" else "<law>.KEY"
            ex = next(r for r in same if isinstance(r.default, float))
            p.add_argument(flag, action="append", default=[], metavar="KEY=VALUE", dest=dest,
                           help=f"a parameter {family} of the {'road' if flag == '--road-param' else 'law'}, "
                                f"e.g. {ex.name.rsplit('.', 1)[1]}={ex.default:g} (may repeat; {len(same)} keys "
                                f"with units in the README's parameter table)")
            continue
        default = s.default if s.cli_default == "<default>" else s.cli_default
        if isinstance(s.default, bool):
            p.add_argument(flag, action="store_true", default=bool(default), dest=dest, help=_help(s))
        elif isinstance(s.default, int | float):
            p.add_argument(flag, type=type(s.default), default=default, dest=dest, help=_help(s))
        else:
            p.add_argument(flag, default=default, choices=s.choices, dest=dest, help=_help(s))


# --- the README's table ------------------------------------------------------------------------------------

README_BEGIN = "<!-- parameter table: generated by susp_ros.parameters.markdown_table(); do not edit -->"
README_END = "<!-- end of the parameter table -->"


def _cell(v: Any) -> str:
    if isinstance(v, bool):
        text = "true" if v else "false"
    elif isinstance(v, float):
        text = f"{v:g}"
    elif isinstance(v, list):
        text = "[" + ", ".join(map(str, v)) + "]"
    else:
        text = str(v) if v != "" else "''"
    return text.replace("|", "\\|")


def markdown_table(rows: Iterable[ParamSpec] | None = None) -> str:
    """The README's parameter table: one line per row of :func:`table`."""
    lines = ["| parameter | type | default | rule and unit | nodes | `susp` flag | description |",
             "|---|---|---|---|---|---|---|"]
    for s in (table() if rows is None else rows):
        flag = f"`{s.flag}` ({', '.join(s.commands)})" if s.flag else ""
        nodes = "every node (rclpy)" if s.declared_by == "rclpy" else ", ".join(s.nodes)
        ro = " (read-only)" if s.read_only else ""
        rule = s.describe_rule().replace("|", "\\|")
        lines.append(f"| `{s.name}` | {s.type_name} | {_cell(s.default)} | {rule} | {nodes}"
                     f" | {flag} | {_cell(s.description)}{ro} |")
    return "\n".join(lines)


def readme_section(rows: Iterable[ParamSpec] | None = None) -> str:
    """The generated part of the README, markers included."""
    return f"{README_BEGIN}\n{markdown_table(rows)}\n{README_END}"


def replace_readme_section(text: str) -> str:
    """``text`` (the README) with its parameter table replaced by the generated one."""
    i, j = text.find(README_BEGIN), text.find(README_END)
    if i < 0 or j < i:
        raise ConfigError("the README has no parameter table markers")
    return text[:i] + readme_section() + text[j + len(README_END):]


if __name__ == "__main__":  # python -m susp_ros.parameters README.md: regenerate the README's table
    import sys
    from pathlib import Path

    for arg in sys.argv[1:]:
        path = Path(arg)
        path.write_text(replace_readme_section(path.read_text()))
