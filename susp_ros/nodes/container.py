"""``graph_container``: the four episode nodes in one process (ROS 2 composition, Python).

    graph_container --ros-args --params-file vehicle.yaml --params-file sim.yaml ...

The same node classes as the separate executables (``road_profile``,
``plant``, ``controller``, ``iso_metrics``), with their own names,
parameters, topics and services, share one process: the nodes' executor
callbacks run on one multi-threaded executor and every lockstep lane keeps its
own thread.  Messages still go through the middleware, so ``ros2 node info``,
``ros2 topic echo``, a recorder and ``ros2 param set`` see exactly the
separate-process graph.  What one process saves is the cost of waking four
processes per step; what it costs is that the nodes share one interpreter
lock.  ``bench/bench_graph.py --composed`` measures both side by side.

rclpy has no component loader for Python nodes, so this executable composes a
fixed set; a node renamed with ``-r __node:=`` would rename all four, so
container-wide renames are refused.
"""
from __future__ import annotations

import contextlib
import sys
from collections.abc import Sequence
from typing import Any

from rclpy.executors import MultiThreadedExecutor

from .runner import run_node

NODE = "graph_container"
#: the composed nodes, in start order (the plant last, so its resets find the others' services)
COMPOSED = ("road_profile", "controller", "iso_metrics", "plant")


def _classes() -> dict[str, tuple[type, list]]:
    from . import controller, iso_metrics, plant, road_profile

    return {"road_profile": (road_profile.RoadProfileNode, road_profile.SPECS),
            "controller": (controller.ControllerNode, controller.SPECS),
            "iso_metrics": (iso_metrics.IsoMetricsNode, iso_metrics.SPECS),
            "plant": (plant.PlantNode, plant.SPECS)}


class _Composed:
    """The composed nodes as one unit for :func:`~susp_ros.nodes.runner.run_node`."""

    def __init__(self) -> None:
        self.nodes: list[Any] = []
        for cls, _specs in (_classes()[n] for n in COMPOSED):
            self.nodes.append(cls())

    def drain_on_stop(self, signum: int) -> bool:
        """SIGINT / SIGTERM: the plant's goal is answered first (:func:`~susp_ros.nodes.runner.run_node`)."""
        return any([n.drain_on_stop(signum) for n in self.nodes if hasattr(n, "drain_on_stop")])

    def destroy_node(self) -> None:
        for node in reversed(self.nodes):
            with contextlib.suppress(Exception):  # already shutting down
                node.destroy_node()


def _spin(c: _Composed) -> int:
    ex = MultiThreadedExecutor(num_threads=4)
    for node in c.nodes:
        ex.add_node(node)
    ex.spin()
    return 0


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if any(a.startswith("__node:=") or a.startswith("__name:=") for a in argv):
        print(f"{NODE}: error: a container-wide node rename would give its four nodes one name; "
              "use the separate executables to rename a node", file=sys.stderr)
        return 2
    # run_node's start-up, SIGINT and error handling; a shared section or -p value must suit one of them
    classes = _classes()
    specs = [s for _cls, node_specs in classes.values() for s in node_specs]
    return run_node(_Composed, specs, NODE, argv, spin=_spin,
                    help_nodes={n: classes[n][1] for n in COMPOSED})
