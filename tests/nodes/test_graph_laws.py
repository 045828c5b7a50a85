"""Every control law through the node graph equals the batch evaluator (1e-9).

Oracle: the core's batch evaluator (an implementation independent of the plant's
loop, the controller node and the message round trips).
"""
from __future__ import annotations

import pytest
from nodetest_util import compare_live_batch

from susp_ros.core.control import law_params, plant_designs
from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS, Design

DESIGN = PAPER_DESIGNS["paper-ga-passive"]


def _compare(live: dict, batch: dict, rtol: float = 1e-9) -> None:
    compare_live_batch(live, batch, rtol)
    assert live["design"] == pytest.approx(batch["design"])


def _set_law(graph, law: str, params: dict) -> dict:
    full = law_params(law, params)
    res = graph.set_parameters("controller", {"law": law, **{f"{law}.{k}": v for k, v in full.items()}})
    assert all(ok for ok, _ in res), res
    return full


@pytest.mark.parametrize("law,params", [
    ("skyhook", {"c_sky": 3000.0}),
    ("groundhook", {"c_gnd": 1200.0}),
    ("hybrid", {"c_sky": 3500.0, "c_gnd": 900.0, "alpha": 0.6}),
    ("semi_skyhook", {"c_min": 900.0, "c_max": 5000.0, "c_sky": 5000.0}),
    ("lqr", {}),
])
def test_every_law_through_the_graph_equals_the_batch_evaluator(graph, law, params):
    full = _set_law(graph, law, params)
    plant = Design(*plant_designs(law, DESIGN.as_array()[None], full)[0])
    graph.set_design(plant, "active")
    live = graph.run_episode(abs(hash(law)) % 100000, 2.0)
    batch = evaluate_one(DESIGN, EpisodeConfig(mode="active", duration=2.0, controller=law,
                                               controller_params=tuple(params.items())))
    _compare(live, batch)
    assert max(live["actuator_power_mean"]) > 0.0


def test_semi_skyhook_refuses_a_plant_that_kept_its_passive_dampers(graph):
    _set_law(graph, "semi_skyhook", {"c_min": 900.0})
    graph.set_design(DESIGN, "active")  # cf = 2460, not c_min
    r = graph.run_episode(4242, 0.5)
    assert r["error"] and "c_min" in r["error"] and "cf" in r["error"]
    _set_law(graph, "lqr", {})
