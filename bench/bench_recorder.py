"""Recorder benchmark: can the ``recorder`` node keep up with the lockstep topics, without drops?

A publisher process publishes ``--count`` messages on each of ``/clock``,
``/road_input``, ``/vehicle_state`` and ``/actuator_command`` (the 1 kHz
lockstep topics of an episode), either as fast as it can (``--rate 0``) or
paced at ``--rate`` Hz per topic, then the episode's ``/episode_result``.  A
``recorder`` process (the installed node, one bag per episode) records
them.  The script counts the messages in the bag per topic, and reports the
recorder's write rate (messages / wall time between its first and last
write, from its log) and the publisher's rate.

Run (after ``make setup``)::

    bash scripts/with_ros_env.sh python bench/bench_recorder.py --count 10000 --rate 0
    bash scripts/with_ros_env.sh python bench/bench_recorder.py --count 10000 --rate 1000

Prints one JSON object; exit code 1 if any message was dropped.
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

TOPICS = ("/clock", "/road_input", "/vehicle_state", "/actuator_command")


def publisher(count: int, rate: float, out: Path) -> None:
    """Child process: publish ``count`` messages per topic (serialized once, published raw)."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from susp_interfaces.msg import ActuatorCommand, EpisodeResult, RoadInput, VehicleState

    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    rqos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
    types = {"/clock": Clock, "/road_input": RoadInput, "/vehicle_state": VehicleState,
             "/actuator_command": ActuatorCommand}
    pubs = {t: node.create_publisher(c, t, qos) for t, c in types.items()}
    rpub = node.create_publisher(EpisodeResult, "/episode_result", rqos)
    deadline = time.monotonic() + 30
    while any(p.get_subscription_count() < 1 for p in [*pubs.values(), rpub]):
        if time.monotonic() > deadline:
            raise SystemExit("bench publisher: the recorder did not subscribe within 30 s")
        rclpy.spin_once(node, timeout_sec=0.02)
    time.sleep(0.5)
    # pre-serialize so that the benchmark measures the recorder, not message construction
    frames = []
    for k in range(count):
        sec, nsec = divmod(k * 1_000_000, 1_000_000_000)
        row = []
        for t, c in types.items():
            m = c()
            stamp = m.clock if t == "/clock" else m.header.stamp
            stamp.sec, stamp.nanosec = sec, nsec
            if t != "/clock":
                m.episode_id = 1
                m.step = k
            row.append((pubs[t], serialize_message(m)))
        frames.append(row)
    period = 1.0 / rate if rate > 0 else 0.0
    t0 = time.monotonic()
    for k, row in enumerate(frames):
        for pub, data in row:
            pub.publish(data)
        if period:
            due = t0 + (k + 1) * period
            while time.monotonic() < due:
                pass
    t1 = time.monotonic()
    res = EpisodeResult(episode_id=1, success=True, mode="passive")
    res.header.stamp.sec, res.header.stamp.nanosec = divmod(count * 1_000_000, 1_000_000_000)
    rpub.publish(res)  # right away: the recorder's first-to-last write time then spans the data only
    for p in [*pubs.values(), rpub]:  # stay until everything is delivered
        p.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
    time.sleep(0.3)
    out.write_text(json.dumps({"publish_s": t1 - t0, "published": count * len(types)}))
    node.destroy_node()
    rclpy.try_shutdown()


def run(count: int, rate: float, compression: str) -> dict[str, object]:
    """Run publisher + recorder once; return the measured numbers."""
    from susp_ros.bag.reader import BagReader
    from susp_ros.rosenv import NodeProcess, ros_env

    env = ros_env()
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        d = Path(tmp)
        topics = "[" + ",".join(f"'{t}'" for t in (*TOPICS, "/episode_result")) + "]"
        rec = NodeProcess("recorder", ["--ros-args", "-p", f"output_dir:={d / 'bags'}", "-p", f"topics:={topics}",
                                       "-p", "close_delay:=0.2", "-p", f"compression:={compression}"],
                          env=env, log=d / "recorder.log")
        try:
            pub_out = d / "pub.json"
            subprocess.run([sys.executable, __file__, "--publisher", "--count", str(count), "--rate", str(rate),
                            "--out", str(pub_out)], env=env, check=True, timeout=300)
            bag = d / "bags" / "episode_1.mcap"
            end = time.monotonic() + 60
            while time.monotonic() < end and "closed" not in (d / "recorder.log").read_text():
                time.sleep(0.05)
        finally:
            rc = rec.stop()
        log = (d / "recorder.log").read_text()
        pub = json.loads(pub_out.read_text())
        with BagReader(bag) as r:
            counts = {t: r.topics[t].message_count if t in r.topics else 0 for t in TOPICS}
            size = bag.stat().st_size
        m = re.search(r"\((\d+) messages, first to last written in ([0-9.]+) s wall\)", log)
        n, span = (int(m.group(1)), float(m.group(2))) if m else (0, 0.0)
    recorded = sum(counts.values())
    return {
        "count_per_topic": count,
        "rate_hz_per_topic": rate or "full speed",
        "published": pub["published"],
        "recorded": recorded,
        "dropped": pub["published"] - recorded,
        "per_topic": counts,
        "publisher_msgs_per_s": round(pub["published"] / pub["publish_s"], 1),
        "recorder_msgs_per_s": round(n / span, 1) if span > 0 else None,
        "recorder_wall_s": round(span, 3),
        "bag_bytes": size,
        "compression": compression,
        "recorder_exit_code": rc,
        "recorder_warnings": [ln for ln in log.splitlines() if "[WARN]" in ln][:8],
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=10000, help="messages per topic (default 10000: a 10 s episode)")
    p.add_argument("--rate", type=float, default=0.0, help="Hz per topic; 0 = as fast as possible (default)")
    p.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))
    p.add_argument("--publisher", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.publisher:
        publisher(a.count, a.rate, a.out)
        return 0
    result = run(a.count, a.rate, a.compression)
    print(json.dumps(result, indent=2))
    return 0 if result["dropped"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
