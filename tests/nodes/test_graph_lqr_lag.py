"""The LQR designed on the actuator's lag through the node graph in real processes over DDS (issue 19).

The controller's ``lqr.actuator_model: lag`` designs the gain (4 x 20) on the plant with the lag of the
reset's car options (``vehicle.actuator_bandwidth_hz``, the plant's) and feeds back the state's delivered
``actuator_force`` with the car's states.  Oracle: the batch evaluator (``evaluate_one``: the nonlinear
car's compiled stepper with the lag-designed gain inside it, which carries the delivered forces itself).
"""
from __future__ import annotations

import pytest
import yaml
from nodetest_util import compare_episode_keys, compare_live_batch

from susp_ros.config import road_from_flat
from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.nonlinear import car_options_from_mapping
from susp_ros.core.params import PAPER_DESIGNS, Vehicle

OPTIONS = {"vehicle.actuator_bandwidth_hz": 10.0}
#: a 5 cm bump at 20 m/s, the right wheels later: heave, roll and pitch excited
ROAD = {"road.type": "bump", "road.bump.height": 0.05, "road.bump.length": 0.5, "road.bump.speed": 20.0,
        "road.bump.start_time": 0.1, "road.bump.right_delay": 0.05}
CONTROLLER = {"rate": 500.0, "lqr.actuator_model": "lag"}  # a hold of two plant steps
DURATION = 1.0


@pytest.fixture(scope="module")
def lag_graph(tmp_path_factory: pytest.TempPathFactory):
    from susp_ros.graph import Graph

    d = tmp_path_factory.mktemp("lag_graph")
    params = d / "episode.yaml"
    params.write_text(yaml.safe_dump({"/**/road_profile": {"ros__parameters": ROAD},
                                      "/**/controller": {"ros__parameters": CONTROLLER},
                                      "/**/plant": {"ros__parameters": OPTIONS}}))
    with Graph(params_files=[params], log_dir=d / "logs") as g:
        yield g


def _batch(design, actuator_model: str, options: dict) -> dict:
    v = Vehicle()
    cfg = EpisodeConfig(mode="active", duration=DURATION, road=road_from_flat(ROAD, v.a, v.b),
                        options=car_options_from_mapping(options), controller_rate=CONTROLLER["rate"],
                        lqr_actuator_model=actuator_model)
    return evaluate_one(design, cfg)


def test_lag_designed_lqr_in_the_graph_equals_the_batch_evaluator(lag_graph):
    g = lag_graph
    design = PAPER_DESIGNS["paper-ga-active"]
    g.set_design(design, "active")
    live = g.run_episode(41, DURATION)
    batch = _batch(design, "lag", OPTIONS)
    compare_live_batch(live, batch, 1e-9)
    compare_episode_keys(live, batch, 1e-9)
    # the oracle tells the two designs apart: the ideal-designed gain on the same lagged plant rides otherwise
    ideal = _batch(design, "ideal", OPTIONS)
    assert abs(ideal["seat_wrms"] - live["seat_wrms"]) > 1e-3 * live["seat_wrms"]


def test_lag_model_without_the_actuators_lag_is_refused_with_the_cores_reason(lag_graph):
    """Bandwidth 0 (the ideal actuator) leaves the lag nothing to be designed on: the controller's reset fails
    with the core's words, the episode reports it, and the nodes live on."""
    g = lag_graph
    (ok, reason), = g.set_parameters("plant", {"vehicle.actuator_bandwidth_hz": 0.0})
    assert ok, reason
    try:
        live = g.run_episode(42, DURATION)
        assert live["error"] is not None and "needs vehicle.actuator_bandwidth_hz > 0" in live["error"], live["error"]
        assert g.procs["controller"].alive() and g.procs["plant"].alive()
    finally:
        (ok, reason), = g.set_parameters("plant", OPTIONS)
        assert ok, reason
