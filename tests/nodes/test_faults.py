"""Faults and shutdown of the node processes (real processes over DDS)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest
from waiting import wait_until

from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.rosenv import NodeProcess, exe_path, ros_env


def read_logs(d: Path) -> str:
    return "\n".join(p.read_text(errors="replace") for p in sorted(Path(d).glob("*.log")))

GRAPH = ("road_profile", "plant", "controller", "iso_metrics")


def _pids_with_marker(marker: str) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if marker.encode() in (d / "environ").read_bytes():
                out.append(int(d.name))
        except OSError:
            continue
    return out


def _wait_services(names: list[str], timeout: float = 60.0) -> None:
    import rclpy
    from susp_interfaces.srv import ResetEpisode

    from susp_ros.topics import reset_service_name

    if not rclpy.ok():
        rclpy.init()
    node = rclpy.create_node(f"svc_probe_{os.getpid()}")
    try:
        clients = [node.create_client(ResetEpisode, reset_service_name(n)) for n in names]
        wait_until(lambda: all(c.service_is_ready() for c in clients), timeout, "the nodes' reset services",
                   step=lambda: rclpy.spin_once(node, timeout_sec=0.1))
    finally:
        node.destroy_node()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_every_node_within_2s_with_code_0(tmp_path, sig):
    marker = f"SUSP_TEST_MARK={uuid.uuid4().hex}"
    env = ros_env()
    env[marker.split("=")[0]] = marker.split("=")[1]
    procs = {n: NodeProcess(n, [], env, tmp_path / f"{n}.log") for n in GRAPH}
    try:
        _wait_services(["road_profile", "controller", "iso_metrics"])
        wait_until(lambda: "plant ready" in (tmp_path / "plant.log").read_text(errors="replace"), 60,
                   "the plant to be ready")
        t0 = time.monotonic()
        for p in procs.values():
            os.kill(p.pid, sig)
        codes = {}
        for n, p in procs.items():
            try:
                codes[n] = p.proc.wait(timeout=max(0.1, 2.0 - (time.monotonic() - t0)))
            except subprocess.TimeoutExpired:
                codes[n] = None
        elapsed = time.monotonic() - t0
    finally:
        for p in procs.values():
            p.stop(timeout=2)
    assert all(c == 0 for c in codes.values()), (codes, read_logs(tmp_path))
    assert elapsed < 2.0
    wait_until(lambda: _pids_with_marker(marker) == [], 5.0, "the node processes to be gone (orphans left behind)")


def test_controller_death_fails_the_episode_with_a_reason(tmp_path):
    from susp_ros.graph import Graph

    with Graph(log_dir=tmp_path) as g:
        g.set_design(PAPER_DESIGNS["paper-ga-active"], "active")
        assert g.set_parameters("plant", {"input_timeout": 1.0}) == [(True, "")]
        ctl = g.procs.pop("controller")  # it is expected to die; stop() must not wait for it
        killer = threading.Timer(4.0, lambda: os.kill(ctl.pid, signal.SIGKILL))
        killer.start()
        t0 = time.monotonic()
        r = g.run_episode(5, 10.0, timeout=120)
        killer.join()
    assert r["error"] is not None and "controller" in r["error"], r["error"]
    assert r["feasible"] is False
    assert time.monotonic() - t0 < 60


def test_non_finite_command_is_dropped_and_never_integrated(tmp_path):
    """A fake controller sends a NaN command before each valid (zero) one."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from susp_interfaces.msg import ActuatorCommand, VehicleState
    from susp_interfaces.srv import ResetEpisode

    from susp_ros.graph import Graph
    from susp_ros.nodes.qos import lockstep_qos
    from susp_ros.topics import TOPIC_COMMAND, TOPIC_STATE, reset_service_name

    with Graph(log_dir=tmp_path, nodes=("road_profile", "plant", "iso_metrics")) as g:
        node = rclpy.create_node("fake_controller")
        pub = node.create_publisher(ActuatorCommand, TOPIC_COMMAND, lockstep_qos())

        def on_state(m: VehicleState) -> None:
            for f in ([float("nan")] * 4, [0.0] * 4):
                c = ActuatorCommand(episode_id=m.episode_id, step=m.step, force=f)
                c.header = m.header
                pub.publish(c)

        node.create_subscription(VehicleState, TOPIC_STATE, on_state, lockstep_qos())
        node.create_service(ResetEpisode, reset_service_name("controller"),
                            lambda req, resp: setattr(resp, "success", True) or resp)
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        stop = threading.Event()
        th = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.02) for _ in iter(stop.is_set, True)])
        th.start()
        try:
            d = PAPER_DESIGNS["paper-ga-passive"]
            g.set_design(d, "active")
            r = g.run_episode(6, 2.0, timeout=120)
        finally:
            stop.set()
            th.join(10)
            node.destroy_node()
    assert r["error"] is None, r["error"]
    # zero force everywhere: the passive response
    ref = evaluate_one(d, EpisodeConfig(mode="passive", duration=2.0))
    assert r["seat_wrms"] == pytest.approx(ref["seat_wrms"], rel=1e-9)
    assert "non-finite" in read_logs(tmp_path)


@pytest.mark.parametrize("content,expect", [
    (None, "cannot read"),
    ("plant: [unclosed\n", "not valid YAML"),
    ("plant:\n  ros__parameters:\n    design:\n      kf: 1.0e40\n", "design.kf"),  # past the hard limit
    ("plant:\n  ros__parameters:\n    no_such_key: 3\n", "no_such_key"),
])
def test_bad_params_file_exits_naming_file_and_key(tmp_path, content, expect):
    f = tmp_path / "params.yaml"
    if content is not None:
        f.write_text(content)
    p = subprocess.run([sys.executable, exe_path("plant"), "--ros-args", "--params-file", str(f)],
                       env=ros_env(), capture_output=True, text=True, timeout=60)
    assert p.returncode != 0
    assert str(f) in p.stderr and expect in p.stderr, p.stderr
    assert "Traceback" not in p.stderr
