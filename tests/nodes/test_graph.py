"""The node graph in real processes over DDS: episodes equal the batch evaluator.

Oracle: the core's vectorised batch evaluator (modal solution), an
implementation independent of the plant's step-by-step loop, the message
round trips and the online metric accumulation.
"""
from __future__ import annotations

import math
import threading
from itertools import pairwise

import pytest
from nodetest_util import compare_episode_keys
from waiting import poll_until

from susp_ros.core.evaluate import EPISODE_KEYS, EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS


def _compare(live: dict, batch: dict, rtol: float = 1e-9) -> None:
    # every key of the batch evaluator's result but the law (which the plant does not know), the per-wheel
    # contact and validity keys (issue 19) included
    assert set(batch) - set(live) <= {"controller"}, set(batch) - set(live)
    compare_episode_keys(live, batch, rtol)
    for k, v in batch.items():
        if k in ("design", "mode", "error", "controller", *EPISODE_KEYS):
            continue
        a = live[k]
        if isinstance(v, list):
            for i, (x, y) in enumerate(zip(a, v, strict=True)):
                assert x == pytest.approx(y, rel=rtol, abs=1e-12), f"{k}[{i}]"
        elif isinstance(v, bool):
            assert a == v, k
        else:
            assert a == pytest.approx(v, rel=rtol, abs=1e-12), k
    assert live["design"] == pytest.approx(batch["design"])


@pytest.mark.parametrize("name,mode,duration", [
    ("paper-ga-passive", "passive", 10.0),
    ("paper-ga-active", "active", 10.0),
    ("paper-sa-passive", "passive", 3.0),
    ("paper-sa-active", "active", 3.0),
])
def test_graph_episode_equals_batch(graph, name, mode, duration):
    design = PAPER_DESIGNS[name]
    graph.set_design(design, mode)
    eid = hash((name, mode)) % 100000
    live = graph.run_episode(eid, duration)
    assert live["error"] is None
    assert live["episode_id"] == eid
    batch = evaluate_one(design, EpisodeConfig(mode=mode, duration=duration))
    _compare(live, batch)


def test_external_subscriber_sees_every_state_in_order(graph):
    """A subscriber that joins mid-run gets strictly increasing stamps with no gaps."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from susp_interfaces.msg import VehicleState

    from susp_ros.nodes.qos import lockstep_qos
    from susp_ros.topics import TOPIC_STATE

    graph.set_design(PAPER_DESIGNS["paper-ga-passive"], "passive")
    seen: list[tuple[int, int, int]] = []
    node = rclpy.create_node("late_listener")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    stop = threading.Event()
    started = threading.Event()

    def join_late(fb):
        if fb.progress > 0.2 and not started.is_set():
            started.set()

    def listen():
        started.wait(60)
        node.create_subscription(VehicleState, TOPIC_STATE,
                                 lambda m: seen.append((m.episode_id, m.step, m.header.stamp.sec * 10**9
                                                        + m.header.stamp.nanosec)), lockstep_qos())
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    th = threading.Thread(target=listen)
    th.start()
    try:
        r = graph.run_episode(777, 10.0, feedback=join_late)
        # the samples are in the subscriber's DDS queue (the plant's flush waited for its
        # acknowledgement); give this process's Python executor the time to take them all
        poll_until(lambda: seen and seen[-1][:2] == (777, 10000), 60.0)
    finally:
        stop.set()
        th.join(10)
        node.destroy_node()
    assert r["error"] is None
    mine = [s for s in seen if s[0] == 777]
    assert len(mine) > 1000, "the late subscriber received too little"
    steps = [s[1] for s in mine]
    stamps = [s[2] for s in mine]
    assert steps[0] > 0, "the subscriber should have joined mid-run"
    assert steps[-1] == 10000
    assert all(b == a + 1 for a, b in pairwise(steps)), "gap in the state sequence"
    assert all(b > a for a, b in pairwise(stamps)), "stamps not strictly increasing"


def test_parameters_rejected_with_reason_and_change_takes_effect(graph):
    design = PAPER_DESIGNS["paper-ga-passive"]
    graph.set_design(design, "passive")
    # beyond the hard limits (core.rules), NaN, non-positive: rejected with a reason, node alive
    for bad in (1.0e40, math.nan, -5.0, 0.0):
        (ok, reason), = graph.set_parameters("plant", {"design.kf": bad})
        assert not ok and reason, bad
    (ok, reason), = graph.set_parameters("plant", {"vehicle.m": math.inf})
    assert not ok and ("finite" in reason or "range" in reason)
    (ok, reason), = graph.set_parameters("plant", {"mode": "semi-active"})
    assert not ok and "passive" in reason
    (ok, reason), = graph.set_parameters("plant", {"rate": 500.0})
    assert not ok  # read-only
    assert graph.procs["plant"].alive()
    r1 = graph.run_episode(901, 2.0)
    # a valid change alters the next episode
    softer = design.with_(kf=80000.0)
    graph.set_design(softer, "passive")
    r2 = graph.run_episode(902, 2.0)
    assert r2["design"]["kf"] == 80000.0
    assert r2["seat_wrms"] != pytest.approx(r1["seat_wrms"], rel=1e-6)
    assert r2["seat_wrms"] == pytest.approx(
        evaluate_one(softer, EpisodeConfig(mode="passive", duration=2.0))["seat_wrms"], rel=1e-9)


def test_background_nodes_run_niced(graph):
    """iso_metrics and road_profile (off the lockstep critical path) run with a higher niceness."""
    import os

    from susp_ros.graph import BACKGROUND_NICE

    def nice(pid: int) -> int:
        return int(open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[16])

    mine = os.nice(0)
    for name, proc in graph.procs.items():
        assert nice(proc.pid) == min(19, mine + BACKGROUND_NICE.get(name, 0)), name
    assert BACKGROUND_NICE.get("plant", 0) == 0 and BACKGROUND_NICE.get("controller", 0) == 0


def test_two_namespaced_graphs_run_concurrently_and_equal_batch(tmp_path):
    """Two graphs in /g0 and /g1 of one domain: own nodes, topics, action and clock; concurrent episodes
    give the batch evaluator's results (1e-9)."""
    from susp_ros.graph import Graph, run_episodes_parallel

    cases = [("paper-ga-active", "active"), ("paper-sa-passive", "passive")]
    with Graph(log_dir=tmp_path / "g0", namespace="/g0") as g0, Graph(log_dir=tmp_path / "g1", namespace="g1") as g1:
        assert (g0.namespace, g1.namespace) == ("/g0", "/g1")
        want = {(n, ns) for ns in ("/g0", "/g1") for n in ("plant", "controller", "road_profile", "iso_metrics")}
        import rclpy

        # g0's client discovers g1's nodes a moment after g1 is up (Fast DDS announcements)
        poll_until(lambda: want <= set(g0._node.get_node_names_and_namespaces()), 30,
                   step=lambda: rclpy.spin_once(g0._node, timeout_sec=0.05))
        names = {(n, ns) for n, ns in g0._node.get_node_names_and_namespaces()}
        assert want <= names, want - names
        topics = dict(g0._node.get_topic_names_and_types())
        for ns in ("/g0", "/g1"):
            for t in ("vehicle_state", "road_input", "clock", "episode_result"):
                assert f"{ns}/{t}" in topics, f"{ns}/{t}"
        for t in ("/vehicle_state", "/clock"):  # nothing of these graphs on the root names (another may be)
            assert not {i.node_namespace for i in g0._node.get_publishers_info_by_topic(t)} & {"/g0", "/g1"}
        for g, (name, mode) in zip((g0, g1), cases, strict=True):
            g.set_design(PAPER_DESIGNS[name], mode)
        live = run_episodes_parallel([(g0, 11, 2.0), (g1, 12, 2.0)])
    for r, (name, mode), eid in zip(live, cases, (11, 12), strict=True):
        assert r["error"] is None
        assert r["episode_id"] == eid
        _compare(r, evaluate_one(PAPER_DESIGNS[name], EpisodeConfig(mode=mode, duration=2.0)))
