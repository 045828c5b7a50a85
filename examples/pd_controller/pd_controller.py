#!/usr/bin/env python3
"""A third-party controller for susp_ros: PD on body bounce, a plain rclpy node.

It imports nothing from ``susp_ros`` (only rclpy and the ``susp_interfaces``
messages) and follows docs/controller_contract.md:

* serves ``/controller/reset_episode`` (susp_interfaces/srv/ResetEpisode) and
  answers with ``command_every`` = plant_rate / rate;
* subscribes ``/vehicle_state``, publishes ``/actuator_command`` (reliable,
  volatile, keep-last 10000);
* answers every ``command_every``-th state k of the current active episode
  with a command stamped like the state (same header, episode_id, step k).

Law: the same force at every corner, ``F_i = -(kp Z + kd Z')`` (N), with the
body bounce Z (m) and its rate Z' (m/s) from the state vector (x[2], x[3]),
clipped to +-force_limit when that is > 0.

Run it in place of the ``controller`` node::

    susp sim --design paper-ga-active --mode active \
        --controller-node "python examples/pd_controller/pd_controller.py --ros-args -p kd:=3000.0"
"""
from __future__ import annotations

import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from susp_interfaces.msg import ActuatorCommand, VehicleState
from susp_interfaces.srv import ResetEpisode


def lockstep_qos() -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class PdController(Node):
    """PD control of body bounce."""

    def __init__(self) -> None:
        super().__init__("pd_controller")
        self.declare_parameter("kp", 0.0)          # N/m
        self.declare_parameter("kd", 2000.0)       # N s/m
        self.declare_parameter("rate", 1000.0)     # Hz, must divide the plant rate
        self.declare_parameter("force_limit", 0.0)  # N, 0 = none
        self._lock = threading.Lock()
        self._episode: int | None = None
        self._every = 1
        self._gains = (0.0, 0.0, 0.0)
        self._pub = self.create_publisher(ActuatorCommand, "/actuator_command", lockstep_qos())
        self.create_subscription(VehicleState, "/vehicle_state", self.state_callback, lockstep_qos())
        self.create_service(ResetEpisode, "/controller/reset_episode", self.reset_callback)

    def reset_callback(self, req: ResetEpisode.Request, resp: ResetEpisode.Response) -> ResetEpisode.Response:
        with self._lock:
            rate = float(self.get_parameter("rate").value)
            ratio = req.plant_rate / rate
            if rate <= 0 or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                resp.success = False
                resp.message = f"rate {rate:g} Hz does not divide the plant rate {req.plant_rate:g} Hz"
                self._episode = None
                return resp
            self._every = int(round(ratio))
            self._gains = (float(self.get_parameter("kp").value), float(self.get_parameter("kd").value),
                           float(self.get_parameter("force_limit").value))
            self._episode = int(req.episode_id) if req.mode == "active" else None
            t0 = time.monotonic()  # the plant must hear the first command: wait until it subscribed
            while self._pub.get_subscription_count() == 0 and time.monotonic() - t0 < 5.0:
                time.sleep(0.01)
            resp.success = True
            resp.command_every = self._every
            return resp

    def state_callback(self, msg: VehicleState) -> None:
        with self._lock:
            if self._episode is None or msg.episode_id != self._episode or msg.step % self._every:
                return
            kp, kd, limit = self._gains
            f = -(kp * msg.x[2] + kd * msg.x[3])
            saturated = limit > 0 and abs(f) > limit
            if saturated:
                f = max(-limit, min(limit, f))
            cmd = ActuatorCommand()
            cmd.header = msg.header
            cmd.episode_id = msg.episode_id
            cmd.step = msg.step
            cmd.force = [f, f, f, f]
            cmd.saturated = saturated
            self._pub.publish(cmd)


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    node = PdController()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
