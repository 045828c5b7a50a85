"""``optimizer`` node: GA / SA / NSGA-II over the suspension design, driving other nodes.

The search itself is :func:`susp_ros.optim.run` (pymoo GA and NSGA-II, a
population-parallel annealer, scipy's dual annealing), run in a worker thread
while this node spins.  Candidates are evaluated by one of two back-ends
(parameter ``backend``):

* ``batch`` (default): each population is split across the evaluator nodes
  named in ``evaluators`` and sent as ``EvaluateDesigns`` goals to
  ``/<name>/evaluate``; a chunk whose evaluator does not answer within
  ``eval_timeout`` is retried on the other evaluators.  With
  ``evaluator_pattern`` set (e.g. ``*evaluator*``) the evaluators are instead
  discovered on the network: every node whose ``<node>/evaluate`` action
  (type EvaluateDesigns) is served and whose fully qualified name matches the
  pattern (fnmatch).  The optimiser waits (at most ``discovery_timeout``) for
  ``min_evaluators`` of them, looks again before every batch (one that joins
  mid-run is used from the next batch) and splits each batch in proportion
  to each evaluator's measured speed (designs per second of its last chunks).
* ``graph``: each candidate goes through the real node graph: the design is
  set on the ``plant`` (its one owner; the plant sends it to the other nodes
  with the episode reset) and, with ``with_lqr``, the LQR weights on the
  ``controller``, through their parameter services; then one episode runs
  through the plant's ``run_episode`` action.  With several graph instances
  (parameter ``graphs``, their namespaces, e.g. ``["/g0", "/g1"]``) the
  candidates of one generation run in parallel, one episode per graph at a
  time, each graph taking the next candidate when it is free; candidate i of
  a batch always gets the same episode id, so the results do not depend on
  which graph ran it.  At the end every graph is left holding the best design
  found (and its LQR weights).

Progress is logged and published on ``/optimizer/progress`` after every
generation / temperature step.  Every trial is appended to ``trial_log``
and flushed as it completes; ``resume: true`` continues a killed run.  At the
end the summary (best design, metrics, history) is written to
``result_file`` as JSON, the best episode result is published (transient
local) on ``/optimizer/best``, and the node exits (``exit_when_done``).
"""
from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.action import ActionClient
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from susp_interfaces.action import EvaluateDesigns, RunEpisode
from susp_interfaces.msg import Design as DesignMsg
from susp_interfaces.msg import EpisodeResult, OptimizerProgress

from ..core.control import plant_designs
from ..core.params import DESIGN_NAMES
from ..dds import wait_matched, wait_subscribers
from ..errors import ConfigError, SuspError
from ..optim import EvaluationError, ProgressInfo, SearchSpace, TrialLog, run
from ..rosenv import normalize_namespace
from ..topics import EPISODE_ACTION, TOPIC_OPT_BEST, TOPIC_OPT_PROGRESS
from .base import SuspNode
from .convert import result_from_msg, result_to_msg
from .params import ParamSpec, node_specs
from .qos import progress_qos, result_qos
from .runner import run_node

NODE = "optimizer"
ACCEPT_TIMEOUT = 3.0  # s: a goal not accepted by then is sent again
SPECS: list[ParamSpec] = node_specs("optimizer")


def _wait(fut: Any, timeout: float) -> bool:
    """Block the calling (non-executor) thread until ``fut`` is done or ``timeout`` passes."""
    ev = threading.Event()
    fut.add_done_callback(lambda _f: ev.set())
    return ev.wait(timeout) and fut.done()


class OptimizerNode(SuspNode):
    """Runs one optimisation at start-up and reports it."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        self._cb = ReentrantCallbackGroup()
        self._pub_progress = self.create_publisher(OptimizerProgress, TOPIC_OPT_PROGRESS, progress_qos())
        self._pub_best = self.create_publisher(EpisodeResult, TOPIC_OPT_BEST, result_qos())
        p = self.snapshot()
        self._p = p
        law = str(p["controller"]) if p["mode"] == "active" else None
        self._space = SearchSpace.default(with_lqr=bool(p["with_lqr"]), controller=law, design_bounds={
            n: (float(p[f"bounds.{n}.lower"]), float(p[f"bounds.{n}.upper"])) for n in DESIGN_NAMES})
        self._batch_id = 0
        self._episode_id = 0
        self._dead: set[str] = set()
        self._speed: dict[str, float] = {}  # evaluator -> designs per second (moving average)
        self._sent_at: dict[str, float] = {}
        self._took: dict[str, float] = {}  # evaluator -> wall time of its last chunk (goal sent -> result)
        if p["backend"] == "batch":
            names = [] if p["evaluator_pattern"] else list(p["evaluators"])
            self._eval_clients = {n: self._eval_client(n) for n in names}
        else:
            self._graphs = [normalize_namespace(ns) for ns in p["graphs"]] or [""]
            if len(set(self._graphs)) != len(self._graphs):
                raise ConfigError(f"parameter graphs: namespaces repeat: {list(p['graphs'])}")
            self._episodes = {ns: ActionClient(self, RunEpisode, f"{ns}/{EPISODE_ACTION}", callback_group=self._cb)
                              for ns in self._graphs}
            self._param_clients = {(ns, n): AsyncParameterClient(self, f"{ns}/{n}", callback_group=self._cb)
                                   for ns in self._graphs for n in ("plant", "controller")}
        self.exit_code = 1
        self.interrupted = False
        self.done = threading.Event()
        self._worker = threading.Thread(target=self._run, name="optimizer", daemon=True)
        self._worker.start()

    # ---------------------------------------------------------------- run
    def _run(self) -> None:
        p = self._p
        try:
            log = None
            if p["trial_log"]:
                log = TrialLog(p["trial_log"], resume=bool(p["resume"]),
                               meta={"mode": p["mode"], "backend_independent": True})
            evaluate = self._evaluate_batch if p["backend"] == "batch" else self._evaluate_graph
            self._wait_backend()
            self._wait_progress_subscribers()
            self.get_logger().info(f"{p['method']} ({p['mode']}), seed {p['seed']}, budget {p['budget']}, "
                                   f"backend {p['backend']}")
            res = run(p["method"], evaluate, self._space, seed=int(p["seed"]), budget=int(p["budget"]), log=log,
                      progress=self._progress, pop_size=int(p["pop_size"]) or None, retries=int(p["retries"]))
            summary = res.as_dict()
            summary.update({"mode": p["mode"], "backend": p["backend"]})
            if p["mode"] == "active":
                lv = {k: float(v[0]) for k, v in self._space.law_values(res.best_x).items()}
                summary["controller"] = {"name": p["controller"], "params": lv}
                if isinstance(summary.get("best"), dict):
                    summary["best"]["controller"] = summary["controller"]
            if p["result_file"]:
                path = Path(p["result_file"])
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(path.suffix + ".tmp")
                tmp.write_text(json.dumps(summary, indent=1, default=_jsonable))
                tmp.replace(path)
            best = res.best
            if p["backend"] == "graph":
                self._hold_best(res.best_x)
            if "design" in best and "seat_wrms" in best:
                self._pub_best.publish(result_to_msg(best, 0, 0.0, float(p["episode_duration"]), 0))
            self.get_logger().info(f"done: best objective {res.best_objective:.5g} after {res.n_evals} evaluations "
                                   f"({res.wall_time:.1f} s), feasible found: {res.feasible_any}")
            self.exit_code = 0
        except BaseException as exc:
            if not self.context.ok():  # SIGINT mid-run: the context went away under a batch; not an error
                self.interrupted = True
                return
            if not isinstance(exc, SuspError):
                self._crashed(exc)
                return
            self.get_logger().error(f"optimisation stopped: {exc}")
            if p["result_file"]:
                Path(p["result_file"]).with_suffix(".error").write_text(str(exc) + "\n")
        finally:
            self.done.set()

    def _crashed(self, exc: BaseException) -> None:  # report, never hang
        self.get_logger().error(f"optimisation crashed: {type(exc).__name__}: {exc}")

    def _wait_progress_subscribers(self, timeout: float = 10.0) -> None:
        """Wait until ``progress_subscribers`` subscribers (e.g. the susp CLI) are matched, then any known one."""
        wait_subscribers([self._pub_progress], int(self._p["progress_subscribers"]), timeout)
        wait_matched(self, [(self._pub_progress, TOPIC_OPT_PROGRESS)], timeout=2.0)

    def _eval_client(self, name: str) -> ActionClient:
        fq = name if name.startswith("/") else f"/{name}"
        return ActionClient(self, EvaluateDesigns, f"{fq}/evaluate", callback_group=self._cb)

    def _discover(self) -> list[str]:
        """Add a client for every newly served ``<node>/evaluate`` matching ``evaluator_pattern``; return new ones."""
        import fnmatch

        pattern = self._p["evaluator_pattern"]
        if not pattern or self._p["backend"] != "batch":
            return []
        suffix, typ = "/evaluate/_action/send_goal", "susp_interfaces/action/EvaluateDesigns_SendGoal"
        new = []
        for srv, types in self.get_service_names_and_types():
            if srv.endswith(suffix) and typ in types:
                fq = srv[:-len(suffix)]
                if fq not in self._eval_clients and fq not in self._dead and fnmatch.fnmatchcase(fq, pattern):
                    self._eval_clients[fq] = self._eval_client(fq)
                    new.append(fq)
        if new:
            self.get_logger().info(f"evaluator(s) joined: {', '.join(new)}")
        return new

    def _wait_evaluators(self) -> None:
        """Wait (at most ``discovery_timeout``) until ``min_evaluators`` matching evaluators serve their action."""
        want, timeout = int(self._p["min_evaluators"]), float(self._p["discovery_timeout"])
        t0 = last_log = time.monotonic()
        self.get_logger().info(f"waiting up to {timeout:g} s for {want} evaluator(s) matching "
                               f"{self._p['evaluator_pattern']!r} (nodes serving <node>/evaluate)")
        while True:
            self._discover()
            ready = sorted(n for n, c in self._eval_clients.items() if c.server_is_ready())
            if len(ready) >= want:
                self.get_logger().info(f"{len(ready)} evaluator(s): {', '.join(ready)}")
                return
            if time.monotonic() - t0 > timeout:
                raise EvaluationError(f"only {len(ready)} of {want} evaluator(s) matching "
                                      f"{self._p['evaluator_pattern']!r} found within {timeout:g} s: "
                                      f"{', '.join(ready) or 'none'}")
            if time.monotonic() - last_log > 5.0:
                last_log = time.monotonic()
                self.get_logger().info(f"found {len(ready)} of {want} evaluator(s) so far")
            time.sleep(0.1)

    def _backend(self) -> dict[str, Any]:
        """What the back-end needs, by a name for the user: action and parameter-service clients."""
        if self._p["backend"] == "batch":
            return {f"action {n if n.startswith('/') else '/' + n}/evaluate": c for n, c in self._eval_clients.items()}
        need: dict[str, Any] = {f"action {ns}/{EPISODE_ACTION}": c for ns, c in self._episodes.items()}
        need.update({f"parameter services of {ns}/{n}": c for (ns, n), c in self._param_clients.items()})
        return need

    def _wait_backend(self) -> None:
        """Wait (parameter ``backend_timeout``) until every action server and parameter service is there.

        Raises
        ------
        EvaluationError
            Naming what did not appear in time.
        """
        if self._p["backend"] == "batch" and self._p["evaluator_pattern"]:
            self._wait_evaluators()  # discovered evaluators: bounded by discovery_timeout
        timeout = float(self._p["backend_timeout"])
        need = self._backend()

        def missing() -> list[str]:
            return [k for k, c in need.items()
                    if not (c.server_is_ready() if isinstance(c, ActionClient) else c.services_are_ready())]

        self.get_logger().info(f"waiting up to {timeout:g} s (backend_timeout) for the {self._p['backend']} "
                               f"back-end: {', '.join(need)}")
        t0 = time.monotonic()
        while (gone := missing()):
            if time.monotonic() - t0 > timeout:
                hint = "evaluator node(s)" if self._p["backend"] == "batch" else "node graph (plant, controller, ...)"
                raise EvaluationError(f"{self._p['backend']} back-end not available within {timeout:g} s "
                                      f"(backend_timeout): no {'; no '.join(gone)} (start the {hint} first)")
            time.sleep(0.05)

    def _progress(self, info: ProgressInfo) -> None:
        m = OptimizerProgress()
        m.header.stamp = self.get_clock().now().to_msg()
        m.method = info.method
        m.mode = self._p["mode"]
        m.iteration = int(info.iteration)
        m.evaluations = int(info.evaluations)
        m.budget = int(info.budget)
        m.best_objective = float(info.best_objective)
        m.feasible_fraction = float(info.feasible_fraction)
        m.evaluations_per_second = float(info.evaluations_per_second)
        design, _ = self._space.split(info.best_x)
        m.best_design = DesignMsg(**{n: float(v) for n, v in zip(DESIGN_NAMES, design, strict=True)})
        self._pub_progress.publish(m)
        self.get_logger().info(f"iteration {info.iteration}: {info.evaluations}/{info.budget} evaluations, best "
                               f"{info.best_objective:.5g}, feasible {info.feasible_fraction:.0%}, "
                               f"{info.evaluations_per_second:.0f} eval/s")

    # ------------------------------------------------------------ batch
    def _evaluate_batch(self, X: np.ndarray) -> list[dict[str, Any]]:
        designs, lw = self._space.split_batch(X)
        lv = self._space.law_values(X)
        n = designs.shape[0]
        self._discover()
        live = [k for k in self._eval_clients if k not in self._dead] or list(self._eval_clients)
        if self._p["evaluator_pattern"]:
            live = [k for k in live if self._eval_clients[k].server_is_ready()] or live
        chunks = _split(n, [self._speed.get(k, 0.0) for k in live])
        pending = {i: (live[i], idx) for i, idx in enumerate(chunks) if len(idx)}
        out: list[dict[str, Any] | None] = [None] * n
        timeout = float(self._p["eval_timeout"])
        for _attempt in range(len(self._eval_clients) + 1):
            futs = {i: self._send(name, designs[idx], lw[idx] if self._space.with_lqr else None,
                                  {k: v[idx] for k, v in lv.items()})
                    for i, (name, idx) in pending.items()}
            failed = {}
            t0 = time.monotonic()
            for i, fut in futs.items():
                name, idx = pending[i]
                res = self._result_of(name, fut, max(0.1, timeout - (time.monotonic() - t0)),
                                      resend=lambda n=name, ix=idx: self._send(
                                          n, designs[ix], lw[ix] if self._space.with_lqr else None,
                                          {k: v[ix] for k, v in lv.items()}))
                if res is None or len(res) != len(idx):
                    self._dead.add(name)
                    self.get_logger().warning(f"evaluator {name!r} did not answer batch {self._batch_id}; retrying")
                    failed[i] = idx
                    continue
                for j, r in zip(idx, res, strict=True):
                    out[j] = r
                if self._took.get(name):
                    v = len(idx) / max(self._took[name], 1e-6)
                    self._speed[name] = v if name not in self._speed else 0.5 * (self._speed[name] + v)
            if not failed:
                return out  # type: ignore[return-value]
            self._discover()  # with evaluator_pattern, one that joined meanwhile can take over
            live = [k for k in self._eval_clients if k not in self._dead and self._eval_clients[k].server_is_ready()]
            if not live:
                raise EvaluationError("no evaluator node answers (all timed out or died)")
            pending = {i: (live[k % len(live)], idx) for k, (i, idx) in enumerate(failed.items())}
        raise EvaluationError("batch could not be evaluated")

    def _wait_alive(self, name: str, fut: Any, timeout: float) -> bool:
        """Wait for ``fut``; give up early once evaluator ``name`` has left the graph for 2 s."""
        t0 = time.monotonic()
        gone_since = None
        client = self._eval_clients[name]
        while time.monotonic() - t0 < timeout:
            if _wait(fut, 0.2):
                return True
            if client.server_is_ready():
                gone_since = None
            elif gone_since is None:
                gone_since = time.monotonic()
            elif time.monotonic() - gone_since > 2.0:
                return False
        return fut.done()

    def _send(self, name: str, designs: np.ndarray, lw: np.ndarray | None,
              law: dict[str, np.ndarray] | None = None) -> Any:
        self._batch_id += 1
        self._sent_at[name] = time.monotonic()
        g = EvaluateDesigns.Goal(mode=self._p["mode"], batch_id=self._batch_id)
        g.designs = [DesignMsg(**{k: float(v) for k, v in zip(DESIGN_NAMES, d, strict=True)}) for d in designs]
        if lw is not None:
            g.lqr_log_weights = np.asarray(lw, dtype=float).ravel().tolist()
        if self._p["mode"] == "active":
            g.controller = str(self._p["controller"])
            if law is not None and len(law):
                g.controller_param_names = list(law)
                g.controller_param_values = np.stack([law[k] for k in law], axis=1).ravel().tolist()
        return self._eval_clients[name].send_goal_async(g)

    def _result_of(self, name: str, goal_fut: Any, timeout: float, resend: Any = None) -> list[dict[str, Any]] | None:
        t0 = time.monotonic()
        # acceptance takes milliseconds; a goal response lost while DDS is still matching a
        # freshly discovered server is re-sent (the evaluation is a pure function of the goal)
        for _ in range(3):
            if self._wait_alive(name, goal_fut, min(ACCEPT_TIMEOUT, timeout)) or resend is None:
                break
            goal_fut = resend()
        if not goal_fut.done() or not goal_fut.result().accepted:
            return None
        rfut = goal_fut.result().get_result_async()
        sent = self._sent_at.get(name, t0)
        self._took.pop(name, None)
        rfut.add_done_callback(lambda _f, n=name, t=sent: self._took.__setitem__(n, time.monotonic() - t))
        if not self._wait_alive(name, rfut, max(0.1, timeout - (time.monotonic() - t0))):
            return None
        msgs = rfut.result().result.results
        return [result_from_msg(m) for m in msgs]

    # ------------------------------------------------------------ graph
    def _set(self, ns: str, node: str, values: dict[str, Any]) -> None:
        client = self._param_clients[(ns, node)]
        if not client.services_are_ready() and not client.wait_for_services(
                timeout_sec=float(self._p["eval_timeout"])):
            raise EvaluationError(f"parameter services of node {node!r} are not available")
        params = [Parameter(k, value=v) for k, v in values.items()]
        timeout = float(self._p["eval_timeout"])
        for _ in range(4):  # idempotent: retry a response lost while DDS matches a new service
            fut = client.set_parameters(params)
            if _wait(fut, max(timeout / 4, 1.0)):
                break
        else:
            raise EvaluationError(f"node {node!r} did not answer set_parameters")
        for (k, _), r in zip(values.items(), fut.result().results, strict=True):
            if not r.successful:
                raise EvaluationError(f"node {node!r} rejected {k}: {r.reason}")

    def _settings(self, X: np.ndarray, i: int) -> tuple[dict[str, Any], dict[str, Any]]:
        """Candidate ``X[i]``: the plant's parameters (design, mode) and the controller's (law, weights)."""
        designs, lw = self._space.split_batch(X[i:i + 1])
        lv = self._space.law_values(X[i:i + 1])
        ctl: dict[str, Any] = {}
        if self._p["mode"] == "active":  # the law and its parameters; a semi-active law replaces the dampers
            name = str(self._p["controller"])
            vals = {k: float(v[0]) for k, v in lv.items()}
            designs[0] = plant_designs(name, designs[0:1], vals)[0]
            ctl = {"law": name, **{f"{name}.{k}": v for k, v in vals.items()}}
        if self._space.with_lqr:
            from ..core.lqr import WEIGHT_GROUPS
            ctl.update({f"lqr.log_weight.{g}": float(lw[0][idx[0]]) for g, idx in WEIGHT_GROUPS.items()})
        plant = {**{f"design.{n}": float(v) for n, v in zip(DESIGN_NAMES, designs[0], strict=True)},
                 "mode": self._p["mode"]}
        return plant, ctl

    def _hold_best(self, best_x: np.ndarray) -> None:
        """Leave the graph(s) holding the best candidate found (design, law parameters, weights), not the last."""
        X = np.asarray(best_x, dtype=float)[None, :]
        for ns in self._graphs:
            self._set_candidate(ns, X, 0)
        self.get_logger().info(f"the graph{'s' if len(self._graphs) > 1 else ''} now hold"
                               f"{'' if len(self._graphs) > 1 else 's'} the best candidate (plant design.*"
                               + (", controller law parameters)" if self._p["mode"] == "active" else ")"))

    def _set_candidate(self, ns: str, X: np.ndarray, i: int) -> None:
        """Give candidate ``X[i]`` to the graph in namespace ``ns``: design and mode to the plant (their owner),
        the law's parameters and LQR weights to the controller (theirs)."""
        plant, ctl = self._settings(X, i)
        self._set(ns, "plant", plant)
        if ctl:
            self._set(ns, "controller", ctl)

    def _episode_on(self, ns: str, X: np.ndarray, i: int, episode_id: int) -> dict[str, Any]:
        timeout = float(self._p["eval_timeout"])
        self._set_candidate(ns, X, i)
        gf = self._episodes[ns].send_goal_async(RunEpisode.Goal(episode_id=episode_id,
                                                                duration=float(self._p["episode_duration"])))
        if not _wait(gf, timeout) or not gf.result().accepted:
            raise EvaluationError(f"the plant of graph {ns or '/'} did not accept the episode goal")
        rf = gf.result().get_result_async()
        if not _wait(rf, timeout):
            raise EvaluationError(f"episode {episode_id} on graph {ns or '/'} did not finish within {timeout} s")
        return result_from_msg(rf.result().result.result)

    def _evaluate_graph(self, X: np.ndarray) -> list[dict[str, Any]]:
        """One episode per candidate, spread over the graphs (each takes the next candidate when free)."""
        import queue

        n = X.shape[0]
        first = self._episode_id + 1
        self._episode_id += n  # candidate i has episode id first + i whichever graph runs it
        todo: queue.SimpleQueue[int] = queue.SimpleQueue()
        for i in range(n):
            todo.put(i)
        out: list[dict[str, Any] | None] = [None] * n
        errors: list[BaseException] = []

        def work(ns: str) -> None:
            while not errors:
                try:
                    i = todo.get_nowait()
                except queue.Empty:
                    return
                try:
                    out[i] = self._episode_on(ns, X, i, first + i)
                except BaseException as exc:  # noqa: BLE001 - re-raised in the optimiser's thread
                    errors.append(exc)
                    return

        graphs = self._graphs[:max(1, n)]
        if len(graphs) == 1:
            work(graphs[0])
        else:
            threads = [threading.Thread(target=work, args=(ns,), name=f"graph{ns}", daemon=True) for ns in graphs]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
        if errors:
            raise errors[0]
        return out  # type: ignore[return-value]


def _split(n: int, speeds: list[float]) -> list[np.ndarray]:
    """Split indices 0..n-1 into contiguous chunks in proportion to ``speeds`` (largest remainder).

    An evaluator not measured yet (speed 0) counts as the mean of the measured ones (1 if none is).
    """
    known = [v for v in speeds if v > 0]
    w = np.array([v if v > 0 else (float(np.mean(known)) if known else 1.0) for v in speeds], dtype=float)
    if n == 0 or not len(w):
        return []
    share = n * w / w.sum()
    counts = np.floor(share).astype(int)
    for k in np.argsort(-(share - counts), kind="stable")[: n - counts.sum()]:
        counts[k] += 1
    return np.split(np.arange(n), np.cumsum(counts)[:-1])


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    return str(o)


def _spin_until_done(node: OptimizerNode) -> int:
    ex = MultiThreadedExecutor(num_threads=3)
    ex.add_node(node)
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.1)
        if node.done.is_set() and node.get_parameter("exit_when_done").value:
            # let late subscribers of the (transient-local) progress and best topics match
            wait_matched(node, [(node._pub_progress, TOPIC_OPT_PROGRESS), (node._pub_best, TOPIC_OPT_BEST)],
                         timeout=2.0)
            ex.spin_once(timeout_sec=0.2)
            break
    # stopped by SIGINT / SIGTERM before the end: a requested shutdown, exit 0 (resume continues it)
    return 0 if node.interrupted or not (node.done.is_set() or rclpy.ok()) else node.exit_code


def main(args: list[str] | None = None) -> int:
    return run_node(OptimizerNode, SPECS, NODE, args, spin=_spin_until_done)
