"""Child process for the bag tests: publishes known messages, or subscribes and logs arrivals.

Run as ``python tests/bag/bag_helper.py MODE ...`` in an environment from
``susp_ros.rosenv.ros_env()``.  Modes:

``mixed OUT --count N [--episode E] [--rate HZ] [--no-result] [--skip K1,K2]``
    Publishes N messages on each of /clock, /road_input, /vehicle_state
    (episode E) and /chatter (std_msgs/String, no stamp), then the
    /episode_result of episode E; writes what it published (topic, type,
    serialized hex, in publish order) to OUT as JSON.  ``--skip`` leaves
    step k out of /vehicle_state (a gap the recorder must warn about).
``episode OUT --duration S --fs HZ --design NAME``
    Simulates one passive episode with the core and publishes its
    VehicleState messages (from ``time_histories``) and an EpisodeResult
    (from ``evaluate_one``); writes the arrays' source config to OUT.
``listen OUT --topics T1,T2 --count N [--timeout S]``
    Subscribes (raw, reliable) and writes every arrival (topic, hex, reception
    time and source time in s, both stamped by DDS) to OUT when N messages
    arrived or the timeout passed.

Every publisher waits until a subscriber has matched before publishing and
for all messages to be acknowledged before exiting.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from waiting import poll_until, sleep_until, spin_for  # noqa: E402

LOCKSTEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)
RESULT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _wait_matched(node: Node, pubs: list[Any], timeout: float = 15.0) -> None:
    if not poll_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs), timeout,
                      step=lambda: rclpy.spin_once(node, timeout_sec=0.02)):
        raise SystemExit(f"bag_helper: no subscriber matched within {timeout:.0f} s")


def _finish(node: Node, pubs: list[Any]) -> None:
    for p in pubs:
        p.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
    # acked: every reader has the data; a short window lets this process answer the last heartbeats
    spin_for(0.3, lambda: rclpy.spin_once(node, timeout_sec=0.05))


def _stamp(msg: Any, ns: int) -> None:
    msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)


MIXED_TYPES = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/road_input": "susp_interfaces/msg/RoadInput",
    "/vehicle_state": "susp_interfaces/msg/VehicleState",
    "/chatter": "std_msgs/msg/String",
}


def mixed_messages(k: int, episode: int) -> list[tuple[str, Any]]:
    """The k-th message of every mixed topic (deterministic: tests rebuild them)."""
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    from susp_interfaces.msg import RoadInput, VehicleState

    ns = 1_000_000 * k + 17
    c = Clock()
    _stamp(c.clock, ns)
    r = RoadInput(episode_id=episode, step=k, elevation=[0.001 * k, 0.0, -0.5, 1e-9 * k])
    r.header.frame_id = "road"
    _stamp(r.header.stamp, ns)
    v = VehicleState(episode_id=episode, step=k, seat_acceleration=0.25 * k)
    v.header.frame_id = "base_link" + "_" * (k % 4)  # varying string length: padding before episode_id
    _stamp(v.header.stamp, ns)
    v.x = [float(k) + i for i in range(16)]
    return [("/clock", c), ("/road_input", r), ("/vehicle_state", v), ("/chatter", String(data=f"chatter {k}"))]


def mixed_result(episode: int, count: int) -> Any:
    """The EpisodeResult closing a mixed episode."""
    from susp_interfaces.msg import EpisodeResult

    res = EpisodeResult(episode_id=episode, success=True, mode="passive", duration=count * 1e-3,
                        steps=count, seat_wrms=0.3, objective=0.3, feasible=True)
    res.design.kp, res.design.cp, res.design.kf = 98935.0, 615.0, 96861.0
    res.design.cf, res.design.kr, res.design.cr = 2460.0, 52310.0, 2281.0
    _stamp(res.header.stamp, 1_000_000 * count)
    return res


def mixed(args: argparse.Namespace) -> None:
    from susp_interfaces.msg import EpisodeResult

    from susp_ros.bag.typesupport import import_message_type

    node = rclpy.create_node("bag_helper_mixed")
    pubs = {t: node.create_publisher(import_message_type(ty), t, LOCKSTEP) for t, ty in MIXED_TYPES.items()}
    res_pub = node.create_publisher(EpisodeResult, "/episode_result", RESULT)
    _wait_matched(node, [*pubs.values(), res_pub])
    out: list[tuple[str, str, str]] = []
    skip = {int(x) for x in args.skip.split(",") if x}
    period = 1.0 / args.rate if args.rate > 0 else 0.0
    t0 = time.monotonic()
    for k in range(args.count):
        for topic, msg in mixed_messages(k, args.episode):
            if topic == "/vehicle_state" and k in skip:
                continue
            data = serialize_message(msg)
            pubs[topic].publish(data)
            if not args.no_out:
                out.append((topic, MIXED_TYPES[topic], data.hex()))
        if period:
            sleep_until(t0 + (k + 1) * period)
    _finish(node, list(pubs.values()))
    if not args.no_result:
        data = serialize_message(mixed_result(args.episode, args.count))
        res_pub.publish(data)
        out.append(("/episode_result", "susp_interfaces/msg/EpisodeResult", data.hex()))
        _finish(node, [res_pub])
    Path(args.out).write_text(json.dumps({"messages": out}))
    node.destroy_node()


def episode(args: argparse.Namespace) -> None:
    import numpy as np
    from susp_interfaces.msg import EpisodeResult, VehicleState

    from susp_ros.core.evaluate import EpisodeConfig, evaluate_one, time_histories
    from susp_ros.core.params import load_design

    design, _ = load_design(args.design)
    cfg = EpisodeConfig(mode="passive", fs=args.fs, duration=args.duration)
    t, y = time_histories(design, cfg)
    r = evaluate_one(design, cfg)
    node = rclpy.create_node("bag_helper_episode")
    pub = node.create_publisher(VehicleState, "/vehicle_state", LOCKSTEP)
    res_pub = node.create_publisher(EpisodeResult, "/episode_result", RESULT)
    _wait_matched(node, [pub, res_pub])
    x = y["x"]
    for k in range(t.size):
        m = VehicleState(episode_id=args.episode_id, step=k)
        _stamp(m.header.stamp, round(t[k] * 1e9))
        m.header.frame_id = "base_link"
        m.seat_acceleration = float(y["seat_acc"][k])
        m.x = x[k].tolist()
        m.road_elevation = [float(y[f"road_{i}"][k]) for i in range(1, 5)]
        m.actuator_force = [float(y[f"force_{i}"][k]) for i in range(1, 5)]
        pub.publish(m)
    _finish(node, [pub])
    res = EpisodeResult(episode_id=args.episode_id, success=True, mode="passive", duration=args.duration,
                        steps=int(t.size - 1), objective=float(r["objective"]), feasible=bool(r["feasible"]),
                        seat_wrms=float(r["seat_wrms"]))
    for n, v in r["design"].items():
        setattr(res.design, n, float(v))
    _stamp(res.header.stamp, round(t[-1] * 1e9))
    res_pub.publish(res)
    _finish(node, [res_pub])
    Path(args.out).write_text(json.dumps({"samples": int(t.size), "x_sum": float(np.sum(x))}))
    node.destroy_node()


def listen(args: argparse.Namespace) -> None:
    from susp_ros.bag.typesupport import import_message_type

    node = rclpy.create_node("bag_helper_listen")
    got: list[tuple[str, str, float, float]] = []
    subs = []
    for entry in args.topics.split(","):
        topic, _, typ = entry.partition(":")
        cls = import_message_type(typ)

        def cb(data: bytes, info: dict[str, int], topic: str = topic) -> None:
            # reception time stamped by the DDS layer (not delayed by this Python callback), and the
            # publisher's send time
            got.append((topic, data.hex(), info["received_timestamp"] * 1e-9, info["source_timestamp"] * 1e-9))

        subs.append(node.create_subscription(cls, topic, cb, LOCKSTEP, raw=True))
    Path(args.out + ".ready").write_text("ready")
    end = time.monotonic() + args.timeout
    while len(got) < args.count and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    Path(args.out).write_text(json.dumps({"arrivals": got}))
    node.destroy_node()


def main() -> None:
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="mode", required=True)
    m = sub.add_parser("mixed")
    m.add_argument("out")
    m.add_argument("--count", type=int, default=100)
    m.add_argument("--episode", type=int, default=7)
    m.add_argument("--rate", type=float, default=0.0, help="messages per second per topic (0: full speed)")
    m.add_argument("--no-result", action="store_true", help="do not publish the episode result")
    m.add_argument("--no-out", action="store_true", help="do not keep what was published (long streams)")
    m.add_argument("--skip", default="", help="comma-separated steps left out of /vehicle_state")
    e = sub.add_parser("episode")
    e.add_argument("out")
    e.add_argument("--duration", type=float, default=3.0)
    e.add_argument("--fs", type=float, default=1000.0)
    e.add_argument("--design", default="paper-ga-passive")
    e.add_argument("--episode-id", type=int, default=11)
    s = sub.add_parser("listen")
    s.add_argument("out")
    s.add_argument("--topics", required=True, help="comma-separated topic:pkg/msg/Type")
    s.add_argument("--count", type=int, required=True)
    s.add_argument("--timeout", type=float, default=30.0)
    args = p.parse_args()
    rclpy.init()
    try:
        {"mixed": mixed, "episode": episode, "listen": listen}[args.mode](args)
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
