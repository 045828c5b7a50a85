"""The episode plan: what it holds, what it refuses, and that nothing else assembles an episode.

Oracles: python-control's ``lqr`` called here on the model's matrices, ``scipy.linalg.expm`` of the
model's A, the core's own pieces (``build_model``, ``make_law``) called directly, and the source
tree (which modules call ``build_model(`` or ``lqr_gain(``).
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from susp_ros.core import frequency as fq
from susp_ros.core.evaluate import EpisodeConfig
from susp_ros.core.model import OUT, build_model, output_matrices
from susp_ros.core.params import PAPER_DESIGNS, Vehicle, design_matrix
from susp_ros.core.plan import EpisodePlan
from susp_ros.errors import LQRDesignError, ParameterError

V = Vehicle()
GA, GP = PAPER_DESIGNS["paper-ga-active"], PAPER_DESIGNS["paper-ga-passive"]
X = design_matrix([GA, GP, PAPER_DESIGNS["paper-sa-active"]])


def test_lqr_plan_holds_python_controls_gain_on_the_plant_model():
    import control

    w = np.linspace(0.0, 3.0, 16)
    plan = EpisodePlan.build(V, X, mode="active", law="lqr", lqr_log_weights=w, lqr_r=0.5, fs=1000.0,
                             controller_rate=250.0, force_limit=300.0)
    m = build_model(V, X)
    assert np.array_equal(plan.model.A, m.A) and np.array_equal(plan.plant, X)
    for p in range(3):
        K, _, _ = control.lqr(m.A[p], m.G, np.diag(10.0 ** w), 0.5 * np.eye(4))
        np.testing.assert_allclose(plan.K[p], K, rtol=1e-10, atol=1e-10)
    assert plan.every == 4 and plan.force_limit == 300.0 and not plan.lti
    assert plan.lqr_errors == [None] * 3 and not plan.lqr_failed.any()
    np.testing.assert_allclose(plan.disc.Phi, scipy.linalg.expm(m.A * 1e-3), rtol=1e-12, atol=1e-14)
    ctl = plan.controller()
    assert ctl.every == 4 and ctl.limit == 300.0 and ctl.K is plan.K and ctl.law is None


def test_semi_active_plan_replaces_the_dampers_and_has_no_frequency_response():
    plan = EpisodePlan.from_config(EpisodeConfig(mode="active", controller="semi_skyhook",
                                                 controller_params=(("c_min", 1000.0),)), X)
    assert np.array_equal(plan.designs, X)
    assert np.all(plan.plant[:, [3, 5]] == 1000.0) and np.array_equal(plan.plant[:, [0, 1, 2, 4]],
                                                                       X[:, [0, 1, 2, 4]])
    assert np.array_equal(plan.model.C, build_model(V, plan.plant).C)
    assert plan.K is None and plan.nonlinear is not None and not plan.lti
    with pytest.raises(ParameterError, match="needs a linear law"):
        fq.frequency_response(plan, [1.0])


def test_controller_plan_checks_the_plants_dampers_and_the_lqr():
    params = {"c_min": 875.0, "c_max": 4000.0, "c_sky": 4000.0}
    with pytest.raises(ParameterError, match=r"semi_skyhook replaces the suspension dampers: the plant's cf "
                                             r"\(2012\) and cr \(1848\) must equal semi_skyhook.c_min \(875 N s/m\)"):
        EpisodePlan.for_controller(V, GA, "semi_skyhook", params)
    ok = EpisodePlan.for_controller(V, dataclasses.replace(GA, cf=875.0, cr=875.0), "semi_skyhook", params)
    assert ok.law is not None and ok.law.name == "semi_skyhook"
    with pytest.raises(LQRDesignError, match="Hamiltonian"):  # no LQR: the batch plan marks it, this one raises
        EpisodePlan.for_controller(V, GA, "lqr", {}, lqr_log_weights=np.full(16, 16.0), lqr_r=1e-12)
    batch = EpisodePlan.build(V, [GA, GP], mode="active", law="lqr", lqr_log_weights=np.full(16, 16.0), lqr_r=1e-12)
    assert batch.lqr_failed.all() and np.array_equal(batch.K, np.zeros((2, 4, 16)))


def test_plant_plan_has_no_law_and_the_models_output_rows():
    plan = EpisodePlan.for_plant(V, GP, "active", 500.0, 0.1)
    assert plan.law is None and plan.K is None and not plan.controller().active
    assert plan.n_steps == 50 and plan.dt == 1.0 / 500.0
    Cx, Dq, Df = output_matrices(build_model(V, [GP]))
    c, d, f = plan.output_rows(["seat_acc", OUT["tyre_defl_2"]])
    assert np.array_equal(c[0], Cx[0, [OUT["seat_acc"], OUT["tyre_defl_2"]]])
    assert np.array_equal(d[0], Dq[0, [OUT["seat_acc"], OUT["tyre_defl_2"]]])
    assert np.array_equal(f[0], Df[0, [OUT["seat_acc"], OUT["tyre_defl_2"]]])
    x = np.ones((1, 16))
    np.testing.assert_array_equal(plan.stepper(x).x, x)


def test_subset_equals_the_plan_built_for_those_designs():
    plan = EpisodePlan.build(V, X, mode="active", law="hybrid", law_values={"alpha": np.array([0.1, 0.5, 0.9])})
    _ = plan.disc  # discretised: the subset takes its rows
    sub, again = plan.subset([2, 0]), plan.rebuilt([2, 0])
    alone = EpisodePlan.build(V, X[[2, 0]], mode="active", law="hybrid", law_values={"alpha": np.array([0.9, 0.1])})
    for p in (sub, again):
        assert np.array_equal(p.plant, alone.plant)
        np.testing.assert_array_equal(p.K, alone.K)
        np.testing.assert_allclose(p.disc.Phi, alone.disc.Phi, rtol=0, atol=1e-15)
    assert [d["params"]["alpha"] for d in sub.controllers()] == [0.9, 0.1]


def test_bad_plans_are_refused():
    with pytest.raises(ParameterError, match="mode"):
        EpisodePlan.build(V, X, mode="semi")
    with pytest.raises(ParameterError, match="must divide the plant rate"):
        EpisodePlan.build(V, X, mode="active", fs=1000.0, controller_rate=300.0)
    with pytest.raises(ParameterError, match="finite and > 0"):
        EpisodePlan.for_plant(V, GP, "passive", 0.0, 1.0)
    with pytest.raises(ParameterError, match="c_sky"):
        EpisodePlan.build(V, X, mode="active", law="skyhook", law_values={"c_sky": -1.0})
    with pytest.raises(ParameterError, match="gain of a plan"):
        fq.frequency_response(EpisodePlan.build(V, X), [1.0], K=np.zeros((4, 16)))


ROOT = Path(__file__).resolve().parents[2] / "susp_ros"
#: the plant node is wired to EpisodePlan.for_plant when the node's rewrite is merged (it is being rewritten
#: in parallel); until then it is the one other module that builds a model
PENDING: set[str] = set()


def test_only_the_plan_builds_models_and_designs_lqrs():
    calls = re.compile(r"(?<![\w.])(?:\w+\.)?(build_model|lqr_gains?)\(")
    found = {}
    for p in ROOT.rglob("*.py"):
        rel = p.relative_to(ROOT).as_posix()
        names = {m.group(1) for line in p.read_text().splitlines() if not line.lstrip().startswith("def ")
                 for m in calls.finditer(line)}
        if names:
            found[rel] = names
    # lqr.py's lqr_gains calls its own lqr_gain (the per-design loop)
    assert set(found) - PENDING == {"core/plan.py", "core/lqr.py"}, found
    assert found["core/lqr.py"] == {"lqr_gain"}
