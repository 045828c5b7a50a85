"""The nonlinear car through the node graph in real processes over DDS (issue 19): every element on.

The plant's ``vehicle.<option>`` parameters are set as ``ros2 param set /plant vehicle.tyre_liftoff true``
sets them (the parameter services), refused with the core's reason when wrong, and latched at the next
episode; the plant sends them to iso_metrics with the reset.

Oracles: the batch evaluator (``evaluate_one``: the nonlinear car's compiled stepper over the whole
episode with the law inside it, the metrics of one block product), an implementation independent of the
plant's step-by-step loop, the controller node, the message round trips and iso_metrics' streamed
metrics; and rosbags, an independent reader, decoding the episode's bag with the schemas the bag holds.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from nodetest_util import compare_episode_keys, compare_live_batch

from susp_ros.config import road_from_flat
from susp_ros.core.evaluate import EPISODE_KEYS, EpisodeConfig, evaluate_one
from susp_ros.core.nonlinear import OPTION_KEYS, car_options_from_mapping
from susp_ros.core.params import PAPER_DESIGNS, Vehicle

ROOT = Path(__file__).resolve().parents[2]
#: every element on (the bandwidth before the rate limit that needs it: the plant checks them together)
OPTIONS = {
    "vehicle.tyre_liftoff": True,
    "vehicle.bump_stop_clearance_front": 0.02, "vehicle.bump_stop_k_front": 5e4, "vehicle.bump_stop_k3_front": 1e8,
    "vehicle.bump_stop_clearance_rear": 0.03, "vehicle.bump_stop_k_rear": 4e4,
    "vehicle.rebound_stop_clearance_front": 0.03, "vehicle.rebound_stop_k_front": 5e4,
    "vehicle.rebound_stop_k_rear": 5e4, "vehicle.rebound_stop_k3_rear": 1e8,
    "vehicle.damper_curve_front": str(ROOT / "config" / "damper_asymmetric.csv"),
    "vehicle.damper_curve_rear": str(ROOT / "config" / "damper_asymmetric.csv"),
    "vehicle.actuator_bandwidth_hz": 15.0, "vehicle.actuator_rate_limit": 2e5,
}
#: a 12 cm bump at 20 m/s under the left wheels: the wheels lift off and the stops are reached
ROAD = {"road.type": "bump", "road.bump.height": 0.12, "road.bump.length": 0.5, "road.bump.speed": 20.0,
        "road.bump.start_time": 0.1, "road.bump.right_delay": 0.05}
CONTROLLER = {"rate": 500.0, "force_limit": 2500.0}  # a hold of two plant steps, a clipped force


@pytest.fixture(scope="module")
def car_graph(tmp_path_factory: pytest.TempPathFactory):
    from susp_ros.graph import Graph

    d = tmp_path_factory.mktemp("car_graph")
    spring = d / "spring.csv"  # a progressive front spring: stiffer in bump beyond 3 cm
    spring.write_text("# extension (m), force per unit of kf (m)\n-0.1,-0.14\n-0.03,-0.033\n0,0\n0.03,0.03\n"
                      "0.1,0.09\n")
    options = {**OPTIONS, "vehicle.spring_curve_front": str(spring)}
    params = d / "episode.yaml"  # the plant's options from its parameter file, as susp sim --car-option gives them
    params.write_text(yaml.safe_dump({"/**/road_profile": {"ros__parameters": ROAD},
                                      "/**/controller": {"ros__parameters": CONTROLLER},
                                      "/**/plant": {"ros__parameters": options}}))
    with Graph(params_files=[params], log_dir=d / "logs", record_dir=d / "bags") as g:
        yield g, d, options


def _batch(design, mode: str, options: dict, duration: float) -> dict:
    v = Vehicle()
    cfg = EpisodeConfig(mode=mode, duration=duration, road=road_from_flat(ROAD, v.a, v.b),
                        options=car_options_from_mapping(options), controller_rate=CONTROLLER["rate"],
                        force_limit=CONTROLLER["force_limit"])
    return evaluate_one(design, cfg)


def test_plant_refuses_bad_car_options_with_the_cores_reason(car_graph):
    g, d, _ = car_graph
    bad = d / "bad.csv"
    bad.write_text("0,0\n-1,1\n")
    cases = [("vehicle.damper_curve_front", str(d / "missing.csv"), "cannot be read"),
             ("vehicle.spring_curve_rear", str(bad), "x must increase"),
             ("vehicle.bump_stop_k_front", -1.0, "vehicle.bump_stop_k_front"),
             ("vehicle.actuator_bandwidth_hz", 0.0, "needs vehicle.actuator_bandwidth_hz")]  # the rate limit's
    for name, value, why in cases:
        (ok, reason), = g.set_parameters("plant", {name: value})
        assert not ok and why in reason, (name, reason)
    assert g.procs["plant"].alive()


def _episode_equals_batch(g, design, mode: str, eid: int, options: dict) -> dict:
    g.set_design(design, mode)
    live = g.run_episode(eid, 1.0)
    batch = _batch(design, mode, options, 1.0)
    assert sum(batch["liftoffs"]) > 0 and max(batch["travel_beyond_stops"]) > 0, "the road is too gentle"
    compare_live_batch(live, batch, 1e-9)
    compare_episode_keys(live, batch, 1e-9)
    np.testing.assert_allclose(live["tyre_load_ratio_max"], batch["tyre_load_ratio_max"], rtol=1e-9)
    return live


def test_active_graph_with_every_element_on_equals_the_batch_evaluator_and_the_bag_records_it(car_graph):
    """LQR at half the plant rate, clipped, through the actuator's lag and rate limit; lift-off, stops, curves."""
    from rosbags.highlevel import AnyReader

    from susp_ros.bag.process import wait_for_bag

    g, d, options = car_graph
    live = _episode_equals_batch(g, PAPER_DESIGNS["paper-ga-active"], "active", 31, options)
    # the recorder's bag of the episode, read by rosbags with the types of the bag's own schemas
    bag = wait_for_bag(d / "bags" / "episode_31.mcap", timeout=30)
    with AnyReader([bag]) as r:
        conns = [c for c in r.connections if c.topic in ("/episode_result", "/vehicle_state", "/road_input")]
        msgs = [(c.topic, r.deserialize(raw, c.msgtype)) for c, _, raw in r.messages(connections=conns)]
    result = [m for t, m in msgs if t == "/episode_result" and m.episode_id == 31]
    assert len(result) == 1
    m = result[0]
    np.testing.assert_array_equal(m.time_airborne, live["time_airborne"])
    np.testing.assert_array_equal(m.liftoffs, live["liftoffs"])
    np.testing.assert_array_equal(m.gap_max, live["gap_max"])
    np.testing.assert_array_equal(m.travel_beyond_stops, live["travel_beyond_stops"])
    np.testing.assert_array_equal(m.first_liftoff_t, [np.nan if v is None else v for v in live["first_liftoff_t"]])
    assert list(m.validity) == live["validity"]
    states = [m for t, m in msgs if t == "/vehicle_state"]
    assert len(states) == 1001
    assert any(np.any(np.asarray(s.element_force) != 0.0) for s in states), "no element force recorded"
    # the road node's samples (published as their bytes): the road every state used, step by step
    road = [m for t, m in msgs if t == "/road_input" and m.episode_id == 31]
    assert [m.step for m in road] == [s.step for s in states] == list(range(1001))
    assert {m.header.frame_id for m in road} == {"road"}
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (s.header.stamp.sec, s.header.stamp.nanosec)
               for m, s in zip(road, states, strict=True))
    np.testing.assert_array_equal([m.elevation for m in road], [s.road_elevation for s in states])
    assert np.ptp([m.elevation for m in road]) > 0.1, "the bump is missing"


def test_passive_graph_with_every_element_on_equals_the_batch_evaluator(car_graph):
    g, _, options = car_graph
    _episode_equals_batch(g, PAPER_DESIGNS["paper-sa-passive"], "passive", 32, options)


def test_every_element_off_again_is_the_linear_car(car_graph):
    """Back to the defaults, set as ``ros2 param set`` does: the next episode is the linear car's (the batch
    evaluator's modal path), with the linear model's validity line for the wheel it would lift off."""
    g, _, options = car_graph
    off = {k: ("" if isinstance(v, str) else False if isinstance(v, bool) else 0.0) for k, v in options.items()
           if not k.endswith("_clearance_front") and not k.endswith("_clearance_rear")}
    off = {"vehicle.actuator_rate_limit": 0.0, **off}  # the rate limit before the bandwidth it needs
    res = g.set_parameters("plant", off)
    assert all(ok for ok, _ in res), res
    design = PAPER_DESIGNS["paper-ga-passive"]
    g.set_design(design, "passive")
    live = g.run_episode(33, 1.0)
    batch = _batch(design, "passive", {k: v for k, v in options.items() if k.endswith("clearance_front")
                                       or k.endswith("clearance_rear")}, 1.0)
    assert batch["validity"] and "linear model invalid" in batch["validity"][0]
    compare_live_batch(live, batch, 1e-9)
    compare_episode_keys(live, batch, 1e-9)
    assert set(EPISODE_KEYS) <= set(live) and set(OPTION_KEYS) >= set(off)
