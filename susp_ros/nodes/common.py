"""What every susp_ros node shares: parameter schemas, QoS, topic names, main().

Parameters
----------
Each node declares its parameters from :class:`ParamSpec` lists with a
``ParameterDescriptor`` (description with unit, ``FloatingPointRange`` /
``IntegerRange``, read-only flag).  An on-set callback rejects NaN, inf,
non-positive and out-of-range values with a reason; accepted changes are
stored by ROS and *latched* by the node at the start of the next episode
(:meth:`SuspNode.snapshot`), never in the middle of one.

QoS
---
* Lockstep topics (``/road_input``, ``/vehicle_state``, ``/actuator_command``):
  reliable, volatile, keep-last with a depth of a whole 10 s episode at 1 kHz
  (``qos_depth``, default 10000), so neither a slow subscriber (the metrics
  node, a recorder, ``ros2 topic echo``) loses a sample nor does the writer
  block the loop.  ``ros2 topic echo`` and a recorder subscribe with matching
  (reliable or best-effort) QoS.
* ``/clock`` (``clock_qos``): reliable, volatile, keep-last ``qos_depth`` like the
  lockstep topics, so that a slow recorder gets every clock sample of an
  episode (a keep-last 10 writer dropped 30 to 935 of 1001 under load);
  rclpy's time source subscribes best-effort, which matches a reliable
  publisher.
* ``/episode_result`` (``result_qos``): reliable, transient-local, keep-last 1,
  so a client that subscribes after the episode gets the *latest* result
  (``ros2 topic echo /episode_result --once``; a deeper history replays the
  oldest first).  Every reader outside the graph acknowledged each result
  before the next episode starts (:func:`flush`), so nobody misses one.
* ``/iso_metrics/progress`` (``small_qos``): reliable, volatile, keep-last 10000
  (``progress_period`` can be as short as 1 ms; a slow recorder loses none).
  A deep keep-last history costs memory only as samples are kept, and a
  reliable keep-last writer never waits for a slow reader.
* ``/optimizer/progress``: reliable, transient-local, keep-last 1000 (a late client sees the whole run).
"""
from __future__ import annotations

import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..errors import ConfigError, SuspError
from ..core.lqr import DEFAULT_LOG_WEIGHTS, WEIGHT_GROUPS
from ..core.params import DESIGN_BOUNDS, DESIGN_NAMES, Design, Vehicle, load_params_file
from ..core.params import yaml_loader
from ..core.road import road_parameters
from ..core.rules import LOG_WEIGHT_RULE, RULES
from ..core.rules import reason as core_reason
from ..rosenv import CLOCK_TOPIC, discovery_defaults, namespace_args, normalize_namespace

__all__ = [
    "TOPIC_CLOCK", "TOPIC_ROAD", "TOPIC_STATE", "TOPIC_COMMAND", "TOPIC_PROGRESS", "TOPIC_RESULT",
    "TOPIC_OPT_PROGRESS", "ParamSpec", "SuspNode", "lockstep_qos", "result_qos", "small_qos", "clock_qos",
    "progress_qos", "VEHICLE_SPECS", "DESIGN_SPECS", "LQR_SPECS", "run_node", "EPISODE_ACTION", "reset_service_name",
    "Lane", "unmatched", "wait_matched", "flush", "FLUSH_SPEC", "normalize_namespace", "namespace_args",
]

# Names are relative: they resolve in the node's namespace, so that a graph started with
# ``--ros-args -r __ns:=/g0`` has /g0/plant, /g0/vehicle_state, /g0/run_episode and several graphs
# run side by side in one domain.  /clock is the exception: rclpy's TimeSource (use_sim_time)
# subscribes to the absolute "/clock", so a namespaced graph remaps it for every node
# (``-r /clock:=/g0/clock``, :func:`susp_ros.rosenv.namespace_args`).
TOPIC_CLOCK = CLOCK_TOPIC
TOPIC_ROAD = "road_input"
TOPIC_STATE = "vehicle_state"
TOPIC_COMMAND = "actuator_command"
TOPIC_PROGRESS = "iso_metrics/progress"
TOPIC_RESULT = "episode_result"
TOPIC_OPT_PROGRESS = "optimizer/progress"
EPISODE_ACTION = "run_episode"


def reset_service_name(node_name: str) -> str:
    """Service through which the plant resets node ``node_name`` for an episode (in the plant's namespace)."""
    return f"{node_name}/reset_episode"


def lockstep_qos(depth: int = 10000) -> QoSProfile:
    """Reliable keep-last(depth) volatile: lossless for an episode, never blocking the loop."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def result_qos() -> QoSProfile:
    """Reliable transient-local keep-last(1): a late subscriber gets the latest result (only)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def clock_qos(depth: int = 10000) -> QoSProfile:
    """QoS of the ``/clock`` publisher: as :func:`lockstep_qos`, lossless for a 10 s episode at 1 kHz."""
    return lockstep_qos(depth)


def progress_qos() -> QoSProfile:
    """Reliable transient-local keep-last(1000): a client that subscribes late still sees the history."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def small_qos() -> QoSProfile:
    """Reliable keep-last(10000) volatile: topics of an episode that a slow recorder must not lose."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)


@dataclass(frozen=True)
class ParamSpec:
    """Schema of one ROS parameter.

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

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if self.core or self.name.startswith(_CORE_PREFIXES):
            # no descriptor range: rclpy would refuse with its own words before :meth:`check` runs,
            # and the core's words are the ones susp eval uses; the range is stated instead
            rule = RULES.get(self.name) or (LOG_WEIGHT_RULE if self.name.startswith("lqr.log_weight.") else None)
            d.type = _PARAM_TYPES.get(type(self.default), ParameterType.PARAMETER_NOT_SET)
            d.additional_constraints = (f"{rule.describe()} (susp_ros.core.rules)" if rule is not None
                                        else "checked by susp_ros.core.rules")
            return d
        if isinstance(self.default, bool):
            d.type = ParameterType.PARAMETER_BOOL
        elif isinstance(self.default, int):
            d.type = ParameterType.PARAMETER_INTEGER
            if self.lo is not None and self.hi is not None:
                d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)]
        elif isinstance(self.default, float):
            d.type = ParameterType.PARAMETER_DOUBLE
            if self.lo is not None and self.hi is not None:
                d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi),
                                                             step=0.0)]
        elif isinstance(self.default, str):
            d.type = ParameterType.PARAMETER_STRING
            if self.choices:
                d.additional_constraints = "one of: " + ", ".join(self.choices)
        elif isinstance(self.default, list):
            d.type = ParameterType.PARAMETER_STRING_ARRAY
        return d

    def check(self, value: Any) -> str | None:
        """Reason why ``value`` is not acceptable, or None.

        A parameter with a rule in the core (:data:`susp_ros.core.rules.RULES`, ``road.*``)
        is answered by the core's one validator, with the words ``susp eval`` uses.
        """
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f"{self.name} must be a bool, got {value!r}"
        if self.core or self.name.startswith(_CORE_PREFIXES):
            return core_reason(self.name, value)
        if isinstance(self.default, int | float):
            if isinstance(value, bool) or not isinstance(value, int | float):
                return f"{self.name} must be a number, got {value!r}"
            v = float(value)
            if not math.isfinite(v):
                return f"{self.name} must be finite, got {v!r}"
            if self.positive and v <= 0:
                return f"{self.name} must be positive, got {v!r}"
            if (self.lo is not None and v < self.lo) or (self.hi is not None and v > self.hi):
                return f"{self.name} = {v!r} is outside [{self.lo:g}, {self.hi:g}]"
            return None
        if isinstance(self.default, str) and self.choices and value not in self.choices:
            return f"{self.name} must be one of {', '.join(self.choices)}, got {value!r}"
        return None


def core_spec(name: str, default: Any, description: str, **kw: Any) -> ParamSpec:
    """A :class:`ParamSpec` whose range is the core rule's (:data:`~susp_ros.core.rules.RULES`)."""
    rule = RULES[name]
    return ParamSpec(name, default, description, rule.lo, rule.hi, positive=rule.lo_open and rule.lo == 0.0,
                     core=True, **kw)


_PARAM_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
                float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}

#: parameter families whose every member is validated by the core (the same words as ``susp eval``)
_CORE_PREFIXES = ("vehicle.", "design.", "lqr.", "road.")


def _vehicle_specs() -> list[ParamSpec]:
    v = Vehicle()
    out = []
    for k, val in v.as_dict().items():
        rule = RULES[f"vehicle.{k}"]
        out.append(core_spec(f"vehicle.{k}", float(val), f"{rule.text} [{rule.unit}]"))
    return out


VEHICLE_SPECS: list[ParamSpec] = _vehicle_specs()
DESIGN_SPECS: list[ParamSpec] = [
    core_spec(f"design.{n}", float(Design(98935, 615, 96861, 2460, 52310, 2281).as_dict()[n]),
              Design.describe(n).replace("(", "[").replace(")", "]")
              + f" (paper Table 2 bounds [{DESIGN_BOUNDS[n][0]:g}, {DESIGN_BOUNDS[n][1]:g}]: outside them a "
              "design is evaluated and flagged)")
    for n in DESIGN_NAMES
]
LQR_SPECS: list[ParamSpec] = [
    ParamSpec(f"lqr.log_weight.{g}", float(DEFAULT_LOG_WEIGHTS[g]),
              f"log10 of the LQR state weight of {g} (states {list(WEIGHT_GROUPS[g])}) [-]",
              LOG_WEIGHT_RULE.lo, LOG_WEIGHT_RULE.hi)
    for g in WEIGHT_GROUPS
] + [core_spec("lqr.r", 1.0, "LQR control weight R = r I on forces in N [1/N^2]")]
#: ``road.type`` and every ``road.<type>.<key>`` (the core's road registry; checked by its road_key_reason)
ROAD_SPECS: list[ParamSpec] = [ParamSpec(p.name, p.default, p.description, choices=p.choices)
                               for p in road_parameters()]


class _LaneGroup(CallbackGroup):
    """Callback group of the entities a :class:`Lane` serves: no executor ever runs them."""

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        return None


class Lane:
    """The fast path for a node's 1 kHz lockstep subscriptions, served by its own thread.

    rclpy's executor rebuilds its wait set from every entity of a node on each
    wake-up; with the parameter services, action server and clients of a full
    node, its Python overhead per callback is several times the cost of a plant
    step.  The lockstep subscriptions therefore belong to the node itself (so
    ``ros2 node info`` lists them, and a ``__node`` remap renames them with
    it) but sit in a callback group that executors skip
    (:meth:`CallbackGroup.can_execute` is False, which rclpy's executors
    honour), and this lane waits on them with one fixed ``rcl`` wait set, the
    pattern of rclpy's own ``wait_for_message``, then takes every queued message
    and calls the subscription's callback.  rclpy has no public wait-set API, so
    the lane uses ``rclpy_implementation.WaitSet`` and ``take_message`` (the
    calls ``rclpy.wait_for_message`` makes); this class is the one place that
    does.  Callbacks run in the lane's thread; the node guards shared state
    with :attr:`lock`.  Publishers need nothing special: the node's own
    publishers are thread-safe.
    """

    def __init__(self, node: Node) -> None:
        import threading

        self.node = node
        self.group = _LaneGroup()
        self.lock = threading.RLock()
        self._stop = threading.Event()
        self._subs: list[Any] = []
        self._gc: Any = None
        self._thread = threading.Thread(target=self._spin, name=f"{node.get_name()}_lane", daemon=True)

    def subscribe(self, msg_type: Any, topic: str, callback: Callable[[Any], None], qos: QoSProfile,
                  **kw: Any) -> Any:
        """Create a subscription of the node served by this lane (call before :meth:`start`)."""
        sub = self.node.create_subscription(msg_type, topic, callback, qos, callback_group=self.group, **kw)
        self._subs.append(sub)
        return sub

    def start(self) -> None:
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.guard_condition import GuardCondition
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        ctx = self.node.context
        self._gc = GuardCondition(None, None, context=ctx)
        try:
            ws = _rclpy.WaitSet(len(self._subs), 1, 0, 0, 0, 0, ctx.handle)
            while not self._stop.is_set() and ctx.ok():
                ws.clear_entities()
                for sub in self._subs:
                    ws.add_subscription(sub.handle)
                ws.add_guard_condition(self._gc.handle)
                ws.wait(100_000_000)  # 0.1 s: re-check stop / shutdown
                ready = ws.get_ready_entities("subscription")
                for sub in self._subs:
                    if sub.handle.pointer in ready:
                        while not self._stop.is_set():
                            with sub.handle:
                                info = sub.handle.take_message(sub.msg_type, sub.raw)
                            if info is None:
                                break
                            sub.callback(info[0])
        except (ExternalShutdownException, KeyboardInterrupt, RuntimeError):
            pass
        except Exception as exc:  # noqa: BLE001 - rcl errors at shutdown
            if ctx.ok() and not self._stop.is_set():
                self.node.get_logger().error(f"lockstep lane stopped: {type(exc).__name__}: {exc}")

    def destroy(self) -> None:
        """Stop the thread (before the node's entities are destroyed)."""
        self._stop.set()
        gc = self._gc
        if gc is not None:
            try:
                gc.trigger()
            except Exception:  # noqa: BLE001 - context already shut down
                pass
        if self._thread.is_alive():
            # the wait times out every 0.1 s and the guard condition wakes it at once; the node's
            # subscriptions must outlive the thread's last take, so wait for it (bounded, for a wedged rmw)
            self._thread.join(timeout=5.0)


class SuspNode(Node):
    """Node with declared, validated parameters and episode-latched snapshots."""

    def __init__(self, name: str, specs: Sequence[ParamSpec], **kw: Any) -> None:
        super().__init__(name, **kw)
        self._specs = {s.name: s for s in specs}
        for s in specs:
            self.declare_parameter(s.name, s.default, s.descriptor())
        bad = [r for s in specs if (r := s.check(self.get_parameter(s.name).value))]
        if bad:
            raise ConfigError(f"node {name}: {bad[0]}")
        self.add_on_set_parameters_callback(self._on_set)
        self._warned: dict[str, float] = {}
        self.lane: Lane | None = None

    def destroy_node(self) -> None:
        if self.lane is not None:
            self.lane.destroy()
            self.lane = None
        super().destroy_node()

    def _on_set(self, params: list[rclpy.parameter.Parameter]) -> SetParametersResult:
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            reason = spec.check(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def snapshot(self, prefix: str = "") -> dict[str, Any]:
        """Current values of every declared parameter starting with ``prefix``."""
        return {n: self.get_parameter(n).value for n in self._specs if n.startswith(prefix)}

    def vehicle(self) -> Vehicle:
        """The vehicle parameters as declared now."""
        return Vehicle(**{k[len("vehicle."):]: v for k, v in self.snapshot("vehicle.").items()})

    def design(self) -> Design:
        """The design parameters as declared now."""
        return Design(**{k[len("design."):]: v for k, v in self.snapshot("design.").items()})

    def warn_throttled(self, key: str, text: str, period: float = 2.0) -> None:
        """Log a warning at most once per ``period`` wall seconds per key."""
        import time
        now = time.monotonic()
        if now - self._warned.get(key, -1e9) >= period:
            self._warned[key] = now
            self.get_logger().warning(text)


def unmatched(node: Node, pubs: Sequence[tuple[Any, str]]) -> list[str]:
    """Topics whose publisher has not yet matched every subscriber the graph already shows.

    A reliable, volatile publisher never resends what it published before a
    subscriber matched, so a node waits until this is empty before an episode
    starts: a recorder or ``ros2 topic echo`` started first gets every message.
    """
    # the publisher's own (expanded and remapped) name: count_subscribers() does not remap
    return [t for pub, t in pubs if pub.get_subscription_count() < node.count_subscribers(pub.topic_name)]


#: the parameter of every episode node that bounds its end-of-episode flush
FLUSH_SPEC = ParamSpec(
    "flush_timeout", 1.0, "at an episode's end, max wall time to wait until every matched reliable reader "
    "(recorder, topic echo) acknowledged this node's messages; 0 = do not wait [s]", 0.0, 60.0)


#: nodes of the episode graph: by the time an episode ends they have consumed every message of it
#: that they need (the plant cannot finish without its inputs, iso_metrics not without every state)
GRAPH_READERS = frozenset({"plant", "controller", "iso_metrics", "road_profile"})


def flush(node: Any, pubs: Sequence[tuple[Any, str]], timeout: float, what: str = "") -> list[str]:
    """Wait (at most ``timeout`` wall seconds in all) until every matched reader acknowledged ``pubs``' messages.

    A node calls this when its part of an episode is over, before the episode
    is reported done, so that a recorder or ``ros2 topic echo`` has every
    message even if the node is stopped right afterwards (a reliable writer
    repairs lost samples only while it lives).  Topics read only by
    :data:`GRAPH_READERS` are skipped (acknowledgements come with the writer's
    next heartbeat, up to 0.1 s with config/fastdds_discovery.xml).  Returns
    the topics not acknowledged in time (a stalled subscriber) and warns about them.
    """
    import time

    from rclpy.duration import Duration

    if timeout <= 0:
        return []
    end = time.monotonic() + timeout
    late = []
    for pub, topic in pubs:
        try:
            readers = node.get_subscriptions_info_by_topic(pub.topic_name)
        except Exception:  # noqa: BLE001 - shutting down
            return late
        if all(r.node_name in GRAPH_READERS for r in readers):
            continue
        left = end - time.monotonic()
        try:
            ok = left > 0 and pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        except Exception:  # noqa: BLE001 - shutting down
            return late
        if not ok:
            late.append(topic)
    if late:
        node.get_logger().warning(f"{what}{', '.join(late)}: not acknowledged by every matched subscriber within "
                                  f"{timeout:g} s (a stalled subscriber?); going on")
    return late


def wait_matched(node: Node, pubs: Sequence[tuple[Any, str]], timeout: float = 3.0) -> None:
    """Block (at most ``timeout`` s) until :func:`unmatched` is empty; matching runs in DDS threads."""
    import time

    t0 = time.monotonic()
    while unmatched(node, pubs) and time.monotonic() - t0 < timeout:
        time.sleep(0.01)


def _params_files(argv: Sequence[str]) -> list[str]:
    files = []
    for i, a in enumerate(argv):
        if a == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
    return files


def _ros_args_scopes(argv: Sequence[str]) -> list[str]:
    """The arguments inside ``--ros-args ... [--]`` scopes (where rcl reads ``-p`` and ``-r``)."""
    out: list[str] = []
    inside = False
    for a in argv:
        if a == "--ros-args":
            inside = True
        elif a == "--":
            inside = False
        elif inside:
            out.append(a)
    return out


def _param_overrides(argv: Sequence[str], node_name: str) -> list[tuple[str, str]]:
    """``(name, value text)`` of every ``-p`` / ``--param`` override that applies to ``node_name``.

    rcl's forms are ``-p name:=value`` and ``-p node:name:=value`` (for one
    node only); a ``-r __node:=other`` rename makes ``other`` the node's name.

    Raises
    ------
    ConfigError
        For a ``-p`` without ``name:=value``.
    """
    ros = _ros_args_scopes(argv)
    names = {node_name}
    for i, a in enumerate(ros[:-1]):
        if a in ("-r", "--remap") and ros[i + 1].startswith(("__node:=", "__name:=")):
            names.add(ros[i + 1].split(":=", 1)[1])
    out = []
    for i, a in enumerate(ros):
        if a not in ("-p", "--param"):
            continue
        rule = ros[i + 1] if i + 1 < len(ros) else ""
        if ":=" not in rule or not rule.split(":=", 1)[0]:
            raise ConfigError(f"bad {a} argument {rule!r}: expected {a} name:=value")
        key, text = rule.split(":=", 1)
        if ":" in key:
            node, key = key.split(":", 1)
            if node.lstrip("/") not in names:
                continue
        out.append((key, text))
    return out


def check_params_files(argv: Sequence[str], specs: Iterable[ParamSpec], node_name: str) -> None:
    """Validate ``--params-file`` and ``-p`` arguments before rclpy reads them.

    Sections for this node (``node_name``, ``/node_name`` or ``/**/node_name``, the node in any
    namespace, as the installed files write it) may only hold this node's parameters; shared
    ``/**`` sections may hold others'.  A
    ``-p name:=value`` override (its value read as YAML, as rcl does) must
    name a parameter of this node and satisfy its schema.

    Raises
    ------
    ConfigError
        Naming the file and, for an unknown key of this node or a bad value,
        the key; or naming the ``-p`` parameter and the reason.
    """
    import yaml

    by_name = {s.name: s for s in specs}
    for key, text in _param_overrides(argv, node_name):
        spec = by_name.get(key)
        if spec is None:
            if key != "use_sim_time":
                raise ConfigError(f"-p {key}:={text}: node {node_name!r} has no parameter {key!r}")
            continue
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
            raise ConfigError(f"-p {key}:={text}: {key} is a double parameter; write {float(value)!r}")
        if isinstance(spec.default, str) and not isinstance(value, str):
            raise ConfigError(f"-p {key}:={text}: {key} is a string parameter, got {type(value).__name__} "
                              f"{value!r} (YAML-quote it)")
        if (reason := spec.check(value)):
            raise ConfigError(f"-p {key}:={text}: {reason}")
    for f in _params_files(argv):
        load_params_file(f)  # raises ConfigError naming the file
        with open(f) as fh:
            data = yaml.load(fh, Loader=yaml_loader())  # noqa: S506 - SafeLoader reading 1e5 as rcl does
        for section, body in data.items():
            own = section in (node_name, "/" + node_name, "/**/" + node_name)
            if not own and section not in ("/**", "**"):
                continue
            flat = _flatten(body["ros__parameters"])
            for k, v in flat.items():
                spec = by_name.get(k)
                if spec is None:
                    if own and k != "use_sim_time":
                        raise ConfigError(f"parameter file {f!r}: unknown key {k!r} for node {node_name!r}")
                    continue
                if (reason := spec.check(v)):
                    raise ConfigError(f"parameter file {f!r}: key {k!r}: {reason}")


def _flatten(m: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in (m or {}).items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def run_node(factory: Callable[[], Node], specs: Iterable[ParamSpec], node_name: str,
             args: Sequence[str] | None = None, executor_factory: Callable[[], Any] | None = None,
             spin: Callable[[Any], int] | None = None) -> int:
    """Standard main(): validate params files, init, spin, clean shutdown (exit 0 on SIGINT/SIGTERM).

    ``spin(node) -> exit code`` replaces the default ``rclpy.spin`` for nodes that end by themselves.
    """
    argv = list(sys.argv if args is None else args)
    try:
        check_params_files(argv, list(specs), node_name)
    except SuspError as exc:
        print(f"{node_name}: error: {exc}", file=sys.stderr)
        return 2
    discovery_defaults(os.environ)
    stop = _StopSignals()
    rclpy.init(args=argv)  # rclpy's handlers chain to the ones _StopSignals installed
    node = None
    code = 0
    try:
        node = factory()
        if spin is not None:
            code = spin(node)
        elif executor_factory is None:
            rclpy.spin(node)
        else:
            ex = executor_factory()
            ex.add_node(node)
            ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SuspError as exc:
        print(f"{node_name}: error: {exc}", file=sys.stderr)
        return 2
    except ParameterException as exc:  # an override rclpy rejects that check_params_files let through
        print(f"{node_name}: error: bad parameter: {exc}", file=sys.stderr)
        return 2
    except Exception:
        # SIGINT shuts the context down from the signal handler; an executor that was between its
        # ok() check and building its wait set then fails with RCLError ("failed to initialize wait
        # set: the given context is not valid"), and a KeyboardInterrupt raised inside a callback
        # that rclpy's C++ calls (a /clock time-jump callback) comes out as pybind11's "Unable to
        # convert call argument" error before the context is shut down: that is the shutdown too
        if rclpy.ok() and not stop.received:
            raise
    finally:
        if node is not None:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - already shutting down
                pass
        rclpy.try_shutdown()
        stop.restore()
    return code


class _StopSignals:
    """Remember that SIGINT / SIGTERM arrived (then raise KeyboardInterrupt, as Python's default does).

    rclpy's signal handler shuts the context down from a separate thread and then calls the handler
    that was installed before ``rclpy.init``: this one, so the main thread knows a stop was asked for
    even before the context is invalid.
    """

    def __init__(self) -> None:
        self.received = False
        self._old: dict[int, Any] = {}
        if threading.current_thread() is not threading.main_thread():
            return  # signal handlers can only be set in the main thread (in-process tests)
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: Any) -> None:
        first = not self.received
        self.received = True
        if first:
            raise KeyboardInterrupt

    def restore(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()

