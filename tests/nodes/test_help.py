"""``-h`` / ``--help`` of every executable: what it does, its topics, its parameters with units; exit 0, starts nothing.

``--ros-args --help`` ended in rclpy's traceback and ``optimizer -h`` started an optimisation.  The help's
parameters are the node's own schema (the SPECS lists it passes to ``run_node``), and its topics, services and
actions are checked against the running graph through rclpy's graph API.
"""
from __future__ import annotations

import importlib
import re
import subprocess
import sys
from typing import Any

import pytest
from waiting import poll_until

from susp_ros.rosenv import exe_path, ros_env
from susp_ros.topics import GRAPH_NODES, NODE_INTERFACES, absolute

#: executable -> the modules whose SPECS are its parameters (setup.py's entry points)
EXECUTABLES = {n: (f"susp_ros.nodes.{n}",) for n in
               ("road_profile", "plant", "controller", "iso_metrics", "optimizer", "evaluator", "recorder", "player",
                "car_view")}
EXECUTABLES["graph_container"] = tuple(f"susp_ros.nodes.{n}" for n in GRAPH_NODES)


def _help(exe: str, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, exe_path(exe), *args], env=ros_env(), capture_output=True, text=True,
                          timeout=timeout)


def test_every_executable_is_covered():
    import ast
    from pathlib import Path

    tree = ast.parse((Path(__file__).resolve().parents[2] / "setup.py").read_text())
    nodes = next(ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
                 and any(getattr(t, "id", "") == "NODES" for t in n.targets))
    assert set(EXECUTABLES) == set(nodes)


@pytest.mark.parametrize("exe", sorted(EXECUTABLES))
def test_help_prints_what_the_node_does_and_exits_zero(exe, tmp_path):
    trial_log = tmp_path / "trials.jsonl"
    forms = [["-h"], ["--help"], ["--ros-args", "--help"],
             ["--ros-args", "-p", f"trial_log:={trial_log}", "-p", "budget:=10", "--", "-h"]]
    texts = []
    for form in forms:
        r = _help(exe, *form)
        assert r.returncode == 0, (form, r.stdout, r.stderr)
        assert "Traceback" not in r.stderr and "ready" not in r.stdout + r.stderr, (form, r.stderr)
        texts.append(r.stdout)
    assert len(set(texts)) == 1  # the same text whichever form
    text = texts[0]
    assert text.startswith(f"usage: ros2 run susp_ros {exe} ")
    doc = importlib.import_module("susp_ros.nodes.container" if exe == "graph_container" else EXECUTABLES[exe][0])
    assert doc.__doc__.strip().splitlines()[0] in text  # what it does
    for mod in EXECUTABLES[exe]:
        m = importlib.import_module(mod)
        for spec in m.SPECS:
            assert f"\n  {spec.name} (" in text, spec.name
            for unit in re.findall(r"\[[^\]]*\]", spec.description):
                assert unit in text
    if exe in NODE_INTERFACES:
        for kind, items in NODE_INTERFACES[exe].items():
            for name, _type in items:
                shown = name if name.startswith("<") else absolute(name)
                assert re.search(rf"\n  {re.escape(kind)} +{re.escape(shown)}", text), (kind, name)
    assert not trial_log.exists()  # optimizer -h started no optimisation


def test_plant_help_gives_ranges_units_and_choices():
    text = _help("plant", "-h").stdout
    assert "  rate (double, read-only) = 1000.0\n      plant integration rate 1/dt [Hz]\n      range: [10, 100000] Hz" \
        in text
    assert "  mode (string) = 'passive'" in text and "one of: passive, active" in text


#: what every rclpy node has besides its own (rosout, parameter events and services, type descriptions)
_STANDARD = re.compile(r"^/(rosout|parameter_events)$|/(describe|get|list|set)_parameters(_atomically)?$|"
                       r"/get_parameter_types$|/get_type_description$")


def test_help_topics_are_the_running_nodes_topics(graph):
    """The four graph nodes' publishers, subscriptions, services, clients and action servers (rclpy graph API)."""
    import rclpy
    from rclpy.action import get_action_server_names_and_types_by_node

    node = graph._node
    kinds = {"publishes": node.get_publisher_names_and_types_by_node,
             "subscribes": node.get_subscriber_names_and_types_by_node,
             "serves": node.get_service_names_and_types_by_node,
             "calls": node.get_client_names_and_types_by_node}
    for name in GRAPH_NODES:
        expected = NODE_INTERFACES[name]
        for kind, query in kinds.items():
            want = {(absolute(n), t) for n, t in expected.get(kind, ()) if not n.startswith("<")}
            if kind == "calls" and name == "plant":
                want = {(f"/{n}/reset_episode", "susp_interfaces/srv/ResetEpisode")
                        for n in ("road_profile", "controller", "iso_metrics")}

            def seen(query: Any = query, name: str = name) -> set[tuple[str, str]]:
                return {(n, t[0]) for n, t in query(name, "/") if not _STANDARD.search(n) and "/_action/" not in n}

            poll_until(lambda seen=seen, want=want: seen() >= want, 10,
                       step=lambda: rclpy.spin_once(node, timeout_sec=0.1))
            got = seen()
            if kind == "subscribes":  # rclpy's TimeSource subscribes /clock when use_sim_time is set
                got -= {("/clock", "rosgraph_msgs/msg/Clock")} - want
            assert got == want, (name, kind, got, want)
        servers = {(n, t[0]) for n, t in get_action_server_names_and_types_by_node(node, name, "/")}
        assert servers == {(absolute(n), t) for n, t in expected.get("action server", ())}, (name, servers)
