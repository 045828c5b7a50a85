"""``iso_metrics`` node: ISO 2631-1 and Table 3 metrics of the running episode.

Subscribes to ``/vehicle_state``; feeds the core's
:class:`~susp_ros.core.metrics.EpisodeAccumulator` (the very code the batch
evaluator runs; its ISO 2631-1 values are the one streaming implementation,
:class:`~susp_ros.core.iso2631.MetricSums`) with the outputs of the recorded
state x, road elevation and actuator force of every sample, in blocks of
``block`` samples; publishes running values on
``/iso_metrics/progress`` every ``progress_period`` sim seconds and, after the
last sample of the episode (N = duration * plant rate, both from the plant's
reset request), the complete ``/episode_result``.  The vehicle and the design
come from the reset request (the plant owns them); this node's own parameters
are only the penalty factor and its reporting settings.

The samples go to the core's :class:`~susp_ros.core.evaluate.RecordedEpisode` (what ``susp bag metrics``
computes from a bag): with an element of the nonlinear car on (the request's ``car``), the outputs are the
corrected ones (:func:`~susp_ros.core.nonlinear.corrected_outputs`, with the ``element_force`` of each
state), as the batch evaluator computes them; every episode's result has the per-wheel contact, the
travel beyond the stops and the validity lines of :class:`~susp_ros.core.evaluate.EpisodeWatch`, computed
from the states as they come, and the request's ``car`` (the bag's record of the elements).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from susp_interfaces.msg import EpisodeProgress, EpisodeResult, VehicleState
from susp_interfaces.srv import ResetEpisode

from ..core.evaluate import RecordedEpisode
from ..core.iso2631 import comfort_label
from ..core.metrics import Limits
from ..core.plan import EpisodePlan
from ..dds import flush, wait_matched
from ..errors import SuspError
from ..topics import TOPIC_PROGRESS, TOPIC_RESULT, TOPIC_STATE, reset_service_name
from . import wire
from .base import SuspNode
from .convert import design_from_msg, options_from_msg, result_to_msg, stamp, vehicle_from_msg
from .lane import Lane
from .params import ParamSpec, node_specs
from .qos import result_qos, small_qos
from .runner import run_node

NODE = "iso_metrics"
SPECS: list[ParamSpec] = node_specs("iso_metrics")


class IsoMetricsNode(SuspNode):
    """Accumulates the episode metrics online and publishes the episode result."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        RecordedEpisode.load_kernels()  # before the reset service: the first block does not wait for numba
        self.lane = Lane(self)
        self._lock = self.lane.lock  # the lane thread and the executor take turns
        # the states as their bytes (wire): no Python message per state
        self.lane.subscribe(VehicleState, TOPIC_STATE, self.state_callback, self.lockstep_qos(), raw=True)
        self._pub_progress = self.create_publisher(EpisodeProgress, TOPIC_PROGRESS, small_qos())
        self._pub_result = self.create_publisher(EpisodeResult, TOPIC_RESULT, result_qos())
        self.create_service(ResetEpisode, reset_service_name(NODE), self.reset_callback)
        self._episode: int | None = None
        self.lane.start()

    def reset_callback(self, req: ResetEpisode.Request, resp: ResetEpisode.Response) -> ResetEpisode.Response:
        with self._lock:
            return self._reset(req, resp)

    def _reset(self, req: ResetEpisode.Request, resp: ResetEpisode.Response) -> ResetEpisode.Response:
        try:
            self._design = design_from_msg(req.design)
            plan = EpisodePlan.for_plant(vehicle_from_msg(req.vehicle), self._design, req.mode,
                                         float(req.plant_rate), float(req.duration),
                                         limits=Limits(alpha=float(self.get_parameter("alpha").value)),
                                         options=options_from_msg(req.car))
            rec = RecordedEpisode(plan)
        except SuspError as exc:
            resp.success, resp.message = False, str(exc)
            self._episode = None
            return resp
        self._rec = rec
        self._car = req.car  # the elements, with the result (a bag's record of them)
        self._fs = float(req.plant_rate)
        self._n_steps = int(round(float(req.duration) * self._fs))
        self._duration = float(req.duration)
        self._block = int(self.get_parameter("block").value)
        self._progress_every = max(1, int(round(float(self.get_parameter("progress_period").value) * self._fs)))
        self._buf: list[np.ndarray] = []
        self._next = 0
        self._episode = int(req.episode_id)
        # a recorder or echo that joined before this episode gets its progress and result
        wait_matched(self, [(self._pub_result, TOPIC_RESULT), (self._pub_progress, TOPIC_PROGRESS)])
        resp.success = True
        return resp

    def state_callback(self, data: bytes) -> None:
        with self._lock:
            self._on_state(wire.STATE.read(data))

    def _on_state(self, msg: Any) -> None:
        step = int(msg["step"])
        if self._episode is None or int(msg["episode_id"]) != self._episode:
            return
        if step != self._next:
            self.warn_throttled("gap", f"episode {self._episode}: expected state {self._next}, got {step}")
            if step < self._next:
                return
        row = np.concatenate([msg["x"], msg["road_elevation"], msg["actuator_force"], msg["element_force"]])
        if not np.all(np.isfinite(row)):
            self.warn_throttled("nan", f"state {step} has a non-finite value; the episode will be infeasible")
        self._buf.append(row)
        self._next = step + 1
        last = step >= self._n_steps
        if len(self._buf) >= self._block or last:
            self._flush()
        if step % self._progress_every == 0:
            self._publish_progress(msg, step)
        if last:
            self._finish(step)

    def _flush(self) -> None:
        if not self._buf:
            return
        a = np.array(self._buf)
        self._buf = []
        self._rec.update(a[:, :16], a[:, 16:20], a[:, 20:24], a[:, 24:28])

    def _publish_progress(self, msg: Any, step: int) -> None:
        self._flush()
        r = self._rec.running()
        p = EpisodeProgress()
        p.header.stamp.sec, p.header.stamp.nanosec = int(msg["sec"]), int(msg["nanosec"])
        p.episode_id = int(msg["episode_id"])
        p.progress = step / max(self._n_steps, 1)
        p.seat_wrms_so_far = float(r["seat_wrms"][0])
        p.body_wrms_so_far = float(r["body_wrms"][0])
        p.seat_running_rms = float(r["seat_running_rms"][0])
        p.seat_acc_max_so_far = float(r["seat_acc_max"][0])
        p.comfort = comfort_label(p.seat_wrms_so_far)
        self._pub_progress.publish(p)

    def _finish(self, step: int) -> None:
        self._flush()
        r = self._rec.result()
        out = result_to_msg(r, self._episode or 0, step / self._fs, self._duration, step)
        out.header.stamp = stamp(step / self._fs)
        out.car = self._car
        self._pub_result.publish(out)
        # a recorder or echo gets the progress and the result even if this node is stopped right after
        flush(self, [(self._pub_result, TOPIC_RESULT), (self._pub_progress, TOPIC_PROGRESS)],
              float(self.get_parameter("flush_timeout").value), f"episode {self._episode}: ")
        self.get_logger().info(f"episode {self._episode}: seat_wrms {r['seat_wrms']:.4f} m/s^2, "
                               f"objective {r['objective']:.4f}, feasible {r['feasible']}")
        self._episode = None


def main(args: list[str] | None = None) -> int:
    return run_node(IsoMetricsNode, SPECS, NODE, args)
