"""The composed graph (graph_container): the same nodes, names, topics and results in one process.

In a module of its own: its plant must not share the domain with another module's graph.
"""
from __future__ import annotations

from test_graph import _compare
from test_ros_face import GRAPH_ROOT_NODES, _graph_view, root_names_once
from waiting import wait_until

from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS


def test_composed_graph_is_the_same_graph(tmp_path):
    """graph_container: the four nodes in one process keep their names and topics; episodes equal the batch."""
    from susp_ros.graph import Graph

    with Graph(log_dir=tmp_path, composed=True) as g:
        assert list(g.procs) == ["graph_container"]
        node = g._node
        names = root_names_once(node)
        for n in GRAPH_ROOT_NODES:
            assert names.count(n) == 1, names
        wait_until(lambda: {"/clock", "/vehicle_state"} <= _graph_view(node, "plant")["pub"], 15.0, "plant topics")
        for mode in ("passive", "active"):
            design = PAPER_DESIGNS[f"paper-ga-{mode}"]
            g.set_design(design, mode)
            live = g.run_episode(720 + (mode == "active"), 2.0)
            assert live["error"] is None, live["error"]
            _compare(live, evaluate_one(design, EpisodeConfig(mode=mode, duration=2.0)))
