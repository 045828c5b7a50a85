"""``road_profile`` node: publishes the road input under the four wheels on sim time.

On ``/road_profile/reset_episode`` it builds the configured road (parameters
``road.type`` and ``road.<type>.<key>``; the axle distances a and b of the
vehicle in the plant's reset request give the wheelbase delay), samples the whole episode with the core (the same
samples the batch evaluator uses) and then publishes sample k (stamp t_k = k dt) on
``/road_input`` as soon as the plant's ``/clock`` has reached t_k - lookahead
(``lookahead`` steps, default 200): the plant never waits for the road, and
the road stays close to sim time for anyone watching.
"""
from __future__ import annotations

import numpy as np
from rosgraph_msgs.msg import Clock as ClockMsg
from susp_interfaces.msg import RoadInput
from susp_interfaces.srv import ResetEpisode

from ..config import road_from_flat
from ..core import road as road_mod
from ..dds import flush, wait_matched
from ..errors import SuspError
from ..topics import TOPIC_CLOCK, TOPIC_ROAD, reset_service_name
from . import wire
from .base import SuspNode
from .convert import stamp_to_sec
from .params import ParamSpec, node_specs
from .qos import lockstep_qos, small_qos
from .runner import run_node

NODE = "road_profile"

SPECS: list[ParamSpec] = node_specs("road_profile")


class RoadProfileNode(SuspNode):
    """Publishes the road samples of the current episode ahead of the clock."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        depth = int(self.get_parameter("qos_depth").value)
        self._pub = self.create_publisher(RoadInput, TOPIC_ROAD, lockstep_qos(depth))
        self._road = wire.RoadWriter()
        self.create_subscription(ClockMsg, TOPIC_CLOCK, self.clock_callback, small_qos())
        self.create_service(ResetEpisode, reset_service_name(NODE), self.reset_callback)
        self._q: np.ndarray | None = None
        self._qd: np.ndarray | None = None
        self._next = 0
        self._episode = 0
        self._dt = 1e-3

    def build_road(self, a: float, b: float) -> road_mod.Road:
        """The road of the current parameters for axle distances ``a``, ``b`` (raises SuspError with the bad key)."""
        return road_from_flat(self.snapshot(), a, b)

    def reset_callback(self, req: ResetEpisode.Request, resp: ResetEpisode.Response) -> ResetEpisode.Response:
        try:
            road = self.build_road(float(req.vehicle.a), float(req.vehicle.b))
            _, q, qd = road_mod.sample_road(road, float(req.duration), float(req.plant_rate))
        except SuspError as exc:
            resp.success, resp.message = False, f"road: {exc}"
            return resp
        self._q, self._qd = q, qd
        self._dt = 1.0 / float(req.plant_rate)
        self._episode = int(req.episode_id)
        self._next = 0
        wait_matched(self, [(self._pub, TOPIC_ROAD)])
        self._publish_until(int(self.get_parameter("lookahead").value))
        resp.success = True
        return resp

    def clock_callback(self, msg: ClockMsg) -> None:
        if self._q is None:
            return
        k = int(round(stamp_to_sec(msg.clock) / self._dt))
        self._publish_until(k + int(self.get_parameter("lookahead").value))

    def _publish_until(self, k_last: int) -> None:
        q, qd = self._q, self._qd
        assert q is not None and qd is not None
        k_last = min(k_last, q.shape[0] - 1)
        while self._next <= k_last:
            k = self._next
            self._pub.publish(self._road(self._episode, k, k * self._dt, q[k], qd[k]))  # its bytes (wire)
            self._next += 1
            if self._next == q.shape[0]:  # the episode's last sample: every reader gets the whole road
                flush(self, [(self._pub, TOPIC_ROAD)], float(self.get_parameter("flush_timeout").value),
                      f"episode {self._episode}: ")


def main(args: list[str] | None = None) -> int:
    return run_node(RoadProfileNode, SPECS, NODE, args)
