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
from nodetest_util import batch_and_graph_trials, compare_live_batch

from susp_ros.core import plan as plan_mod
from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS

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

    def gains(A, G, w, r=1.0, tau=0.0):  # noqa: ANN001, ARG001
        return np.broadcast_to(K, (A.shape[0], 4, 16)).copy(), [None] * A.shape[0]
    monkeypatch.setattr(plan_mod.lqr_mod, "lqr_gains", gains)  # the plan designs every LQR
    batch = evaluate_one(DESIGN, EpisodeConfig(mode="active", duration=2.0))
    compare_live_batch(live, batch)
    assert min(live["actuator_force_max"]) > 1.0


def test_optimize_a_law_batch_and_graph_backends_agree(tmp_path):
    from susp_ros.commands.optimize_cmd import optimize
    from susp_ros.core.control import OPT_BOUNDS

    kw = dict(pop_size=4, duration=1.0, controller="semi_skyhook")
    a, b, ta, tb = batch_and_graph_trials(optimize, tmp_path, **kw)
    for x, y in zip(ta, tb, strict=True):
        assert list(x.x) == list(y.x) and len(x.x) == 9
        for k in ("seat_wrms", "objective"):
            assert y.result[k] == pytest.approx(x.result[k], rel=1e-9)
        np.testing.assert_allclose(y.result["actuator_power_mean"], x.result["actuator_power_mean"], rtol=1e-9)
        assert x.result["design"]["cf"] == x.x[6]  # the plant's dampers are c_min
    c = a["controller"]
    assert c["name"] == "semi_skyhook" and set(c["params"]) == set(OPT_BOUNDS["semi_skyhook"])
    assert a["best_objective"] == pytest.approx(b["best_objective"], rel=1e-9)
