"""``evaluator`` node: evaluates whole populations with the core's vectorised batch evaluator.

Serves ``/<node name>/evaluate`` (``susp_interfaces/action/EvaluateDesigns``):
a goal carries the designs (and optionally per-design LQR log weights, or the
control law with per-design values of its parameters), the
result one ``EpisodeResult`` per design, in order.  The episode is defined by
the node's parameters (vehicle, road, LQR, duration, rate), the same files the
graph nodes read, so batch and graph back-ends agree.  Several evaluator
processes (``evaluator_0``, ``evaluator_1``, ... via ``--ros-args -r __node:=``)
can serve one optimiser in parallel.  With ``dask_scheduler`` set (``tcp://HOST:PORT``), a goal's
designs are split over that Dask cluster (:func:`susp_ros.optim.work_items.evaluate_on_engine`: the
episode crosses the network once, then designs and results); empty, they are evaluated in the node.
"""
from __future__ import annotations

import numpy as np
from rclpy.action import ActionServer
from susp_interfaces.action import EvaluateDesigns

from ..config import evaluator_episode_config
from ..core.evaluate import EpisodeConfig, evaluate
from ..core.params import DESIGN_NAMES
from ..errors import SuspError
from ..optim.engine import Engine
from ..optim.work_items import evaluate_on_engine
from .base import SuspNode
from .convert import result_to_msg
from .params import ParamSpec, node_specs
from .runner import run_node

NODE = "evaluator"
SPECS: list[ParamSpec] = node_specs("evaluator")


class EvaluatorNode(SuspNode):
    """Answers EvaluateDesigns goals with the batch evaluator."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        self._engine: Engine | None = None
        self._cfg: EpisodeConfig | None = None  # the last goal's episode, scattered to the Dask workers
        address = str(self.snapshot()["dask_scheduler"])
        if address:
            from ..optim.dask_engine import dask_engine  # distributed is imported only when asked for

            self._engine = dask_engine(address)  # a scheduler that does not answer fails the start, clearly
            self.get_logger().info(f"evaluating on {self._engine.name}")
        self._server = ActionServer(self, EvaluateDesigns, f"{self.get_fully_qualified_name()}/evaluate",
                                    execute_callback=self.execute_callback)
        self.get_logger().info(f"evaluator ready: action {self.get_fully_qualified_name()}/evaluate")

    def episode_config(self, mode: str, controller: str = "lqr") -> EpisodeConfig:
        """This node's episode: its ``vehicle.*``, ``road.*`` and ``lqr.*`` parameters read as a parameter
        file's (:func:`susp_ros.config.episode_config_from_flat`), its node-level settings as the flags."""
        return evaluator_episode_config(self.snapshot(), mode, controller)

    def execute_callback(self, goal_handle) -> EvaluateDesigns.Result:  # noqa: ANN001
        g = goal_handle.request
        n = len(g.designs)
        out = EvaluateDesigns.Result()
        try:
            cfg = self.episode_config(g.mode, g.controller)
            if n == 0:  # an empty population: no episode to run, an empty answer
                goal_handle.succeed()
                return out
            x = np.array([[getattr(d, k) for k in DESIGN_NAMES] for d in g.designs], dtype=float).reshape(n, 6)
            lw = None
            if len(g.lqr_log_weights):
                _per_design("lqr_log_weights", len(g.lqr_log_weights), n, 16)
                lw = np.asarray(g.lqr_log_weights, dtype=float).reshape(n, 16)
            names = list(g.controller_param_names)
            _per_design("controller_param_values", len(g.controller_param_values), n, len(names))
            vals = np.asarray(g.controller_param_values, dtype=float).reshape(n, len(names)) if names else None
            law = {k: vals[:, j] for j, k in enumerate(names)} if vals is not None else None
            chunk = int(self.get_parameter("chunk").value)
            if self._engine is None:
                res = evaluate(x, cfg, lqr_log_weights=lw, law_values=law, chunk=chunk)
                results = [dict(r) for r in res.to_dicts()]
            else:
                results = evaluate_on_engine(self._engine, x, self._shared(cfg),
                                             lqr_log_weights=lw, law_values=law, chunk=chunk)
        except (SuspError, ValueError) as exc:
            self.get_logger().error(f"batch {g.batch_id}: {exc}")
            goal_handle.abort()
            return out
        steps = int(round(cfg.duration * cfg.fs))
        out.results = [result_to_msg(r, g.batch_id, cfg.duration, cfg.duration, steps) for r in results]
        goal_handle.publish_feedback(EvaluateDesigns.Feedback(done=n, total=n))
        goal_handle.succeed()
        return out

    def _shared(self, cfg: EpisodeConfig) -> EpisodeConfig:
        """The episode sent to the Dask workers: the same object while it is equal (scattered once)."""
        if self._cfg is None or self._cfg != cfg:
            self._cfg = cfg
        return self._cfg

    def destroy_node(self) -> None:
        if self._engine is not None:
            self._engine.close()
            self._engine = None
        super().destroy_node()


def _per_design(field: str, size: int, n: int, each: int) -> None:
    """A goal's flat per-design array must hold ``each`` values for every one of its ``n`` designs."""
    if size != n * each:
        raise SuspError(f"{field} has {size} values for {n} designs ({each} per design)")


def main(args: list[str] | None = None) -> int:
    return run_node(EvaluatorNode, SPECS, NODE, args)
