"""The nonlinear car's elements as messages and as a bag's trial record (issue 19), without DDS.

A ``CarOptions`` message nobody filled in is the core's ``CarOptions()`` (its defaults are the core's: a result
published by a tool that does not know the elements reads as the linear car with the default clearances); the
elements, curves with their points, come back from a message and from the JSON of a bag's trial record as
they went in.
"""
from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

from susp_interfaces.msg import CarOptions as CarOptionsMsg
from susp_interfaces.msg import EpisodeResult

from susp_ros.bag.trial import trial_from_result
from susp_ros.core.nonlinear import CarOptions, car_options_from_record, load_curve
from susp_ros.nodes.convert import options_from_msg, options_to_msg

ROOT = Path(__file__).resolve().parents[2]


def _every_element_on() -> CarOptions:
    curve = load_curve(ROOT / "config" / "damper_asymmetric.csv")
    return CarOptions(tyre_liftoff=True, bump_stop_clearance_front=0.02, bump_stop_k_front=5e4,
                      rebound_stop_k3_rear=1e8, damper_curve_front=curve, spring_curve_rear=curve,
                      actuator_bandwidth_hz=15.0, actuator_rate_limit=2e5)


def _same(a: CarOptions, b: CarOptions) -> None:
    for f in fields(CarOptions):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if hasattr(va, "x"):
            assert (va.x, va.y, va.source) == (vb.x, vb.y, vb.source), f.name
        else:
            assert va == vb, f.name


def test_an_empty_message_is_the_cores_default_car():
    _same(options_from_msg(CarOptionsMsg()), CarOptions())
    assert options_to_msg(CarOptions()) == CarOptionsMsg()
    assert options_from_msg(EpisodeResult().car).linear


def test_the_elements_come_back_from_a_message_and_from_a_trial_record():
    o = _every_element_on()
    _same(options_from_msg(options_to_msg(o)), o)
    res = EpisodeResult(episode_id=3, success=True, mode="passive", car=options_to_msg(o))
    rec = trial_from_result(res)
    assert "car" not in json.loads(rec["metrics"])  # the elements are the episode's, not one of its metrics
    _same(car_options_from_record(json.loads(rec["car"])), o)
