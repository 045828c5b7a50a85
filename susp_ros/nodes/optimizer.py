"""``optimizer`` node: GA / SA / NSGA-II over the suspension design, driving other nodes.

The search is :func:`susp_ros.optim.run`, in a worker thread while this node spins.  Back-ends
(parameter ``backend``; docs/distributed.md):

* ``batch``: populations go to evaluator nodes (the ``evaluators`` list, or every node matching
  ``evaluator_pattern`` that serves ``<node>/evaluate``) through
  :class:`susp_ros.optim.scheduler.Scheduler`, which splits them by measured speed, picks up late
  joiners and retries the chunks of dead or silent ones; here each evaluator is an action client
  (:class:`~susp_ros.nodes.clients.EvaluatorWorker`).
* ``graph``: each candidate is set on a node graph (plant: design and mode; controller: law and
  weights) and run as one episode (:class:`~susp_ros.nodes.clients.EpisodeClient`), spread over
  the graphs in ``graphs``; candidate i of a batch always gets the same episode id.  At the end
  every graph holds the best candidate.

Progress goes to ``/optimizer/progress`` after every generation; trials to ``trial_log``
(``resume`` continues a killed run); the summary to ``result_file``; the best result (transient
local) to ``/optimizer/best``; then the node exits (``exit_when_done``).
"""
from __future__ import annotations

import threading
from pathlib import Path

import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from susp_interfaces.msg import EpisodeResult, OptimizerProgress

from ..core.params import DESIGN_NAMES
from ..dds import wait_matched, wait_subscribers
from ..errors import ConfigError, SuspError
from ..optim import ProgressInfo, SearchSpace, TrialLog, run
from ..optim.runner import write_summary
from ..rosenv import normalize_namespace
from ..topics import TOPIC_OPT_BEST, TOPIC_OPT_PROGRESS
from .base import SuspNode
from .clients import EvaluatorPool, GraphPool, candidate_settings, evaluate_goal, wait_backend, wait_future
from .convert import progress_to_msg, result_to_msg
from .params import ParamSpec, node_specs
from .qos import progress_qos, result_qos
from .runner import run_node

NODE = "optimizer"
ACCEPT_TIMEOUT = 3.0  # s: a goal not accepted by then is sent again
SPECS: list[ParamSpec] = node_specs("optimizer")


class OptimizerNode(SuspNode):
    """Runs one optimisation at start-up and reports it."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        self._cb = ReentrantCallbackGroup()
        self._pub_progress = self.create_publisher(OptimizerProgress, TOPIC_OPT_PROGRESS, progress_qos())
        self._pub_best = self.create_publisher(EpisodeResult, TOPIC_OPT_BEST, result_qos())
        self._p = p = self.snapshot()
        mode, law = str(p["mode"]), str(p["controller"])
        self._space = space = SearchSpace.default(
            with_lqr=bool(p["with_lqr"]), controller=law if mode == "active" else None, design_bounds={
                n: (float(p[f"bounds.{n}.lower"]), float(p[f"bounds.{n}.upper"])) for n in DESIGN_NAMES})
        timeout = float(p["eval_timeout"])
        self._backend: EvaluatorPool | GraphPool
        if p["backend"] == "batch":
            self._backend = EvaluatorPool(self, list(p["evaluators"]), str(p["evaluator_pattern"]),
                                          lambda X: evaluate_goal(space, X, mode, law), timeout=timeout,
                                          accept_timeout=ACCEPT_TIMEOUT, callback_group=self._cb, log=self._log)
        else:
            graphs = [normalize_namespace(ns) for ns in p["graphs"]] or [""]
            if len(set(graphs)) != len(graphs):
                raise ConfigError(f"parameter graphs: namespaces repeat: {list(p['graphs'])}")
            self._backend = GraphPool(self, graphs, lambda x: candidate_settings(space, x, mode, law),
                                      duration=float(p["episode_duration"]), timeout=timeout, wait=wait_future,
                                      callback_group=self._cb)
        self.exit_code = 1
        self.interrupted = False
        self.done = threading.Event()
        self._worker = threading.Thread(target=self._run, name="optimizer", daemon=True)
        self._worker.start()

    def _run(self) -> None:
        p = self._p
        try:
            log = None
            if p["trial_log"]:
                log = TrialLog(p["trial_log"], resume=bool(p["resume"]),
                               meta={"mode": p["mode"], "backend_independent": True})
            b = self._backend
            evaluate = b.scheduler.evaluate if isinstance(b, EvaluatorPool) else b.evaluate
            wait_backend(self._backend, p, self._log)
            wait_subscribers([self._pub_progress], int(p["progress_subscribers"]), 10.0)  # e.g. the susp CLI
            wait_matched(self, [(self._pub_progress, TOPIC_OPT_PROGRESS)], timeout=2.0)  # then any known one
            self.get_logger().info(f"{p['method']} ({p['mode']}), seed {p['seed']}, budget {p['budget']}, "
                                   f"backend {p['backend']}")
            res = run(p["method"], evaluate, self._space, seed=int(p["seed"]), budget=int(p["budget"]), log=log,
                      progress=self._progress, pop_size=int(p["pop_size"]) or None, retries=int(p["retries"]))
            if p["result_file"]:
                write_summary(p["result_file"], res.summary(p["mode"], p["backend"], p["controller"]
                                                            if p["mode"] == "active" else None))
            if isinstance(self._backend, GraphPool):  # the graphs hold the best candidate, not the last
                self._backend.hold(res.best_x)
                self.get_logger().info("the graph(s) now hold the best candidate (plant design.*"
                                       + (", controller law parameters)" if p["mode"] == "active" else ")"))
            if "design" in res.best and "seat_wrms" in res.best:
                self._pub_best.publish(result_to_msg(res.best, 0, 0.0, float(p["episode_duration"]), 0))
            self.get_logger().info(f"done: best objective {res.best_objective:.5g} after {res.n_evals} evaluations "
                                   f"({res.wall_time:.1f} s), feasible found: {res.feasible_any}")
            self.exit_code = 0
        except BaseException as exc:
            if not self.context.ok():  # SIGINT mid-run: the context went away under a batch; not an error
                self.interrupted = True
                return
            why = str(exc) if isinstance(exc, SuspError) else f"crashed: {type(exc).__name__}: {exc}"
            self.get_logger().error(f"optimisation {'stopped: ' if isinstance(exc, SuspError) else ''}{why}")
            if p["result_file"] and isinstance(exc, SuspError):
                Path(p["result_file"]).with_suffix(".error").write_text(str(exc) + "\n")
        finally:
            self.done.set()

    def _log(self, level: str, msg: str) -> None:
        if level == "warning":  # one call site per severity: rclpy refuses to change it at one site
            self.get_logger().warning(msg)
        else:
            self.get_logger().info(msg)

    def _progress(self, info: ProgressInfo) -> None:
        design, _ = self._space.split(info.best_x)
        self._pub_progress.publish(progress_to_msg(info, self._p["mode"], design, self.get_clock().now().to_msg()))
        self.get_logger().info(f"iteration {info.iteration}: {info.evaluations}/{info.budget} evaluations, best "
                               f"{info.best_objective:.5g}, feasible {info.feasible_fraction:.0%}, "
                               f"{info.evaluations_per_second:.0f} eval/s")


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
