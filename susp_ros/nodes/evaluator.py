"""``evaluator`` node: evaluates whole populations with the core's vectorised batch evaluator.

Serves ``/<node name>/evaluate`` (``susp_interfaces/action/EvaluateDesigns``):
a goal carries the designs (and optionally per-design LQR log weights, or the
control law with per-design values of its parameters), the
result one ``EpisodeResult`` per design, in order.  The episode is defined by
the node's parameters (vehicle, road, LQR, duration, rate), the same files the
graph nodes read, so batch and graph back-ends agree.  Several evaluator
processes (``evaluator_0``, ``evaluator_1``, ... via ``--ros-args -r __node:=``)
can serve one optimiser in parallel.
"""
from __future__ import annotations

import numpy as np
from rclpy.action import ActionServer
from susp_interfaces.action import EvaluateDesigns

from ..config import episode_config_from_flat
from ..core.evaluate import EpisodeConfig, evaluate
from ..core.params import DESIGN_NAMES
from ..errors import SuspError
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
        self._server = ActionServer(self, EvaluateDesigns, f"{self.get_fully_qualified_name()}/evaluate",
                                    execute_callback=self.execute_callback)
        self.get_logger().info(f"evaluator ready: action {self.get_fully_qualified_name()}/evaluate")

    def episode_config(self, mode: str, controller: str = "lqr") -> EpisodeConfig:
        """This node's episode: its ``vehicle.*``, ``road.*`` and ``lqr.*`` parameters read as a parameter
        file's (:func:`susp_ros.config.episode_config_from_flat`), its node-level settings as the flags."""
        from ..core.control import force_limit
        from ..core.metrics import Limits

        p = self.snapshot()
        return episode_config_from_flat(p, duration=float(p["duration"]), fs=float(p["rate"]), mode=mode,
                                        controller=controller or "lqr", controller_rate=float(p["controller_rate"]),
                                        force_limit=force_limit(p["force_limit"]),
                                        limits=Limits(alpha=float(p["alpha"])))

    def execute_callback(self, goal_handle) -> EvaluateDesigns.Result:  # noqa: ANN001
        g = goal_handle.request
        n = len(g.designs)
        out = EvaluateDesigns.Result()
        try:
            cfg = self.episode_config(g.mode, g.controller)
            x = np.array([[getattr(d, k) for k in DESIGN_NAMES] for d in g.designs], dtype=float).reshape(n, 6)
            lw = None
            if len(g.lqr_log_weights):
                lw = np.asarray(g.lqr_log_weights, dtype=float).reshape(n, 16)
            names = list(g.controller_param_names)
            vals = np.asarray(g.controller_param_values, dtype=float).reshape(n, len(names)) if names else None
            law = {k: vals[:, j] for j, k in enumerate(names)} if vals is not None else None
            res = evaluate(x, cfg, lqr_log_weights=lw, law_values=law, chunk=int(self.get_parameter("chunk").value))
        except (SuspError, ValueError) as exc:
            self.get_logger().error(f"batch {g.batch_id}: {exc}")
            goal_handle.abort()
            return out
        steps = int(round(cfg.duration * cfg.fs))
        out.results = [result_to_msg(r, g.batch_id, cfg.duration, cfg.duration, steps) for r in res.to_dicts()]
        goal_handle.publish_feedback(EvaluateDesigns.Feedback(done=n, total=n))
        goal_handle.succeed()
        return out


def main(args: list[str] | None = None) -> int:
    return run_node(EvaluatorNode, SPECS, NODE, args)
