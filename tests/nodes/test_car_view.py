"""The car_view node in the real graph (separate processes over DDS): markers in the bag equal the state,
and a car_view that stalls or starts late changes nothing of an episode (issue 20).

Oracles: the recorded ``/vehicle_state`` of the same bag, decoded by an independent reader
(rosbags, types built only from the schemas stored in the bag); the orientation from scipy's
Euler-angle rotation; the episode result of the same graph with no car_view at all (an episode
is deterministic, so its result is equal bit for bit).
"""
from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from waiting import poll_until, wait_until

from susp_ros.bag.process import wait_for_bag
from susp_ros.core.params import Vehicle
from susp_ros.core.scene import SceneGeometry

DURATION = 1.0
RATE = 50.0  # car_view's default
G = SceneGeometry()


def _same_result(a: dict[str, Any], b: dict[str, Any]) -> None:
    keys = set(a) - {"episode_id"}
    assert keys == set(b) - {"episode_id"}
    for k in sorted(keys):
        assert a[k] == b[k], k  # bit for bit


def _read_bag(bag: Path) -> tuple[dict[int, Any], list[Any], dict[str, Any]]:
    from rosbags.highlevel import AnyReader

    states: dict[int, Any] = {}
    markers: list[Any] = []
    with AnyReader([bag]) as r:
        conns = {c.topic: c for c in r.connections}
        types = {c.topic: c.msgtype for c in r.connections}
        want = [conns[t] for t in ("/vehicle_state", "/car_markers")]
        for c, _, raw in r.messages(connections=want):
            m = r.deserialize(raw, c.msgtype)
            if c.topic == "/vehicle_state":
                states[m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec] = m
            else:
                markers.append(m)
    return states, markers, types


def test_recorded_markers_equal_the_recorded_state_and_a_stalled_view_blocks_nothing(
        tmp_path: Path) -> None:
    from susp_ros.graph import Graph

    with Graph(record_dir=tmp_path / "bags", log_dir=tmp_path / "logs", view=True) as g:
        r1 = g.run_episode(1, DURATION)
        assert r1["error"] is None, r1
        view = g.procs["car_view"]
        os.kill(view.pid, signal.SIGSTOP)  # stalled: reads nothing, acknowledges nothing
        try:
            r2 = g.run_episode(2, DURATION)
        finally:
            os.kill(view.pid, signal.SIGCONT)
        assert r2["error"] is None, r2
        _same_result(r1, r2)
        bag = wait_for_bag(tmp_path / "bags" / "episode_1.mcap", timeout=20)
        assert view.alive()
    plant_log = (tmp_path / "logs" / "plant.log").read_text()
    assert "not acknowledged" not in plant_log, plant_log[-2000:]

    states, markers, types = _read_bag(bag)
    assert types["/car_markers"] == "visualization_msgs/msg/MarkerArray"
    assert len(states) == int(DURATION * 1000) + 1
    # at most one array per 1/RATE s of sim time from t = 0; a car_view that cannot keep up with a lockstep
    # episode faster than real time skips states (best effort, keep-last): then it draws a later one
    n_expected = int(DURATION * RATE) + 1
    assert 1 <= len(markers) <= n_expected, len(markers)
    v = Vehicle()
    checked = 0
    for arr in markers:
        by = {(m.ns, m.id): m for m in arr.markers}
        body = by[("body", 0)]
        key = body.header.stamp.sec * 1_000_000_000 + body.header.stamp.nanosec
        s = states[key]  # every array is stamped with a state the plant published
        x = np.asarray(s.x)
        assert body.header.frame_id == "car"
        p, o = body.pose.position, body.pose.orientation
        assert p.z - G.body_height == pytest.approx(s.body_displacement, abs=1e-9)
        assert (p.x, p.y) == pytest.approx((0.5 * (v.a - v.b), 0.0), abs=1e-12)
        want = Rotation.from_euler("xyz", [s.roll, s.pitch, 0.0]).as_quat()
        assert np.allclose([o.x, o.y, o.z, o.w], want, atol=1e-9, rtol=0), (s.roll, s.pitch)
        for i in range(4):
            w = by[("wheels", i)].pose.position
            assert w.z - G.wheel_radius == pytest.approx(s.wheel_displacement[i], abs=1e-9)
            assert w.z - G.wheel_radius == pytest.approx(x[8 + 2 * i], abs=1e-9)
        seat = by[("seat", 0)].pose.position
        assert seat.z - G.seat_height == pytest.approx(s.seat_displacement, abs=1e-9)
        susp = by[("suspension", 0)].points
        for i in range(4):  # corner -> wheel centre: the suspension travel
            assert susp[2 * i].z - susp[2 * i + 1].z - (G.corner_height - G.wheel_radius) == pytest.approx(
                s.suspension_travel[i], abs=1e-9)
        tyre = by[("tyres", 0)].points
        for i in range(4):  # wheel centre -> road: the tyre deflection
            assert tyre[2 * i].z - tyre[2 * i + 1].z - G.wheel_radius == pytest.approx(
                s.tyre_deflection[i], abs=1e-9)
        checked += 1
    assert checked == len(markers)
    # a second independent decoder (mcap-ros2-support, from the schemas in the bag) reads the same markers
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(bag, "rb") as f:
        other = [m.markers for _, _, _, m in make_reader(f, decoder_factories=[DecoderFactory()])
                 .iter_decoded_messages(topics=["/car_markers"])]
    assert len(other) == len(markers)
    for a, b in zip(other, markers, strict=True):
        assert [(m.ns, m.id, m.pose.position.z, m.pose.orientation.x, m.pose.orientation.y) for m in a] == [
            (m.ns, m.id, m.pose.position.z, m.pose.orientation.x, m.pose.orientation.y) for m in b.markers]
    # markers were published in sim time at RATE: stamps on the 20 ms grid (the first state at or after it)
    stamps = sorted(m.markers[0].header.stamp.sec + m.markers[0].header.stamp.nanosec * 1e-9 for m in markers)
    # (best effort: under load the view can miss the first states, so the first array may come later than t = 0)
    assert stamps[0] < 0.5 * DURATION, stamps[:3]
    bins = [int(np.floor(t * RATE + 1e-6)) for t in stamps]
    assert bins == sorted(set(bins)), bins  # at most one array per 1/RATE s of sim time


def test_a_car_view_started_late_changes_nothing(tmp_path: Path) -> None:
    from susp_ros.graph import Graph
    from susp_ros.rosenv import NodeProcess

    with Graph(log_dir=tmp_path / "logs") as g:
        r0 = g.run_episode(1, DURATION)
        fut = g.send_episode(2, DURATION)
        late = NodeProcess("car_view", g._args(), g.env, tmp_path / "logs" / "car_view.log")
        try:
            g._spin_until(fut, 30.0, "episode 2 not accepted")
            handle = fut.result()
            assert handle.accepted
            res = handle.get_result_async()
            g._spin_until(res, 120.0, "episode 2 did not finish")
            from susp_ros.nodes.convert import result_from_msg
            r1 = result_from_msg(res.result().result.result)
            # car_view up now: episode 3 is drawn (this client reads the markers) and is the same again
            wait_until(lambda: any(i.node_name == "car_view" for i in g._node.get_subscriptions_info_by_topic(
                "/vehicle_state")), 60, "car_view's subscription of /vehicle_state", poll=0.1)
            import rclpy
            from visualization_msgs.msg import MarkerArray

            got: list[Any] = []
            sub = g._node.create_subscription(MarkerArray, "/car_markers", got.append, 100)
            spin = lambda: rclpy.spin_once(g._node, timeout_sec=0.05)  # noqa: E731
            wait_until(lambda: sub.get_publisher_count() >= 1, 30, "this client's reader matching car_view", step=spin)
            r2 = g.run_episode(3, DURATION)
            # best effort at niceness 10: on a loaded machine car_view draws fewer than RATE arrays per second
            poll_until(lambda: len(got) >= int(DURATION * RATE) // 2, 10, step=spin)
            g._node.destroy_subscription(sub)
        finally:
            code = late.stop()
    assert r0["error"] is None
    _same_result(r0, r1)
    _same_result(r0, r2)
    assert got, "the late car_view drew nothing of episode 3"
    assert code == 0, code


@pytest.mark.timeout(600)
def test_susp_sim_record_view_records_the_markers(tmp_path: Path) -> None:
    """``susp sim --record DIR --view`` as a user runs it: the bag holds /car_markers beside the episode."""
    import json
    import subprocess
    import sys

    from susp_ros.rosenv import ros_env

    p = subprocess.run([sys.executable, "-m", "susp_ros.cli", "sim", "--duration", "0.5", "--record",
                        str(tmp_path / "bags"), "--view", "--json"], env=ros_env(), capture_output=True, text=True,
                       timeout=300, check=False)
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads(p.stdout)["error"] is None
    states, markers, types = _read_bag(tmp_path / "bags" / "episode_1.mcap")
    assert len(states) == 501 and types["/car_markers"] == "visualization_msgs/msg/MarkerArray"
    assert markers  # at most 26 at 50 Hz over 0.5 s; best effort may skip some
