"""The controller refuses a ``rate`` that does not divide the plant rate when it is set, not at the next episode.

``ros2 param set /controller rate 333.0`` was accepted and the next active episode failed ("does not divide the
plant rate").  Before its first episode the controller checks against the plant's default rate; after it,
against the rate of the plant's reset request.  Through the parameter services ``ros2 param`` uses, on the
running graph, and at start-up.
"""
from __future__ import annotations

import subprocess
import sys

from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.rosenv import exe_path, ros_env


def _get(graph, node: str, name: str):
    from rcl_interfaces.srv import GetParameters

    cli = graph._node.create_client(GetParameters, f"/{node}/get_parameters")
    try:
        fut = cli.call_async(GetParameters.Request(names=[name]))
        graph._spin_until(fut, 20.0, f"{node}: get_parameters")
        return fut.result().values[0].double_value
    finally:
        graph._node.destroy_client(cli)


def test_rate_that_does_not_divide_is_refused_when_set(graph):
    [(ok, why)] = graph.set_parameters("controller", {"rate": 333.0})
    assert not ok and "controller rate 333 Hz does not divide the plant rate 1000 Hz" in why, why
    assert _get(graph, "controller", "rate") == 1000.0  # unchanged
    [(ok, why)] = graph.set_parameters("controller", {"rate": 500.0})
    assert ok, why
    try:
        graph.set_design(PAPER_DESIGNS["paper-ga-active"], "active")
        live = graph.run_episode(1801, 0.5)  # 500 Hz divides the plant's 1000 Hz: the episode runs
        assert live["error"] is None, live["error"]
        [(ok, why)] = graph.set_parameters("controller", {"rate": 300.0})
        assert not ok and "does not divide the plant rate 1000 Hz" in why and "default" not in why, why
    finally:
        [(ok, why)] = graph.set_parameters("controller", {"rate": 1000.0})
        assert ok, why


def test_passive_live_result_has_no_negative_zero(graph):
    import math

    graph.set_design(PAPER_DESIGNS["paper-ga-passive"], "passive")
    live = graph.run_episode(1802, 0.5)
    assert live["error"] is None, live["error"]
    for k in ("actuator_force_max", "actuator_force_rms", "actuator_power_mean", "actuator_power_max"):
        assert all(v == 0.0 and math.copysign(1.0, v) == 1.0 for v in live[k]), (k, live[k])


def test_rate_that_does_not_divide_is_refused_at_start_up():
    r = subprocess.run([sys.executable, exe_path("controller"), "--ros-args", "-p", "rate:=333.0"], env=ros_env(),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.strip().splitlines() == [
        "controller: error: node controller: controller rate 333 Hz does not divide the plant rate 1000 Hz "
        "(the plant's default: no episode yet)"], r.stderr
