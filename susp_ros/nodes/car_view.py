"""``car_view`` node: the car as ``visualization_msgs/MarkerArray`` on ``car_markers`` (RViz, Foxglove).

Subscribes to ``vehicle_state`` and ``road_input``; for every state whose sim
time has reached the next multiple of ``1 / rate`` it publishes one
``MarkerArray`` stamped with that state's stamp, in the car frame
(``frame_id``, default ``car``; x forward, y left, z up): the body box posed by
bounce, pitch and roll, the four wheels at their heights, the seat, the
suspension and tyre lines between body, wheel and road, the road under each
wheel behind and ahead (from the road samples received; the road node
publishes ahead of the clock) and the actuator forces as arrows
(``force_scale`` m/N).  Every position is :func:`susp_ros.core.scene.car_scene`'s;
this node only fills messages.  Where ``tf2_msgs`` is importable (every ROS
install) it also publishes on ``/tf``: ``fixed_frame`` -> ``frame_id`` moving
along the road (x = speed t, the speed of the ``road.*`` parameters), the body
``base_link`` and one frame per wheel.

Not part of the lockstep: its subscriptions are best-effort keep-last (a
best-effort reader is never waited for by a reliable writer, nor by the
graph's end-of-episode acknowledgement wait), it has no reset service, and an
episode never waits for it; a ``car_view`` that starts late or stalls only
misses states.  The vehicle geometry comes from its ``vehicle.*`` parameters
(the same parameter files as the graph), not from the plant's reset.
"""
from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import ColorRGBA
from susp_interfaces.msg import RoadInput, VehicleState
from visualization_msgs.msg import Marker, MarkerArray

from ..bag.typesupport import stamp_reader, step_reader
from ..config import road_from_flat
from ..core.params import Vehicle
from ..core.scene import CORNER_NAMES, CarScene, SceneGeometry, car_scene, road_profiles
from ..errors import SuspError
from ..topics import CAR_FRAME, TOPIC_MARKERS, TOPIC_ROAD, TOPIC_STATE, VIEW_NODE
from .base import SuspNode
from .convert import stamp_to_sec
from .lane import take_queued
from .params import ParamSpec, node_specs
from .runner import run_node

try:  # every ROS install has tf2_msgs; the PyPI wheels here do not
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the install
    TFMessage = None

__all__ = ["CarViewNode", "main", "SPECS", "scene_markers", "view_qos"]

NODE = VIEW_NODE
SPECS: list[ParamSpec] = node_specs(NODE)

_COLORS = {"body": (0.25, 0.45, 0.85, 0.55), "seat": (0.95, 0.6, 0.1, 0.9), "wheel": (0.1, 0.1, 0.1, 0.9),
           "suspension": (0.2, 0.75, 0.3, 1.0), "tyre": (0.6, 0.6, 0.6, 1.0), "force": (0.9, 0.15, 0.15, 1.0),
           "road": (0.45, 0.3, 0.2, 1.0)}
#: rotation of a cylinder (axis z) onto the wheel axle (y): 90 deg about x
_AXLE = (np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5))


def view_qos(depth: int) -> QoSProfile:
    """Best-effort, volatile, keep-last(depth): never waited for by the lockstep's reliable writers."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def _color(name: str) -> ColorRGBA:
    r, g, b, a = _COLORS[name]
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _point(p: np.ndarray) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _marker(header: Any, ns: str, mid: int, kind: int, color: str) -> Marker:
    m = Marker()
    m.header = header
    m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color = _color(color)
    return m


def scene_markers(header: Any, scene: CarScene, geometry: SceneGeometry, profiles: list[np.ndarray]) -> MarkerArray:
    """The markers of one scene (namespaces body, seat, wheels, suspension, tyres, forces, road)."""
    out = MarkerArray()
    body = _marker(header, "body", 0, Marker.CUBE, "body")
    body.pose.position = _point(scene.body_position)
    qx, qy, qz, qw = (float(v) for v in scene.body_quaternion)
    body.pose.orientation.x, body.pose.orientation.y, body.pose.orientation.z, body.pose.orientation.w = qx, qy, qz, qw
    body.scale.x, body.scale.y, body.scale.z = (float(v) for v in scene.body_size)
    seat = _marker(header, "seat", 0, Marker.CUBE, "seat")
    seat.pose.position = _point(scene.seat)
    seat.scale.x = seat.scale.y = seat.scale.z = geometry.seat_size
    out.markers = [body, seat]
    for i in range(4):
        w = _marker(header, "wheels", i, Marker.CYLINDER, "wheel")
        w.pose.position = _point(scene.wheels[i])
        w.pose.orientation.x, w.pose.orientation.y, w.pose.orientation.z, w.pose.orientation.w = _AXLE
        w.scale.x = w.scale.y = 2.0 * geometry.wheel_radius
        w.scale.z = geometry.wheel_width
        w.text = CORNER_NAMES[i]
        out.markers.append(w)
    susp = _marker(header, "suspension", 0, Marker.LINE_LIST, "suspension")
    susp.scale.x = 0.04
    susp.points = [_point(p) for i in range(4) for p in (scene.corners[i], scene.wheels[i])]
    tyre = _marker(header, "tyres", 0, Marker.LINE_LIST, "tyre")
    tyre.scale.x = 0.03
    tyre.points = [_point(p) for i in range(4) for p in (scene.wheels[i], scene.contacts[i])]
    out.markers += [susp, tyre]
    for i in range(4):
        a = _marker(header, "forces", i, Marker.ARROW, "force")
        a.scale.x, a.scale.y, a.scale.z = 0.03, 0.07, 0.08  # shaft and head diameters, head length
        a.points = [_point(scene.forces[i, 0]), _point(scene.forces[i, 1])]
        out.markers.append(a)
    for i, prof in enumerate(profiles):
        r = _marker(header, "road", i, Marker.LINE_STRIP, "road")
        r.scale.x = 0.03
        r.points = [_point(p) for p in prof]
        out.markers.append(r)
    return out


class CarViewNode(SuspNode):
    """Publishes the car's markers (and /tf where tf2_msgs exists) at ``rate`` Hz of sim time."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        self._vehicle: Vehicle = self.vehicle()
        try:
            self._speed = float(road_from_flat(self.snapshot(), self._vehicle.a, self._vehicle.b).speed)
        except (SuspError, AttributeError) as exc:
            self._speed = 20.0
            self.get_logger().warning(f"cannot build the road from road.* ({exc}); drawing at 20 m/s")
        self._frame = str(self.get_parameter("frame_id").value)
        self._fixed = str(self.get_parameter("fixed_frame").value)
        self._pub = self.create_publisher(MarkerArray, TOPIC_MARKERS, 100)
        self._tf = self.create_publisher(TFMessage, "/tf", 100) if TFMessage is not None else None
        # raw: a state is deserialized only when it is drawn, a road sample only when it is kept; each
        # callback takes what is queued (rclpy's executor alone takes one message per wake-up)
        self._state_stamp = stamp_reader(VehicleState)
        self._road_step = step_reader(RoadInput)
        self._subs = [self.create_subscription(VehicleState, TOPIC_STATE, self._raw(self._state_raw), view_qos(20),
                                               raw=True),
                      self.create_subscription(RoadInput, TOPIC_ROAD, self._raw(self._road_raw), view_qos(1000),
                                               raw=True)]
        for sub in self._subs:
            sub.callback.holder.append(sub)
        self._road: deque[tuple[int, float, np.ndarray]] = deque()  # (step, t, Q) of the current episode
        self._episode: int | None = None
        self._next_t = 0.0
        self.published = 0

    def _raw(self, handle: Any) -> Any:
        holder: list[Any] = []

        def callback(data: bytes) -> None:
            handle(data)
            if holder:
                take_queued(holder[0], handle, limit=2000, quiet=True)

        callback.holder = holder  # type: ignore[attr-defined]
        return callback

    def _state_raw(self, data: bytes) -> None:
        ns, episode = self._state_stamp(data)
        if ns is None:
            return
        if episode == self._episode and ns * 1e-9 + 1e-9 < self._next_t:
            return  # not due: never deserialized
        self.state_callback(deserialize_message(data, VehicleState))

    def _road_raw(self, data: bytes) -> None:
        es = self._road_step(data) if self._road_step is not None else None
        if es is None:
            return
        if es[0] == self._episode and es[1] % int(self.get_parameter("road_stride").value):
            return
        self.road_callback(deserialize_message(data, RoadInput))

    def road_callback(self, msg: RoadInput) -> None:
        if msg.episode_id != self._episode:
            self._road.clear()
            self._episode = msg.episode_id
            self._next_t = 0.0
        stride = int(self.get_parameter("road_stride").value)
        if msg.step % stride == 0:
            self._road.append((int(msg.step), stamp_to_sec(msg.header.stamp), np.array(msg.elevation)))

    def state_callback(self, msg: VehicleState) -> None:
        t = stamp_to_sec(msg.header.stamp)
        if msg.episode_id != self._episode:
            self._road.clear()
            self._episode = msg.episode_id
            self._next_t = 0.0
        period = 1.0 / float(self.get_parameter("rate").value)
        if t + 1e-9 < self._next_t:
            return
        self._next_t = (np.floor(t / period + 1e-9) + 1.0) * period
        x = np.asarray(msg.x, dtype=float)
        if not np.all(np.isfinite(x)):
            self.warn_throttled("nan", f"state {msg.step} is not finite: not drawn")
            return
        geometry = SceneGeometry(force_scale=float(self.get_parameter("force_scale").value))
        scene = car_scene(self._vehicle, x, np.asarray(msg.road_elevation), np.asarray(msg.actuator_force), t,
                          self._speed, geometry)
        behind = float(self.get_parameter("road_behind").value)
        while self._road and self._speed * (t - self._road[0][1]) > behind:
            self._road.popleft()
        if self._road:
            times = np.array([r[1] for r in self._road])
            elev = np.array([r[2] for r in self._road])
        else:
            times, elev = np.zeros(0), np.zeros((0, 4))
        profiles = road_profiles(self._vehicle, times, elev, t, self._speed, behind,
                                 float(self.get_parameter("road_ahead").value))
        header = msg.header
        header.frame_id = self._frame
        self._pub.publish(scene_markers(header, scene, geometry, profiles))
        if self._tf is not None:
            self._tf.publish(self._transforms(header, scene))
        self.published += 1

    def _transforms(self, header: Any, scene: CarScene) -> Any:
        def tf(parent: str, child: str, p: np.ndarray, q: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)) -> Any:
            m = TransformStamped()
            m.header.stamp = header.stamp
            m.header.frame_id, m.child_frame_id = parent, child
            m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = (float(v) for v in p)
            r = m.transform.rotation
            r.x, r.y, r.z, r.w = (float(v) for v in q)
            return m

        out = [tf(self._fixed, self._frame, np.array([scene.travel, 0.0, 0.0])),
               tf(self._frame, CAR_FRAME, scene.body_position, tuple(scene.body_quaternion))]
        out += [tf(self._frame, f"wheel_{n}", scene.wheels[i]) for i, n in enumerate(CORNER_NAMES)]
        return TFMessage(transforms=out)


def main(args: list[str] | None = None) -> int:
    return run_node(CarViewNode, SPECS, NODE, args)
