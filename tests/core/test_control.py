"""Control laws beyond LQR (core.control) against oracles built here, not by the law module.

* skyhook / groundhook / hybrid are linear: the episode equals the LQR path (the
  evaluator's gain-based path, with the LQR design replaced by a gain built here
  from the corner geometry of the model's docstring), and the closed-loop poles
  eig(A - G K) equal those of the passive car with physical dampers added from
  the body corners to an inertial "sky" (and from the wheels to the ground);
* semi_skyhook: Karnopp's clipped law checked by hand on single states, never
  the wrong sign for a damper over whole episodes, and with c_min = c_max = c
  exactly the passive car with damper c;
* the new force and power metrics against plain numpy over full time histories.
"""
from __future__ import annotations

import numpy as np
import pytest

from susp_ros.core import lqr as lqr_mod
from susp_ros.core.control import LAWS, law_params, make_law, plant_designs
from susp_ros.core.evaluate import EpisodeConfig, evaluate, time_histories
from susp_ros.core.model import build_model
from susp_ros.core.params import PAPER_DESIGNS, Design, Vehicle
from susp_ros.core.road import make_road
from susp_ros.errors import ParameterError

DESIGN = PAPER_DESIGNS["paper-ga-passive"]
V = Vehicle()
SCALARS = ("seat_wrms", "body_wrms", "seat_acc_max", "seat_vdv", "seat_mtvv", "seat_jerk_max", "pitch_max_rad",
           "roll_max_rad", "objective")
CORNERS = ("travel_max", "tyre_defl_max", "wheel_disp_max", "actuator_force_max", "actuator_force_rms",
           "actuator_power_mean", "actuator_power_max")


def _geometry_gain(c_body: float, c_wheel: float) -> np.ndarray:
    """F_i = -c_body zb_i' + c_wheel zw_i' as F = -K x, from the docstring's corner layout.

    Corners 1 FL (a, W), 2 RL (-b, W), 3 FR (a, -W), 4 RR (-b, -W); a body point (x, y)
    moves by Z - x theta + y phi; state order Zp, Zp', Z, Z', phi, phi', theta, theta', Z1, Z1', ...
    """
    K = np.zeros((4, 16))
    for i, (x, y) in enumerate([(V.a, V.w), (-V.b, V.w), (V.a, -V.w), (-V.b, -V.w)]):
        K[i, 3] = c_body          # Z'
        K[i, 5] = c_body * y      # phi'
        K[i, 7] = -c_body * x     # theta'
        K[i, 9 + 2 * i] = -c_wheel  # Z_i'
    return K


def _same(a: dict, b: dict, rel: float) -> None:
    for k in SCALARS:
        assert a[k] == pytest.approx(b[k], rel=rel, abs=1e-14), k
    for k in CORNERS:
        np.testing.assert_allclose(a[k], b[k], rtol=rel, atol=1e-12, err_msg=k)


def _via_lqr_path(K: np.ndarray, cfg: EpisodeConfig, monkeypatch: pytest.MonkeyPatch) -> dict:
    """The evaluator's LQR path with the LQR design replaced by gain K."""
    def gains(A, G, w, r=1.0, tau=0.0):  # noqa: ANN001, ARG001
        return np.broadcast_to(K, (A.shape[0], 4, 16)).copy(), [None] * A.shape[0]
    with monkeypatch.context() as m:
        m.setattr(lqr_mod, "lqr_gains", gains)  # the plan designs the LQR
        return evaluate([DESIGN], cfg.replace(controller="lqr", controller_params=())).one(0)


@pytest.mark.parametrize("law,params,cb,cw", [
    ("skyhook", {"c_sky": 3000.0}, 3000.0, 0.0),
    ("groundhook", {"c_gnd": 1500.0}, 0.0, 1500.0),
    ("hybrid", {"c_sky": 3000.0, "c_gnd": 1500.0, "alpha": 0.3}, 0.3 * 3000.0, 0.7 * 1500.0),
])
@pytest.mark.parametrize("rate,limit", [(1000.0, None), (100.0, 400.0)])
def test_linear_laws_equal_the_lqr_path_with_the_geometric_gain(law, params, cb, cw, rate, limit, monkeypatch):
    cfg = EpisodeConfig(mode="active", controller=law, controller_params=tuple(params.items()), duration=3.0,
                        controller_rate=rate, force_limit=limit)
    r = evaluate([DESIGN], cfg).one(0)
    ref = _via_lqr_path(_geometry_gain(cb, cw), cfg, monkeypatch)
    _same(r, ref, 1e-12)
    assert r["controller"] == {"name": law, "params": params}
    assert max(r["actuator_force_max"]) > 10.0  # the law acted
    if limit:
        assert max(r["actuator_force_max"]) <= limit


@pytest.mark.parametrize("cb,cw", [(3000.0, 0.0), (0.0, 1500.0), (900.0, 1050.0)])
def test_closed_loop_poles_equal_the_car_with_sky_and_ground_dampers(cb, cw):
    model = build_model(V, [DESIGN])
    law = make_law("hybrid", V, 1, {"c_sky": cb + cw, "c_gnd": cb + cw, "alpha": cb / (cb + cw)})
    lam = np.linalg.eigvals(model.A[0] - model.G @ law.K[0])
    # the oracle, in the second-order model M q'' + C q' + K q = sum_i s_i F_i (s_i: +F on the
    # body corner, -F on wheel i): F_i = -cb zb_i' + cw zw_i' is the extra damping term
    # C' = C + sum_i s_i (cb b_i - cw e_i)^T with b_i . q' = zb_i' and e_i . q' = zw_i'
    C = model.C[0].copy()
    for i, (x, y) in enumerate([(V.a, V.w), (-V.b, V.w), (V.a, -V.w), (-V.b, -V.w)]):
        b = np.zeros(8)
        b[1], b[2], b[3] = 1.0, y, -x
        e = np.zeros(8)
        e[4 + i] = 1.0
        C += np.outer(b - e, cb * b - cw * e)
    Minv = np.linalg.inv(model.M)
    A = np.block([[np.zeros((8, 8)), np.eye(8)], [-Minv @ model.K[0], -Minv @ C]])
    ref = np.linalg.eigvals(A)
    np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(ref), rtol=1e-9, atol=1e-9)
    assert np.max(lam.real) < 0


def test_hybrid_alpha_one_and_zero_equal_skyhook_and_groundhook():
    base = dict(duration=3.0, mode="active")
    sky = evaluate([DESIGN], EpisodeConfig(controller="skyhook", controller_params=(("c_sky", 2500.0),),
                                           **base)).one(0)
    gnd = evaluate([DESIGN], EpisodeConfig(controller="groundhook", controller_params=(("c_gnd", 800.0),),
                                           **base)).one(0)
    for alpha, ref in ((1.0, sky), (0.0, gnd)):
        h = evaluate([DESIGN], EpisodeConfig(controller="hybrid", controller_params=(
            ("c_sky", 2500.0), ("c_gnd", 800.0), ("alpha", alpha)), **base)).one(0)
        _same(h, ref, 0.0)


def test_karnopp_clipped_force_by_hand():
    law = make_law("semi_skyhook", V, 1, {"c_min": 1000.0, "c_max": 4000.0, "c_sky": 1000.0})
    Vb, Vw = law.Vb, law.Vw

    def state(vb: float, v: float) -> np.ndarray:
        # body bounce rate vb (all corners), wheel i at vb - v: v_rel = v at every corner
        x = np.zeros(16)
        x[3] = vb
        x[9::2] = vb - v
        assert np.allclose(Vb @ x, vb) and np.allclose((Vb - Vw) @ x, v)
        return x[None]

    # demand -1000 N; damper can give it with c = 2000 in [1000, 4000]: total -1000, actuator -(2000-1000)*0.5
    np.testing.assert_allclose(law.force(state(1.0, 0.5)), -500.0)
    # wrong sign (demand pushes against a compression): c_min only, actuator adds nothing
    np.testing.assert_array_equal(law.force(state(1.0, -0.5)), 0.0)
    # demand needs c = 10000 > c_max: c_max, actuator -(4000-1000)*0.1
    np.testing.assert_allclose(law.force(state(1.0, 0.1)), -300.0)
    # no relative velocity: no damper force
    np.testing.assert_array_equal(law.force(state(1.0, 0.0)), 0.0)


@pytest.mark.parametrize("rate,limit", [(1000.0, None), (200.0, 300.0)])
def test_semi_skyhook_never_produces_a_wrong_sign_damper_force(rate, limit):
    params = {"c_min": 900.0, "c_max": 5000.0, "c_sky": 6000.0}
    road = make_road({"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": 3}, a=V.a, b=V.b)
    cfg = EpisodeConfig(mode="active", controller="semi_skyhook", controller_params=tuple(params.items()),
                        duration=4.0, road=road, controller_rate=rate, force_limit=limit)
    _, y = time_histories(DESIGN, cfg)
    every = int(1000.0 / rate)
    k = np.arange(0, y["force_1"].size - 1, every)  # update samples; the force acts from k to k + 1
    n_active = 0
    for i in range(1, 5):
        f = y[f"force_{i}"][k + 1]
        v = y[f"travel_rate_{i}"][k]
        total = f - params["c_min"] * v  # the damper's whole force at the update instant
        assert np.all(f * v <= 0.0), i
        assert np.all(total * v <= 0.0), i
        bound = (params["c_max"] - params["c_min"]) * np.abs(v)
        assert np.all(np.abs(f) <= bound * (1 + 1e-12)), i
        if limit:
            assert np.all(np.abs(f) <= limit)
        n_active += np.count_nonzero(f)
    assert n_active > 100  # the controllable part did act


def test_semi_skyhook_with_c_min_equal_c_max_is_the_passive_damper_exactly():
    c = 1800.0
    cfg = EpisodeConfig(mode="active", controller="semi_skyhook", duration=3.0,
                        controller_params=(("c_min", c), ("c_max", c), ("c_sky", 4000.0)))
    r = evaluate([DESIGN], cfg, method="stepper")  # the numpy stepper: bit for bit the passive one
    passive = Design(**{**DESIGN.as_dict(), "cf": c, "cr": c})
    ref = evaluate([passive], EpisodeConfig(duration=3.0), method="stepper").one(0)
    one = r.one(0)
    assert one["design"] == passive.as_dict()  # the passive dampers were replaced by c_min
    for k in SCALARS:
        assert one[k] == ref[k], k
    for k in CORNERS:
        assert one[k] == ref[k], k
    # the default engine (issue 19: the nonlinear car's compiled stepper) sums in another order
    fast = evaluate([DESIGN], cfg).one(0)
    for k in SCALARS:
        assert fast[k] == pytest.approx(ref[k], rel=1e-12, abs=1e-12), k
    assert one["actuator_force_max"] == [0.0] * 4
    _, y = time_histories(DESIGN, cfg)
    assert all(np.all(y[f"force_{i}"] == 0.0) for i in range(1, 5))


@pytest.mark.parametrize("law", ["lqr", "skyhook", "semi_skyhook"])
def test_force_and_power_metrics_equal_numpy_over_the_time_history(law):
    cfg = EpisodeConfig(mode="active", controller=law, duration=3.0)
    _, y = time_histories(DESIGN, cfg)
    f = np.stack([y[f"force_{i}"] for i in range(1, 5)])
    v = np.stack([y[f"travel_rate_{i}"] for i in range(1, 5)])
    # the extension rate row is zb' - zw' of the state
    law_obj = make_law("skyhook", V, 1)
    np.testing.assert_allclose(v.T, y["x"] @ (law_obj.Vb - law_obj.Vw).T, rtol=0, atol=1e-15)
    p = np.abs(f * v)
    for method in ("auto", "stepper") + (("modal-numpy",) if law != "semi_skyhook" else ()):
        r = evaluate([DESIGN], cfg, method=method).one(0)
        np.testing.assert_allclose(r["actuator_force_rms"], np.sqrt((f ** 2).mean(axis=1)), rtol=1e-9)
        np.testing.assert_allclose(r["actuator_power_mean"], p.mean(axis=1), rtol=1e-9)
        np.testing.assert_allclose(r["actuator_power_max"], p.max(axis=1), rtol=1e-9)
        np.testing.assert_allclose(r["actuator_force_max"], np.abs(f).max(axis=1), rtol=1e-9)
    assert min(r["actuator_power_mean"]) > 0.0


def test_passive_episode_has_no_force_or_power():
    r = evaluate([DESIGN], EpisodeConfig(duration=2.0)).one(0)
    for k in ("actuator_force_rms", "actuator_power_mean", "actuator_power_max"):
        assert r[k] == [0.0] * 4
    assert "controller" not in r


def test_population_with_per_design_law_values_equals_one_by_one():
    X = np.array([DESIGN.as_array(), PAPER_DESIGNS["paper-ga-active"].as_array()])
    vals = {"c_min": np.array([900.0, 1300.0]), "c_max": np.array([3000.0, 6000.0]), "c_sky": np.array([2e3, 7e3])}
    cfg = EpisodeConfig(mode="active", controller="semi_skyhook", duration=2.0)
    both = evaluate(X, cfg, law_values=vals).to_dicts()
    for p in range(2):
        single = cfg.replace(controller_params=tuple((k, float(v[p])) for k, v in vals.items()))
        one = evaluate(X[p:p + 1], single).one(0)
        _same(both[p], one, 1e-11)  # batched products round differently
        assert both[p]["design"]["cf"] == both[p]["design"]["cr"] == vals["c_min"][p]
        assert both[p]["controller"]["params"]["c_sky"] == vals["c_sky"][p]


def test_plant_designs_only_semi_skyhook_replaces_the_dampers():
    x = DESIGN.as_array()[None]
    for law in LAWS:
        out = plant_designs(law, x, {"c_min": 900.0} if law == "semi_skyhook" else None)
        if law == "semi_skyhook":
            assert out[0, 3] == out[0, 5] == 900.0 and np.array_equal(np.delete(out, [3, 5]), np.delete(x, [3, 5]))
        else:
            assert np.array_equal(out, x)


@pytest.mark.parametrize("law,params,match", [
    ("fancy", {}, "unknown controller law"),
    ("skyhook", {"c_gnd": 1.0}, "no parameter 'c_gnd'"),
    ("skyhook", {"c_sky": -1.0}, "c_sky"),
    ("hybrid", {"alpha": 1.5}, "alpha"),
    ("semi_skyhook", {"c_sky": float("nan")}, "c_sky"),
    ("semi_skyhook", {"c_min": 3000.0, "c_max": 2000.0}, "c_max >= c_min"),
    ("semi_skyhook", {"c_min": 500.0}, "c_min"),  # below the plant's damper range
])
def test_bad_law_or_parameter_is_refused_with_its_name(law, params, match):
    with pytest.raises(ParameterError, match=match):
        law_params(law, params)
    with pytest.raises(ParameterError, match=match):
        EpisodeConfig(mode="active", controller=law, controller_params=tuple(params.items()))


def test_modal_method_refuses_the_nonlinear_law():
    with pytest.raises(ParameterError, match="linear law"):
        evaluate([DESIGN], EpisodeConfig(mode="active", controller="semi_skyhook", duration=1.0), method="modal")


def test_search_space_with_a_law_and_the_batch_evaluator():
    from susp_ros.core.control import OPT_BOUNDS
    from susp_ros.optim.problem import BatchEvaluator, SearchSpace

    space = SearchSpace.default(controller="hybrid")
    assert space.names[6:] == ("ctrl.c_sky", "ctrl.c_gnd", "ctrl.alpha")
    bounds = [(a, b) for a, b in zip(space.lower[6:], space.upper[6:], strict=True)]
    assert bounds == list(OPT_BOUNDS["hybrid"].values())
    assert not space.with_lqr and space.law_names == ("c_sky", "c_gnd", "alpha")
    X = np.array([[*DESIGN.as_array(), 3000.0, 800.0, 0.25], [*DESIGN.as_array(), 500.0, 2000.0, 0.9]])
    cfg = EpisodeConfig(mode="active", controller="hybrid", duration=1.0)
    out = BatchEvaluator("active", cfg, space)(X)
    for x, r in zip(X, out, strict=True):
        assert r["controller"] == {"name": "hybrid", "params": {"c_sky": x[6], "c_gnd": x[7], "alpha": x[8]}}
        one = evaluate([DESIGN], cfg.replace(controller_params=(("c_sky", x[6]), ("c_gnd", x[7]),
                                                                ("alpha", x[8])))).one(0)
        assert r["seat_wrms"] == pytest.approx(one["seat_wrms"], rel=1e-12)
    with pytest.raises(ParameterError, match="lqr law"):
        SearchSpace.default(with_lqr=True, controller="skyhook")
    with pytest.raises(ParameterError, match="unknown controller"):
        SearchSpace.default(controller="fancy")
    with pytest.raises(ParameterError, match="active mode"):
        BatchEvaluator("passive", cfg, space)
    with pytest.raises(ParameterError, match=r"within \[0, 1\]"):
        SearchSpace(space.names, space.lower, np.r_[space.upper[:8], 2.0])


def test_eval_cli_names_the_law_and_refuses_bad_parameters(capsys):
    import json

    from susp_ros.cli import main

    assert main(["eval", "--duration", "1", "--controller", "skyhook", "--controller-param", "c_sky=2500",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["mode"] == "active" and r["controller"] == {"name": "skyhook", "params": {"c_sky": 2500.0}}
    ref = evaluate([DESIGN], EpisodeConfig(mode="active", duration=1.0, controller="skyhook",
                                           controller_params=(("c_sky", 2500.0),))).one(0)
    assert r["seat_wrms"] == ref["seat_wrms"] and r["actuator_power_mean"] == ref["actuator_power_mean"]
    for bad in (["--controller", "skyhook", "--controller-param", "c_gnd=1"],
                ["--controller", "skyhook", "--controller-param", "c_sky"],
                ["--controller-param", "c_sky=1"],
                ["--controller", "skyhook", "--mode", "passive"]):
        assert main(["eval", "--duration", "1", *bad]) == 2
        err = capsys.readouterr().err
        assert "c_gnd" in err or "KEY=VALUE" in err or "--controller" in err, err
