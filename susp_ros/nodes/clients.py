"""The client side of the two protocols other code drives: a graph's episode, an evaluator's batch.

:class:`EpisodeClient` is the one copy of how a node graph is driven from
outside: set parameters on its nodes through their parameter services (retried,
since the first response of a freshly discovered service can be lost while DDS
is still matching) and run an episode through the plant's ``run_episode``
action.  :class:`susp_ros.graph.Graph` (which spins its own client node) and the
``optimizer`` node's graph back-end (whose executor spins in another thread)
both use it; they differ only in how they wait for a future, which they pass in.

:class:`EvaluatorWorker` is an ``evaluator`` node seen as a
:class:`susp_ros.optim.scheduler.Worker`: ``submit`` sends an ``EvaluateDesigns``
goal to ``<node>/evaluate`` and returns a ticket that fills in as the goal is
accepted and answered.
"""
from __future__ import annotations

import fnmatch
import itertools
import threading
import time
from collections.abc import Callable, Collection, Mapping
from typing import Any

import numpy as np
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from susp_interfaces.action import EvaluateDesigns, RunEpisode
from susp_interfaces.msg import Design as DesignMsg

from ..core.params import DESIGN_NAMES
from ..errors import EvaluationError, GraphError, SuspError
from ..optim.scheduler import MonotonicClock, Scheduler, spread, wait_until
from ..topics import EPISODE_ACTION
from .convert import result_from_msg

__all__ = ["EpisodeClient", "EvaluatorWorker", "EvaluatorPool", "GraphPool", "Wait", "candidate_settings",
           "evaluate_goal", "wait_backend", "wait_future"]

#: ``wait(future, timeout) -> done``: block until the future is done or ``timeout`` s passed
#: (with ``None``, just let ``timeout`` pass while the node's callbacks run)
Wait = Callable[[Any, float], bool]


def wait_future(fut: Any, timeout: float) -> bool:
    """A :data:`Wait` for a thread that is not the executor's (the executor spins elsewhere)."""
    ev = threading.Event()
    if fut is not None:
        fut.add_done_callback(lambda _f: ev.set())
    return ev.wait(timeout) and fut.done()


class EpisodeClient:
    """Drives the graph in ``namespace`` from ``node``: parameters of its nodes, episodes of its plant.

    Parameters
    ----------
    node : the rclpy node that owns the clients
    namespace : the graph's namespace ("" = the root)
    wait : how to wait for a future (see :data:`Wait`)
    error : the error raised when the graph does not answer (GraphError; the optimizer's
        EvaluationError, which its session retries)
    callback_group : of every client (the optimizer's reentrant group)
    """

    def __init__(self, node: Any, namespace: str = "", *, wait: Wait, error: type[SuspError] = GraphError,
                 callback_group: Any = None) -> None:
        self.node, self.namespace, self._wait, self._error, self._cb = node, namespace, wait, error, callback_group
        self.action = ActionClient(node, RunEpisode, self.name(EPISODE_ACTION), callback_group=callback_group)
        self._params: dict[str, AsyncParameterClient] = {}

    def name(self, relative: str) -> str:
        """Fully qualified name of something of this graph (``"plant"`` -> ``/g0/plant``)."""
        return f"{self.namespace}/{relative.lstrip('/')}"

    def parameter_client(self, node: str) -> AsyncParameterClient:
        """The (cached) parameter-service client of graph node ``node``."""
        if node not in self._params:
            self._params[node] = AsyncParameterClient(self.node, self.name(node), callback_group=self._cb)
        return self._params[node]

    # ------------------------------------------------------------ parameters
    def set_parameters(self, node: str, values: Mapping[str, Any], timeout: float = 20.0,
                       attempts: int = 4) -> list[tuple[bool, str]]:
        """Set parameters of graph node ``node``; return one (successful, reason) per parameter, in order.

        Raises
        ------
        GraphError (or the ``error`` given)
            The node's parameter services do not appear, or it does not answer, within ``timeout``.
        """
        client = self.parameter_client(node)
        t0 = time.monotonic()
        while not client.services_are_ready():
            if time.monotonic() - t0 > timeout:
                raise self._error(f"parameter services of node {self.name(node)!r} not available within {timeout} s")
            self._wait(None, 0.05)
        params = [Parameter(k, value=v) for k, v in values.items()]
        for _ in range(attempts):  # idempotent: retry a response lost while DDS matches a new service
            fut = client.set_parameters(params)
            if self._wait(fut, max(timeout / attempts, 1.0)):
                return [(r.successful, r.reason) for r in fut.result().results]
        raise self._error(f"node {self.name(node)!r} did not answer set_parameters within {timeout} s")

    def set_checked(self, node: str, values: Mapping[str, Any], timeout: float = 20.0) -> None:
        """:meth:`set_parameters`, raising if the node rejects any of them (naming the first)."""
        for k, (ok, reason) in zip(values, self.set_parameters(node, values, timeout), strict=True):
            if not ok:
                raise self._error(f"node {self.name(node)!r} rejected {k}: {reason}")

    # -------------------------------------------------------------- episodes
    def send_episode(self, episode_id: int, duration: float = 0.0,
                     feedback: Callable[[Any], None] | None = None) -> Any:
        """Send an episode goal without waiting; return the goal future."""
        return self.action.send_goal_async(RunEpisode.Goal(episode_id=int(episode_id), duration=float(duration)),
                                           feedback_callback=(lambda m: feedback(m.feedback)) if feedback else None)

    def run_episode(self, episode_id: int, duration: float = 0.0, timeout: float = 600.0,
                    accept_timeout: float = 30.0, feedback: Callable[[Any], None] | None = None) -> dict[str, Any]:
        """Run one episode; return its result dict (``susp eval`` keys; a failed episode's has ``error`` set).

        Raises
        ------
        GraphError (or the ``error`` given)
            The goal is not accepted within ``accept_timeout``, is rejected, or no result
            arrives within ``timeout``.
        """
        where = f"the plant of graph {self.namespace or '/'}"
        fut = self.send_episode(episode_id, duration, feedback)
        if not self._wait(fut, accept_timeout):
            raise self._error(f"{where} did not accept episode {episode_id} within {accept_timeout:g} s")
        if not fut.result().accepted:
            raise self._error(f"{where} rejected episode {episode_id} (another episode running?)")
        rfut = fut.result().get_result_async()
        if not self._wait(rfut, timeout):
            raise self._error(f"episode {episode_id} on graph {self.namespace or '/'} did not finish "
                              f"within {timeout:g} s")
        return result_from_msg(rfut.result().result.result)


class _GoalTicket:
    """One EvaluateDesigns goal as a scheduler :class:`~susp_ros.optim.scheduler.Ticket`."""

    def __init__(self, goal_future: Any, notify: Callable[..., None]) -> None:
        self._goal, self._notify = goal_future, notify
        self._result: Any = None  # the result future, once the goal is accepted
        goal_future.add_done_callback(self._on_goal)

    def _on_goal(self, fut: Any) -> None:
        handle = fut.result()
        if handle is not None and handle.accepted:
            self._result = handle.get_result_async()
            self._result.add_done_callback(self._notify)
        self._notify()

    def accepted(self) -> bool | None:
        if not self._goal.done():
            return None
        handle = self._goal.result()
        return bool(handle is not None and handle.accepted)

    def results(self) -> list[dict[str, Any]] | None:
        rf = self._result
        if rf is None or not rf.done():
            return None
        return [result_from_msg(m) for m in rf.result().result.results]


class EvaluatorWorker:
    """The evaluator node ``name`` (served at ``<name>/evaluate``) as a scheduler worker.

    ``goal`` makes the ``EvaluateDesigns.Goal`` of the candidates of a chunk (:func:`evaluate_goal`);
    ``notify`` is called whenever a goal changes (the scheduler's clock wakes up).
    """

    _ids = itertools.count(1)  # batch ids of the goals this process sends (the evaluators log them)

    def __init__(self, node: Any, name: str, *, goal: Callable[[np.ndarray], Any],
                 notify: Callable[..., None], callback_group: Any = None) -> None:
        self.name = name if name.startswith("/") else f"/{name}"
        self.client = ActionClient(node, EvaluateDesigns, f"{self.name}/evaluate", callback_group=callback_group)
        self._goal, self._notify = goal, notify

    def alive(self) -> bool:
        return bool(self.client.server_is_ready())

    def submit(self, X: np.ndarray) -> _GoalTicket:
        g = self._goal(X)
        g.batch_id = next(self._ids)
        return _GoalTicket(self.client.send_goal_async(g), self._notify)


def evaluate_goal(space: Any, X: np.ndarray, mode: str, law: str) -> Any:
    """The EvaluateDesigns goal of candidates ``X`` of ``space``: mode, designs, LQR weights, law parameters."""
    designs, lw = space.split_batch(X)
    g = EvaluateDesigns.Goal(mode=mode)
    g.designs = [DesignMsg(**{k: float(v) for k, v in zip(DESIGN_NAMES, d, strict=True)}) for d in designs]
    if space.with_lqr:
        g.lqr_log_weights = np.asarray(lw, dtype=float).ravel().tolist()
    if mode == "active":
        g.controller = law
        if lv := space.law_values(X):
            g.controller_param_names = list(lv)
            g.controller_param_values = np.stack([lv[k] for k in lv], axis=1).ravel().tolist()
    return g


class EvaluatorPool:
    """The optimizer's batch back-end: evaluator nodes (named, or found by ``pattern``) under a scheduler.

    ``scheduler.evaluate`` is the EvaluateFn; :meth:`need` names what must be served before the run.
    """

    def __init__(self, node: Any, names: list[str], pattern: str, goal: Callable[[np.ndarray], Any], *,
                 timeout: float, accept_timeout: float = 3.0, callback_group: Any = None,
                 log: Callable[[str, str], None] | None = None) -> None:
        self.node, self.pattern, self._goal, self._cb = node, pattern, goal, callback_group
        self.clock = MonotonicClock()
        self.scheduler = Scheduler([] if pattern else [self._worker(n) for n in names], clock=self.clock,
                                   timeout=timeout, accept_timeout=accept_timeout, log=log,
                                   discover=self._discover if pattern else None)

    def _worker(self, name: str) -> EvaluatorWorker:
        return EvaluatorWorker(self.node, name, goal=self._goal, notify=self.clock.notify, callback_group=self._cb)

    def _discover(self, known: Collection[str]) -> list[EvaluatorWorker]:
        """A worker for every newly served ``<node>/evaluate`` whose node name matches the pattern (fnmatch)."""
        suffix, typ = "/evaluate/_action/send_goal", "susp_interfaces/action/EvaluateDesigns_SendGoal"
        found = [srv[:-len(suffix)] for srv, types in self.node.get_service_names_and_types()
                 if srv.endswith(suffix) and typ in types]
        return [self._worker(n) for n in found if n not in known and fnmatch.fnmatchcase(n, self.pattern)]

    def need(self) -> dict[str, Callable[[], bool]]:
        return {f"action {n}/evaluate": w.alive for n, w in self.scheduler.workers.items()}


class GraphPool:
    """The optimizer's graph back-end: one episode per candidate, spread over the graphs in ``namespaces``.

    ``settings(x)`` gives a candidate's (plant, controller) parameters (:func:`candidate_settings`).
    Candidate i of a batch always gets the same episode id, whichever graph runs it.
    """

    def __init__(self, node: Any, namespaces: list[str], settings: Callable[[np.ndarray], tuple[dict, dict]], *,
                 duration: float, timeout: float, wait: Wait, callback_group: Any = None) -> None:
        self.namespaces, self._settings, self.duration, self.timeout = namespaces, settings, duration, timeout
        self.clients = {ns: EpisodeClient(node, ns, wait=wait, error=EvaluationError, callback_group=callback_group)
                        for ns in namespaces}
        self._episode_id = 0

    def need(self) -> dict[str, Callable[[], bool]]:
        need = {f"action {c.name(EPISODE_ACTION)}": c.action.server_is_ready for c in self.clients.values()}
        need.update({f"parameter services of {c.name(n)}": c.parameter_client(n).services_are_ready
                     for c in self.clients.values() for n in ("plant", "controller")})
        return need

    def hold(self, x: np.ndarray, ns: str | None = None) -> None:
        """Give candidate ``x`` to graph ``ns`` (default every graph): design and mode to the plant (their owner),
        law parameters and LQR weights to the controller (theirs)."""
        plant, ctl = self._settings(np.asarray(x, dtype=float))
        for c in [self.clients[ns]] if ns is not None else list(self.clients.values()):
            c.set_checked("plant", plant, self.timeout)
            if ctl:
                c.set_checked("controller", ctl, self.timeout)

    def evaluate(self, X: np.ndarray) -> list[dict[str, Any]]:
        """One episode per candidate, spread over the graphs (each takes the next candidate when free)."""
        first = self._episode_id + 1
        self._episode_id += X.shape[0]

        def episode(ns: str, i: int) -> dict[str, Any]:
            self.hold(X[i], ns)
            return self.clients[ns].run_episode(first + i, self.duration, self.timeout, accept_timeout=self.timeout)
        return spread(X.shape[0], self.namespaces, episode)


def candidate_settings(space: Any, x: np.ndarray, mode: str, law: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """One candidate of ``space`` as graph parameters: the plant's (design, mode) and the controller's.

    In the active mode the controller gets the law and its parameters, and the plant the
    design the law implies (:func:`~susp_ros.core.control.plant_designs`: a semi-active law
    replaces the dampers); with LQR weights in the space, every weight group's log10 value.
    """
    from ..core.control import plant_designs
    from ..core.lqr import WEIGHT_GROUPS

    X = np.asarray(x, dtype=float).reshape(1, -1)
    designs, lw = space.split_batch(X)
    ctl: dict[str, Any] = {}
    if mode == "active":
        vals = {k: float(v[0]) for k, v in space.law_values(X).items()}
        designs[0] = plant_designs(law, designs[0:1], vals)[0]
        ctl = {"law": law, **{f"{law}.{k}": v for k, v in vals.items()}}
    if space.with_lqr:
        ctl.update({f"lqr.log_weight.{g}": float(lw[0][idx[0]]) for g, idx in WEIGHT_GROUPS.items()})
    plant = {**{f"design.{n}": float(v) for n, v in zip(DESIGN_NAMES, designs[0], strict=True)}, "mode": mode}
    return plant, ctl


def wait_backend(pool: EvaluatorPool | GraphPool, p: Mapping[str, Any], log: Callable[[str, str], None]) -> None:
    """Wait (``discovery_timeout``, then ``backend_timeout`` of the optimizer's parameters ``p``) until
    every action server and parameter service of the back-end is served.

    Raises
    ------
    EvaluationError
        Naming what did not appear in time.
    """
    if isinstance(pool, EvaluatorPool) and pool.pattern:
        log("info", f"waiting up to {p['discovery_timeout']:g} s for {p['min_evaluators']} evaluator(s) matching "
                    f"{pool.pattern!r} (nodes serving <node>/evaluate)")
        ready = pool.scheduler.wait_for(int(p["min_evaluators"]), float(p["discovery_timeout"]),
                                        f"matching {pool.pattern!r}")
        log("info", f"{len(ready)} evaluator(s): {', '.join(ready)}")
    need, timeout = pool.need(), float(p["backend_timeout"])
    log("info", f"waiting up to {timeout:g} s (backend_timeout) for the {p['backend']} back-end: {', '.join(need)}")
    if gone := wait_until(lambda: [k for k, ready in need.items() if not ready()], timeout, MonotonicClock()):
        hint = "evaluator node(s)" if p["backend"] == "batch" else "node graph (plant, controller, ...)"
        raise EvaluationError(f"{p['backend']} back-end not available within {timeout:g} s "
                              f"(backend_timeout): no {'; no '.join(gone)} (start the {hint} first)")
