"""Your own controller node in place of ``controller``; optimising a law through both back-ends.

Its own module: these tests start their own graphs, which must not share the ROS
domain with the module-scoped graph of test_graph_laws.py.

Oracles: for the example PD controller (examples/pd_controller, which imports nothing
from susp_ros) the evaluator's LQR path run with the PD's gain matrix, built here;
for the optimiser, the batch back-end (evaluator nodes) against the graph back-end.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from susp_ros.core import evaluate as ev
from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS

KEYS = ("seat_wrms", "body_wrms", "seat_acc_max", "seat_jerk_max", "body_jerk_max", "pitch_max_rad", "roll_max_rad",
        "seat_vdv", "seat_mtvv", "objective")
CORNERS = ("travel_max", "tyre_defl_max", "wheel_disp_max", "actuator_force_max", "actuator_force_rms",
           "actuator_power_mean", "actuator_power_max")


def _compare(live: dict, batch: dict, rtol: float = 1e-9) -> None:
    assert live["error"] is None, live["error"]
    for k in KEYS:
        assert live[k] == pytest.approx(batch[k], rel=rtol, abs=1e-12), k
    for k in CORNERS:
        np.testing.assert_allclose(live[k], batch[k], rtol=rtol, atol=1e-12, err_msg=k)

ROOT = Path(__file__).resolve().parents[2]
DESIGN = PAPER_DESIGNS["paper-ga-passive"]


def test_example_pd_controller_in_place_of_the_controller(tmp_path, monkeypatch):
    from susp_ros.graph import Graph

    kp, kd = 5000.0, 2500.0
    script = ROOT / "examples" / "pd_controller" / "pd_controller.py"
    import ast
    mods = {a.name for n in ast.walk(ast.parse(script.read_text())) if isinstance(n, ast.Import) for a in n.names}
    mods |= {n.module for n in ast.walk(ast.parse(script.read_text())) if isinstance(n, ast.ImportFrom)}
    assert not any(str(m).split(".")[0] == "susp_ros" for m in mods), mods
    cmd = [sys.executable, str(script), "--ros-args", "-p", f"kp:={kp}", "-p", f"kd:={kd}"]
    with Graph(log_dir=tmp_path, controller_cmd=cmd) as g:
        g.set_design(DESIGN, "active")
        live = g.run_episode(7, 2.0)
    # oracle: the evaluator's LQR path with the PD gain F_i = -(kp Z + kd Z') at every corner
    K = np.zeros((4, 16))
    K[:, 2], K[:, 3] = kp, kd

    def gains(A, G, w, r=1.0):  # noqa: ANN001, ARG001
        return np.broadcast_to(K, (A.shape[0], 4, 16)).copy(), [None] * A.shape[0]
    monkeypatch.setattr(ev.lqr_mod, "lqr_gains", gains)
    batch = evaluate_one(DESIGN, EpisodeConfig(mode="active", duration=2.0))
    _compare(live, batch)
    assert min(live["actuator_force_max"]) > 1.0


def test_optimize_a_law_batch_and_graph_backends_agree(tmp_path):
    from susp_ros.commands.optimize_cmd import optimize
    from susp_ros.core.control import OPT_BOUNDS
    from susp_ros.optim import read_trial_log

    kw = dict(pop_size=4, duration=1.0, controller="semi_skyhook")
    a = optimize("ga", "active", 3, 8, backend="batch", log=str(tmp_path / "a.jsonl"), **kw)
    b = optimize("ga", "active", 3, 8, backend="graph", log=str(tmp_path / "b.jsonl"), **kw)
    _, ta, _ = read_trial_log(tmp_path / "a.jsonl")
    _, tb, _ = read_trial_log(tmp_path / "b.jsonl")
    assert len(ta) == len(tb) == 8
    for x, y in zip(ta, tb, strict=True):
        assert list(x.x) == list(y.x) and len(x.x) == 9
        for k in ("seat_wrms", "objective"):
            assert y.result[k] == pytest.approx(x.result[k], rel=1e-9)
        np.testing.assert_allclose(y.result["actuator_power_mean"], x.result["actuator_power_mean"], rtol=1e-9)
        assert x.result["design"]["cf"] == x.x[6]  # the plant's dampers are c_min
    c = a["controller"]
    assert c["name"] == "semi_skyhook" and set(c["params"]) == set(OPT_BOUNDS["semi_skyhook"])
    assert a["best_objective"] == pytest.approx(b["best_objective"], rel=1e-9)
