"""The ROS face as `ros2 node info` and `ros2 param` see it, in real processes over DDS.

Oracles: the rclpy graph API that ``ros2 node info`` / ``ros2 node list`` use
(``get_*_names_and_types_by_node``, ``get_node_names_and_namespaces``) and the
parameter services that ``ros2 param`` uses; for episode results, the core's
batch evaluator (an implementation independent of the node graph).
"""
from __future__ import annotations

import dataclasses

import pytest
from test_graph import _compare
from waiting import wait_until

from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS, Design, Vehicle


def _graph_view(node, name: str, ns: str = "/") -> dict[str, set[str]]:
    """What ``ros2 node info /name`` lists: topics, services, actions owned by ``name``."""
    from rclpy.action import get_action_server_names_and_types_by_node

    return {
        "pub": {t for t, _ in node.get_publisher_names_and_types_by_node(name, ns)},
        "sub": {t for t, _ in node.get_subscriber_names_and_types_by_node(name, ns)},
        "srv": {t for t, _ in node.get_service_names_and_types_by_node(name, ns)},
        "action_srv": {t for t, _ in get_action_server_names_and_types_by_node(node, name, ns)},
    }


GRAPH_ROOT_NODES = ("plant", "controller", "iso_metrics", "road_profile")


def root_names_once(node, want=GRAPH_ROOT_NODES, timeout: float = 30.0) -> list[str]:
    """The node names in "/" once each of ``want`` is listed exactly once (a graph of the module before on this
    domain, ended a moment ago, may still be listed until its participant's departure is seen)."""
    def names() -> list[str]:
        return [n for n, ns in node.get_node_names_and_namespaces() if ns == "/"]

    wait_until(lambda: all(names().count(n) == 1 for n in want), timeout,
               f"{', '.join(want)} listed once each (nodes of a graph just ended gone)")
    return names()


def test_nodes_own_their_topics(graph):
    """Every publisher, subscription, service and action belongs to the node of the README's table."""
    node = graph._node
    names = root_names_once(node)
    for n in GRAPH_ROOT_NODES:
        assert names.count(n) == 1, (n, names)
    assert not [n for n in names if n.endswith("_io")], names
    want = {
        "plant": {"pub": {"/clock", "/vehicle_state"}, "sub": {"/road_input", "/actuator_command", "/episode_result"},
                  "action_srv": {"/run_episode"}},
        "controller": {"pub": {"/actuator_command"}, "sub": {"/vehicle_state"}, "srv": {"/controller/reset_episode"}},
        "iso_metrics": {"pub": {"/episode_result", "/iso_metrics/progress"}, "sub": {"/vehicle_state"},
                        "srv": {"/iso_metrics/reset_episode"}},
        "road_profile": {"pub": {"/road_input"}, "sub": {"/clock"}, "srv": {"/road_profile/reset_episode"}},
    }
    for name, kinds in want.items():  # endpoints are discovered a little after their node
        for kind, topics in kinds.items():
            wait_until(lambda n=name, k=kind, t=topics: t <= _graph_view(node, n)[k], 15.0,
                      f"{name} to own {kind} {sorted(topics)} (has {sorted(_graph_view(node, name)[kind])})")

def test_node_remap_gives_each_name_once(tmp_path):
    """``-r __node:=NAME`` (what launch's ``Node(name=...)`` adds) renames the node and nothing else."""
    import rclpy
    from rclpy.context import Context

    from susp_ros.rosenv import NodeProcess, pick_domain_id, ros_env

    domain = pick_domain_id()  # a domain of its own: a second /run_episode server must not meet the graph's
    env = ros_env(domain)
    procs = [NodeProcess(exe, ["--ros-args", "-r", f"__node:={exe}_renamed"], env, tmp_path / f"{exe}.log")
             for exe in ("plant", "controller", "iso_metrics")]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("remap_probe", context=ctx)
    try:
        want = {"plant_renamed", "controller_renamed", "iso_metrics_renamed"}

        def names():
            return [n for n, _ in node.get_node_names_and_namespaces()]

        wait_until(lambda: want <= set(names()), 30.0, "the renamed nodes")
        wait_until(lambda: "/vehicle_state" in _graph_view(node, "plant_renamed")["pub"], 10.0, "plant topics")
        ours = [n for n in names() if n.startswith(("plant", "controller", "iso_metrics"))]
        for n in want:
            assert ours.count(n) == 1, ours
        for name, kind, topic in (("plant_renamed", "pub", "/clock"),
                                  ("controller_renamed", "pub", "/actuator_command"),
                                  ("iso_metrics_renamed", "sub", "/vehicle_state")):
            wait_until(lambda n=name, k=kind, t=topic: t in _graph_view(node, n)[k], 15.0, f"{name} {kind} {topic}")
    finally:
        for p in procs:
            assert p.stop(5.0) == 0
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _param_names(graph, node: str) -> set[str]:
    from rcl_interfaces.srv import ListParameters

    cli = graph._node.create_client(ListParameters, f"/{node}/list_parameters")
    try:
        assert cli.wait_for_service(timeout_sec=20.0)
        fut = cli.call_async(ListParameters.Request())
        graph._spin_until(fut, 20.0, f"{node}: list_parameters")
        return set(fut.result().result.names)
    finally:
        graph._node.destroy_client(cli)


def test_one_owner_for_every_parameter(graph):
    """vehicle.*, design.* and mode exist on the plant only; each node keeps only its own settings."""
    plant = _param_names(graph, "plant")
    assert {"vehicle.m", "vehicle.kt", "design.kp", "design.cr", "mode", "rate"} <= plant
    for other in ("controller", "iso_metrics", "road_profile"):
        names = _param_names(graph, other)
        shared = {n for n in names if n.startswith(("vehicle.", "design.")) or n == "mode"}
        assert not shared, (other, sorted(shared))
    assert {"lqr.r", "rate", "force_limit"} <= _param_names(graph, "controller")


def _set_plant(graph, values: dict) -> None:
    res = graph.set_parameters("plant", values)
    assert all(ok for ok, _ in res), res


@pytest.mark.parametrize("mode", ["passive", "active"])
def test_vehicle_set_on_plant_alone_is_the_episode_car(graph, mode):
    """`ros2 param set /plant vehicle.m 1800.0` alone: the next episode equals the batch evaluator for that car."""
    design = PAPER_DESIGNS[f"paper-ga-{mode}"]
    vehicle = dataclasses.replace(Vehicle(), m=1800.0, iy=3900.0)
    graph.set_design(design, mode)
    _set_plant(graph, {"vehicle.m": 1800.0, "vehicle.iy": 3900.0})
    try:
        live = graph.run_episode(700 + (mode == "active"), 2.0)
    finally:
        _set_plant(graph, {"vehicle.m": Vehicle().m, "vehicle.iy": Vehicle().iy})
    assert live["error"] is None, live["error"]
    batch = evaluate_one(design, EpisodeConfig(mode=mode, duration=2.0, vehicle=vehicle))
    default = evaluate_one(design, EpisodeConfig(mode=mode, duration=2.0))
    assert batch["natural_freq_hz"] != pytest.approx(default["natural_freq_hz"], rel=1e-3)  # the test can fail
    _compare(live, batch)


@pytest.mark.parametrize("mode", ["passive", "active"])
def test_design_set_on_plant_alone(graph, mode):
    """`ros2 param set /plant design.kp 110000.0` alone: the next episode runs (active too) and equals the batch."""
    base = PAPER_DESIGNS[f"paper-ga-{mode}"]
    graph.set_design(base, mode)
    _set_plant(graph, {"design.kp": 110000.0})
    live = graph.run_episode(710 + (mode == "active"), 2.0)
    assert live["error"] is None, live["error"]
    want = Design(**{**base.as_dict(), "kp": 110000.0})
    _compare(live, evaluate_one(want, EpisodeConfig(mode=mode, duration=2.0)))


def _get_params(graph, node: str, names: list[str]) -> list:
    from rclpy.parameter_client import AsyncParameterClient

    cli = AsyncParameterClient(graph._node, node)
    assert cli.wait_for_services(timeout_sec=20.0)
    fut = cli.get_parameters(names)
    graph._spin_until(fut, 20.0, f"{node}: get_parameters")
    return [v.double_value for v in fut.result().values]


def test_graph_holds_the_best_design_after_a_graph_optimisation(graph, tmp_path):
    """After a graph-back-end run, `ros2 param get /plant design.*` shows the best design, not the last candidate."""
    import json

    from susp_ros.core.params import DESIGN_NAMES
    from susp_ros.rosenv import NodeProcess

    graph.set_design(PAPER_DESIGNS["paper-ga-passive"], "passive")
    out = tmp_path / "opt.json"
    log = tmp_path / "trials.jsonl"
    opt = NodeProcess("optimizer", ["--ros-args", "-p", "backend:=graph", "-p", "method:=ga", "-p", "seed:=4",
                                    "-p", "budget:=6", "-p", "pop_size:=3", "-p", "episode_duration:=0.5",
                                    "-p", f"result_file:={out}", "-p", f"trial_log:={log}"],
                      graph.env, tmp_path / "optimizer.log")
    wait_until(lambda: not opt.alive(), 120.0, "the optimizer to finish")
    code = opt.stop(5.0)
    assert code == 0, (tmp_path / "optimizer.log").read_text()[-2000:]
    summary = json.loads(out.read_text())
    best = summary["best"]["design"]
    from susp_ros.optim import read_trial_log
    _, trials, _ = read_trial_log(log)
    last = trials[-1].result["design"]
    assert any(last[n] != best[n] for n in DESIGN_NAMES), "the test needs a last candidate that is not the best"
    held = _get_params(graph, "plant", [f"design.{n}" for n in DESIGN_NAMES])
    assert held == pytest.approx([best[n] for n in DESIGN_NAMES], rel=1e-12)


