"""Start the node graph as separate processes and drive episodes through it.

:class:`Graph` does here what ``launch/sim.launch.py`` does on a ROS 2
install: it starts ``road_profile``, ``plant``, ``controller`` and
``iso_metrics`` (and optionally a ``recorder``) as separate processes with the
installed YAML parameter files, each with ``use_sim_time``.  A small client
node in this process calls the plant's ``run_episode`` action and the
nodes' parameter services.  Everything stops on exit, Ctrl-C included.

With ``namespace="/g0"`` every node runs in that namespace (``/g0/plant``,
``/g0/vehicle_state``, ``/g0/run_episode``) and the graph's clock is
``/g0/clock``, so several graphs run side by side in one ROS domain.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .config import config_dir
from .core.params import Design
from .dds import NODE_NAME_UNKNOWN
from .errors import GraphError, SuspError
from .rosenv import NodeProcess, discovery_defaults, namespace_args, normalize_namespace, ros_env
from .topics import (
    EPISODE_ACTION,
    GRAPH_NODES,
    RECORDED_TOPICS,
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_MARKERS,
    TOPIC_RESULT,
    TOPIC_ROAD,
    TOPIC_STATE,
    VIEW_NODE,
    reset_service_name,
)

__all__ = ["Graph", "GRAPH_NODES", "design_params_file", "run_episodes_parallel"]

#: niceness of the nodes off the lockstep critical path (iso_metrics reads the state from a deep
#: reader queue; road_profile publishes ahead of the clock), so that on few cores the plant and
#: the controller get the CPU first when a message wakes them (bench/bench_graph.py)
BACKGROUND_NICE: dict[str, int] = {"iso_metrics": 5, "road_profile": 5}
#: niceness of the car_view node (not part of the lockstep; it skips states when it falls behind)
VIEW_NICE = 10


def design_params_file(design: Design, mode: str, path: Path,
                       extra: Mapping[str, Mapping[str, Any]] | None = None) -> Path:
    """Write a ROS parameter file giving ``design`` and ``mode`` to the plant (their one owner).

    Sections are ``/**/<node>``: they apply to the node in any namespace (a graph in /g0 too).
    """
    import yaml

    data: dict[str, Any] = {"/**/plant": {"ros__parameters": {"design": design.as_dict(), "mode": mode}}}
    for node, params in (extra or {}).items():
        data.setdefault(f"/**/{node}", {"ros__parameters": {}})["ros__parameters"].update(params)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


class Graph:
    """The running node graph plus an in-process client.

    Parameters
    ----------
    params_files : extra YAML parameter files (after the installed defaults)
    domain_id : ROS_DOMAIN_ID for every process (default: this process's)
    log_dir : where each node's output goes (default: a temporary directory)
    record_dir : if given, also start a ``recorder`` writing one MCAP bag per episode there
    nodes : which graph nodes to start
    controller_cmd : a command line started in place of the ``controller`` node (a
        third-party controller, see docs/controller_contract.md); it gets no parameter files
    composed : run the four graph nodes in one ``graph_container`` process (ROS 2 composition;
        the same node names, parameters and topics) instead of one process each
    namespace : ROS namespace of every node of this graph ("" = the root), e.g. "/g0"
    view : also start the ``car_view`` node (markers on ``car_markers``; recorded with ``record_dir``).
        It is not part of the lockstep: nothing waits for it, and its exit fails no episode
    """

    def __init__(self, params_files: Sequence[str | Path] = (), domain_id: int | None = None,
                 log_dir: str | Path | None = None, record_dir: str | Path | None = None,
                 nodes: Sequence[str] = GRAPH_NODES, controller_cmd: Sequence[str] | None = None,
                 composed: bool = False, namespace: str = "", view: bool = False) -> None:
        self.namespace = normalize_namespace(namespace)
        self.controller_cmd = list(controller_cmd) if controller_cmd else None
        if composed and (set(nodes) != set(GRAPH_NODES) or self.controller_cmd):
            raise GraphError("composed runs the four graph nodes together: no node subset, no own controller")
        self.composed = composed
        self.env = ros_env(domain_id)
        os.environ["ROS_DOMAIN_ID"] = self.env["ROS_DOMAIN_ID"]
        discovery_defaults(os.environ)
        self._tmp = tempfile.TemporaryDirectory(prefix="susp_graph_")
        self.log_dir = Path(log_dir or self._tmp.name)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        cfg = config_dir()
        defaults = [cfg / n for n in ("vehicle.yaml", "road_paper.yaml", "lqr.yaml", "sim.yaml")]
        self.params_files = [str(p) for p in defaults if p.exists()] + [str(p) for p in params_files]
        self.node_names = list(nodes)
        self.record_dir = Path(record_dir) if record_dir else None
        self.view = bool(view)
        self.procs: dict[str, NodeProcess] = {}
        self._node: Any = None
        self._client: Any = None  # nodes.clients.EpisodeClient: the episode action and parameter services
        self._action: Any = None
        self._rclpy_owned = False

    # ----------------------------------------------------------- lifecycle
    def __enter__(self) -> Graph:
        try:
            self.start()
        except BaseException:  # Ctrl-C or a failure during start-up: leave nothing running
            self.stop()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _args(self, extra: Sequence[str] = ()) -> list[str]:
        args = ["--ros-args"]
        for f in self.params_files:
            args += ["--params-file", f]
        return args + namespace_args(self.namespace) + list(extra)

    def name(self, relative: str) -> str:
        """Fully qualified name of a topic, service, action or node of this graph (``"plant"`` -> ``/g0/plant``)."""
        return f"{self.namespace}/{relative.lstrip('/')}"

    def recorder_params(self) -> dict[str, Any]:
        """Parameters of the recorder this graph starts with ``record_dir`` (as ``launch/sim.launch.py`` does)."""
        return {"output_dir": str(self.record_dir), "use_sim_time": True}

    def start(self, timeout: float = 30.0) -> None:
        """Start every process and wait until the episode action and every node's reset service are there."""
        import rclpy

        from .nodes.clients import EpisodeClient

        if self.record_dir is not None:  # the recorder first, so every publisher finds it
            self.record_dir.mkdir(parents=True, exist_ok=True)
            # the recorder's topics are absolute; in a namespaced graph they are remapped into the
            # namespace, and the bags keep the canonical names (/vehicle_state, ...)
            remaps = [a for t in RECORDED_TOPICS if self.namespace and t != TOPIC_CLOCK
                      for a in ("-r", f"{t}:={self.namespace}{t}")]
            rec = [a for k, v in self.recorder_params().items()
                   for a in ("-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}")]
            self.procs["recorder"] = NodeProcess("recorder", ["--ros-args", *rec, *namespace_args(self.namespace),
                                                              *remaps], self.env, self.log_dir / "recorder.log")
        if self.composed:
            self.procs["graph_container"] = NodeProcess("graph_container", self._args(), self.env,
                                                        self.log_dir / "graph_container.log")
        for name in ([] if self.composed else self.node_names):
            if name == "controller" and self.controller_cmd:
                self.procs[name] = NodeProcess(name, ["--ros-args", "-p", "use_sim_time:=true",
                                                      *namespace_args(self.namespace)], self.env,
                                               self.log_dir / f"{name}.log", argv=self.controller_cmd)
                continue
            # every node starts at full priority (iso_metrics, with the ISO filters' scipy.signal, has the
            # longest start-up); the background ones are reniced once the graph is up (_renice_background)
            self.procs[name] = NodeProcess(name, self._args(), self.env, self.log_dir / f"{name}.log")
        if self.view:
            # lowest priority of all: on few cores the lockstep nodes get the CPU first (bench_graph.py --view)
            self.procs[VIEW_NODE] = NodeProcess(VIEW_NODE, self._args(), self.env, self.log_dir / f"{VIEW_NODE}.log",
                                                nice=VIEW_NICE)
        if not rclpy.ok():
            rclpy.init()
            self._rclpy_owned = True
        self._node = rclpy.create_node(f"susp_client_{os.getpid()}_{id(self) % 100000}")
        self._client = EpisodeClient(self._node, self.namespace, wait=self._wait)
        self._action = self._client.action
        # up = the plant's action and every other node's reset service (the plant resets them at an
        # episode's start, bounded by its reset_timeout; start-up is bounded by ``timeout`` here)
        from susp_interfaces.srv import ResetEpisode

        resets = {n: self._node.create_client(ResetEpisode, self.name(reset_service_name(n)))
                  for n in self.node_names if n != "plant"}
        t0 = time.monotonic()
        try:
            while not (self._action.server_is_ready() and all(c.service_is_ready() for c in resets.values())):
                self._check_alive()
                if time.monotonic() - t0 > timeout:
                    missing = ([] if self._action.server_is_ready()
                               else [f"the plant's {self.name(EPISODE_ACTION)} action"]) + [
                        self.name(reset_service_name(n)) for n, c in resets.items() if not c.service_is_ready()]
                    raise GraphError(f"{', '.join(missing)} did not appear within {timeout} s "
                                     f"(logs in {self.log_dir})")
                rclpy.spin_once(self._node, timeout_sec=0.02)
        finally:
            for c in resets.values():
                self._node.destroy_client(c)
        self._renice_background()
        if self.record_dir is not None:
            self._wait_recorder(timeout - (time.monotonic() - t0))
        else:
            self._settle_outside_readers()

    def _renice_background(self) -> None:
        """Lower the priority of every thread of the :data:`BACKGROUND_NICE` nodes (Linux nice is per thread)."""
        for name, inc in BACKGROUND_NICE.items():
            proc = self.procs.get(name)
            if proc is None or not inc:
                continue
            try:
                tids = [int(t) for t in os.listdir(f"/proc/{proc.pid}/task")]
            except OSError:  # not Linux, or the process is gone (_check_alive reports that)
                continue
            for tid in tids:
                with contextlib.suppress(OSError):
                    os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + inc))

    def _outside_readers(self) -> list[str]:
        """Nodes outside this graph (``ros2 topic echo``, a recorder started by hand) reading its topics."""
        ours = {*self.node_names, self._node.get_name()}
        return sorted({r.node_name for t in (TOPIC_STATE, TOPIC_CLOCK, TOPIC_ROAD, TOPIC_COMMAND, TOPIC_RESULT)
                       for r in self._node.get_subscriptions_info_by_topic(self.name(t))
                       if r.node_name not in ours})

    def _settle_outside_readers(self, grace: float = 0.5) -> None:
        """Give the nodes ``grace`` s to discover readers that were there before them, if there are any.

        Before an episode the plant and road nodes wait until they matched every
        reader they have discovered (:func:`susp_ros.dds.unmatched`); what no node can
        see from outside is whether they have discovered an older reader yet.  So
        only when this client sees such a reader does start-up wait (participants
        announce every 0.25 s with config/fastdds_discovery.xml); with none, it
        does not wait at all.
        """
        import rclpy

        t1 = time.monotonic()
        readers = self._outside_readers()
        # a reader whose endpoint DDS has announced before its node's name arrived is listed under
        # rmw's placeholder name: usually one of this graph's nodes, a moment later
        while readers == [NODE_NAME_UNKNOWN] and time.monotonic() - t1 < grace:
            rclpy.spin_once(self._node, timeout_sec=0.02)
            readers = self._outside_readers()
        if not readers:
            return
        while time.monotonic() - t1 < grace:
            rclpy.spin_once(self._node, timeout_sec=0.05)

    def _wait_recorder(self, timeout: float) -> None:
        import rclpy

        t0 = time.monotonic()
        while time.monotonic() - t0 < max(timeout, 1.0):
            self._check_alive()
            ready = True
            for topic, pub in ((self.name(TOPIC_STATE), "plant"), (self.name(TOPIC_ROAD), "road_profile"),
                               (self.name(TOPIC_CLOCK), "plant"), (self.name(TOPIC_COMMAND), "controller"),
                               (self.name(TOPIC_MARKERS), VIEW_NODE)):
                if pub not in self.node_names and not (pub == VIEW_NODE and self.view):
                    continue
                subs = self._node.get_subscriptions_info_by_topic(topic)
                pubs = self._node.get_publishers_info_by_topic(topic)
                ready &= any(x.node_name == "recorder" for x in subs) and any(x.node_name == pub for x in pubs)
            if ready:
                # the nodes discover the recorder as this client did; give DDS a moment to match,
                # then the plant and road nodes check their own matches before each episode
                t1 = time.monotonic()
                while time.monotonic() - t1 < 1.0:
                    rclpy.spin_once(self._node, timeout_sec=0.1)
                return
            rclpy.spin_once(self._node, timeout_sec=0.1)
        raise GraphError(f"the recorder did not subscribe within {timeout:.0f} s "
                         f"(log: {self.log_dir / 'recorder.log'})")

    def _check_alive(self) -> None:
        for name, p in self.procs.items():
            if name == VIEW_NODE:  # not part of the lockstep: its exit fails no episode (its log says why)
                continue
            if not p.alive():
                log = self.log_dir / f"{name}.log"
                tail = log.read_text(errors="replace").strip().splitlines()[-5:] if log.exists() else []
                raise GraphError(f"node {name!r} exited with code {p.proc.returncode}: " + " | ".join(tail))

    def stop(self, timeout: float = 5.0) -> dict[str, int | None]:
        """SIGINT every process (SIGKILL after ``timeout``); return their exit codes."""
        codes = {}
        last = getattr(self, "_last_episode", None)
        if "recorder" in self.procs and last is not None and self.record_dir is not None:
            from .bag.process import wait_for_bag
            with contextlib.suppress(SuspError):  # the recorder closes a bag when it has the episode's result
                wait_for_bag(self.record_dir / f"episode_{last}.mcap", timeout=15.0)
        for name in reversed(list(self.procs)):
            codes[name] = self.procs[name].stop(timeout)
        self.procs.clear()
        if self._node is not None:
            import rclpy
            self._client = self._action = None
            self._node.destroy_node()
            self._node = None
            if self._rclpy_owned:
                rclpy.try_shutdown()
        self._tmp.cleanup()
        return codes

    # -------------------------------------------------------------- episodes
    def run_episode(self, episode_id: int, duration: float = 0.0, timeout: float = 600.0,
                    feedback: Callable[[Any], None] | None = None) -> dict[str, Any]:
        """Run one episode through the action; return the result dict (``susp eval`` keys).

        Raises
        ------
        GraphError
            If the goal is not accepted within 30 s or rejected, or no result arrives within
            ``timeout`` (the result of a failed episode is returned, with ``error`` set).
        """
        self._last_episode = int(episode_id)
        return self._client.run_episode(episode_id, duration, timeout, accept_timeout=30.0, feedback=feedback)

    def send_episode(self, episode_id: int, duration: float = 0.0) -> Any:
        """Send an episode goal without waiting (see :func:`run_episodes_parallel`); return the goal future."""
        self._last_episode = int(episode_id)
        return self._client.send_episode(episode_id, duration)

    def _wait(self, fut: Any, timeout: float) -> bool:
        """Spin the client node until ``fut`` is done (True) or ``timeout`` passed; raise if a node died."""
        import rclpy

        t0 = time.monotonic()
        while fut is None or not fut.done():
            left = timeout - (time.monotonic() - t0)
            if left <= 0:
                return fut is not None and fut.done()
            rclpy.spin_once(self._node, timeout_sec=min(0.05, left))
            self._check_alive()
        return True

    def _spin_until(self, fut: Any, timeout: float, what: str) -> None:
        """:meth:`_wait`, raising GraphError(``what``) on the timeout."""
        if not self._wait(fut, timeout):
            raise GraphError(what)

    # ------------------------------------------------------------ parameters
    def set_parameters(self, node: str, values: Mapping[str, Any], timeout: float = 20.0) -> list[tuple[bool, str]]:
        """Set parameters of a running node through its parameter service.

        Returns one (successful, reason) per parameter, in order.
        """
        return self._client.set_parameters(node, values, timeout)

    def set_design(self, design: Design, mode: str | None = None) -> None:
        """Set the design (and the mode) on the plant, their one owner; the next episode uses them."""
        vals: dict[str, Any] = {f"design.{k}": float(v) for k, v in design.as_dict().items()}
        if mode is not None:
            vals["mode"] = mode
        self._client.set_checked("plant", vals)


def run_episodes_parallel(jobs: Sequence[tuple[Graph, int, float]], timeout: float = 600.0) -> list[dict[str, Any]]:
    """Run one episode on each of several graphs (``(graph, episode_id, duration)``) at the same time.

    Returns the result dicts in the order of ``jobs``.

    Raises
    ------
    GraphError
        If a goal is rejected or not every result arrives within ``timeout``.
    """
    from rclpy.executors import SingleThreadedExecutor

    from .nodes.convert import result_from_msg

    ex = SingleThreadedExecutor()
    nodes = list({id(g): g._node for g, _, _ in jobs}.values())
    for n in nodes:
        ex.add_node(n)
    try:
        goals = [g.send_episode(eid, dur) for g, eid, dur in jobs]
        results: list[Any] = [None] * len(jobs)
        t0 = time.monotonic()
        while any(r is None or not r.done() for r in results):
            if time.monotonic() - t0 > timeout:
                raise GraphError(f"episodes did not finish within {timeout} s")
            ex.spin_once(timeout_sec=0.05)
            for i, gf in enumerate(goals):
                if results[i] is None and gf.done():
                    if not gf.result().accepted:
                        raise GraphError(f"graph {jobs[i][0].namespace or '/'} rejected episode {jobs[i][1]}")
                    results[i] = gf.result().get_result_async()
            for g, _, _ in jobs:
                g._check_alive()
        return [result_from_msg(r.result().result.result) for r in results]
    finally:
        for n in nodes:
            ex.remove_node(n)
