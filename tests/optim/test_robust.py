"""Robust optimisation over scenarios (``susp optimize --objective robust``), against independent oracles.

The oracles: the plain batch evaluator of the base episode (one scenario equal to it is the plain
objective and the same seeded GA), independent per-scenario ``evaluate`` calls combined with Python's
``statistics`` module (mean, population std, max), and the best design evaluated again on each scenario.
Short episodes (2 s) and small populations keep every test to a few seconds.
"""
from __future__ import annotations

import csv
import json
import statistics

import numpy as np
import pytest

from susp_ros.cli import main
from susp_ros.commands.optimize_cmd import _draw_scenarios, scenario_configs
from susp_ros.core.evaluate import EpisodeConfig, evaluate
from susp_ros.core.params import DESIGN_NAMES
from susp_ros.errors import ConfigError, ParameterError
from susp_ros.optim import SearchSpace, run
from susp_ros.optim.nsga2 import objectives_of
from susp_ros.optim.problem import BatchEvaluator
from susp_ros.optim.robust import RobustEvaluator, scenario_flat, scenarios_from_data

DURATION = 2.0
SPACE = SearchSpace.default()
#: three scenarios that move the numbers: a faster paper road, a lighter body, an ISO 8608 class C road
SCENARIOS = [{"name": "fast", "road.paper.speed": 30.0},
             {"name": "light", "vehicle.m": 1800.0},
             {"name": "C20", "road.iso8608.road_class": "C", "road.iso8608.speed": 20.0, "road.iso8608.seed": 1}]


def _configs(data, mode="passive"):
    """The command's episodes of the scenarios (the base: the paper's road, ``mode``, 2 s)."""
    return scenario_configs({"mode": mode, "duration": DURATION}, scenarios_from_data(data))


def _robust(data, **kw):
    return RobustEvaluator("passive", _configs(data), scenarios=scenarios_from_data(data), space=SPACE, **kw)


@pytest.fixture(scope="module")
def population():
    return SPACE.from_unit(np.random.default_rng(7).random((5, 6)))


def test_one_scenario_equal_to_the_base_is_the_plain_objective_and_the_same_ga():
    base = EpisodeConfig(duration=DURATION)
    (cfg,) = _configs([{}])
    assert cfg == base
    plain = BatchEvaluator("passive", base, SPACE)
    for how, k in (("mean-std", 2.5), ("worst", None)):
        rob = RobustEvaluator("passive", [cfg], how=how, k=k, space=SPACE)
        a = run("ga", plain, SPACE, seed=4, budget=16, pop_size=8)
        b = run("ga", rob, SPACE, seed=4, budget=16, pop_size=8)
        assert np.array_equal(a.X, b.X) and np.array_equal(a.objectives, b.objectives)
        assert np.array_equal(a.best_x, b.best_x) and a.best_objective == b.best_objective
        assert b.best["seat_wrms"] == a.best["seat_wrms"] and b.best["g"] == a.best["g"]


def test_mean_std_and_worst_are_those_of_independent_evaluate_calls(population):
    configs = _configs(SCENARIOS)
    assert configs[2].road.road_class == "C" and configs[1].vehicle.m == 1800.0  # the keys were applied
    per = [evaluate(population, c).to_dicts() for c in configs]
    ys = [[r["objective"] for r in rs] for rs in per]
    assert len({round(y[0], 9) for y in ys}) == 3, "the scenarios must differ, else the check is empty"
    k = 1.5
    ms = _robust(SCENARIOS, how="mean-std", k=k)(population)
    wc = _robust(SCENARIOS, how="worst")(population)
    m0 = _robust(SCENARIOS, how="mean-std", k=0.0)(population)
    for p in range(len(population)):
        col = [ys[s][p] for s in range(3)]
        assert ms[p]["objective"] == pytest.approx(statistics.fmean(col) + k * statistics.pstdev(col), rel=1e-12)
        assert m0[p]["objective"] == pytest.approx(statistics.fmean(col), rel=1e-12)
        assert wc[p]["objective"] == max(col)
        assert wc[p]["objective"] >= m0[p]["objective"]
        aw = [per[s][p]["seat_wrms"] for s in range(3)]
        assert ms[p]["seat_wrms"] == pytest.approx(statistics.fmean(aw) + k * statistics.pstdev(aw), rel=1e-12)
        assert wc[p]["travel_max"] == [max(per[s][p]["travel_max"][i] for s in range(3)) for i in range(4)]
        assert ms[p]["g"] == [max(per[s][p]["g"][i] for s in range(3)) for i in range(17)]  # g: the worst case
        assert ms[p]["feasible"] == all(per[s][p]["feasible"] for s in range(3))
        for row, name, r in zip(ms[p]["scenarios"], ("fast", "light", "C20"), (per[s][p] for s in range(3)),
                                strict=True):
            assert row["scenario"] == name and row["objective"] == r["objective"]
            assert row["tyre_load_ratio_max"] == max(r["tyre_load_ratio_max"])
            assert row["violated"] == [f"g{i + 1}" for i, g in enumerate(r["g"]) if g > 0]


def test_a_seeded_robust_ga_is_reproducible_and_nsga2_ranks_the_combined_metrics():
    configs = _configs(SCENARIOS[:2])
    ev = RobustEvaluator("passive", configs, how="mean-std", k=1.0, space=SPACE)
    a = run("ga", ev, SPACE, seed=11, budget=16, pop_size=8)
    b = run("ga", RobustEvaluator("passive", configs, how="mean-std", k=1.0, space=SPACE), SPACE, seed=11,
            budget=16, pop_size=8)
    c = run("ga", ev, SPACE, seed=12, budget=16, pop_size=8)
    assert np.array_equal(a.X, b.X) and np.array_equal(a.objectives, b.objectives)
    assert not np.array_equal(a.X, c.X)
    assert a.best_objective == min(a.objectives)
    n = run("nsga2", RobustEvaluator("passive", configs, how="worst", space=SPACE), SPACE, seed=3, budget=16,
            pop_size=8)
    for F, r in zip(n.pareto.F, n.pareto.results, strict=True):
        assert np.array_equal(F, objectives_of(r))  # the combined seat a_w, worst-corner tyre deflection, travel
        assert F[0] == max(row["seat_wrms"] for row in r["scenarios"])


def test_a_payload_scenario_loads_the_body_and_drawn_scenarios_are_seeded(population):
    (cfg,) = _configs([{"payload.mass": 300.0, "payload.x": -0.5}])
    v = EpisodeConfig().vehicle
    assert cfg.vehicle.m == v.m + 300.0
    assert cfg.vehicle.a + cfg.vehicle.b == pytest.approx(v.a + v.b, rel=1e-15)
    assert cfg.vehicle.a - v.a == pytest.approx(300.0 * 0.5 / (v.m + 300.0), rel=1e-12)  # the CG moves back
    doc = {"draw": 4, "seed": 2, "factors": {"payload.mass": [0, 400], "road.paper.speed": [15, 25]}}
    a = scenarios_from_data(doc, draw=_draw_scenarios)
    assert [s.name for s in a] == ["d1", "d2", "d3", "d4"]
    assert a == scenarios_from_data(doc, draw=_draw_scenarios)
    assert a != scenarios_from_data({**doc, "seed": 3}, draw=_draw_scenarios)
    assert all(0 <= s.values["payload.mass"] <= 400 and 15 <= s.values["road.paper.speed"] <= 25 for s in a)
    # a degenerate distribution: four equal scenarios, std 0, the plain objective
    same = scenarios_from_data({"draw": 4, "payload.mass": 0.0}, draw=_draw_scenarios)
    got = RobustEvaluator("passive", scenario_configs({"mode": "passive", "duration": DURATION}, same), k=3.0,
                          space=SPACE)(population[:2])
    plain = BatchEvaluator("passive", EpisodeConfig(duration=DURATION), SPACE)(population[:2])
    assert [r["objective"] for r in got] == [r["objective"] for r in plain]


@pytest.mark.parametrize(("data", "words"), [
    ([], "the list of scenarios is empty"),
    ({"road.type": "paper"}, "expected a YAML list"),
    ([{"vehicle.m": 1400}, "x"], "scenario 2 is a str"),
    ([{"design.kp": 1e4}], "unknown key 'design.kp'"),
    ([{"plant_rate": 500}], "unknown key 'plant_rate'"),
    ([{"vehicle.m": [1, 2]}], "must be a single value"),
    ([{"name": "a"}, {"name": "a"}], "scenario names repeat: a"),
    ({"draw": 0, "vehicle.m": [1, 2]}, "draw must be an integer >= 1"),
    ({"draw": 2, "seed": -1, "vehicle.m": [1, 2]}, "seed must be an integer >= 0"),
    ({"draw": 2}, "needs the distributions"),
    ({"draw": 2, "design.kp": [1, 2]}, "unknown key 'design.kp'"),
    ({"draw": 2, "factors": {"vehicle.m": [1, 2]}, "more": 1}, "unknown key 'more'"),
])
def test_a_bad_scenario_list_is_refused_with_its_reason(data, words):
    with pytest.raises(ConfigError, match=words):
        scenarios_from_data(data, "f.yaml")


def test_a_key_that_would_not_act_on_the_scenario_is_refused():
    with pytest.raises(ConfigError, match="road.csv.speed is a key of the csv road"):
        _configs([{"road.type": "paper", "road.csv.speed": 3.0}])
    with pytest.raises(ConfigError, match="scenario 1 .*lqr.r acts on the LQR of an active episode"):
        _configs([{"lqr.r": 2.0}])
    assert scenario_flat({"road.type": "paper"}, {"road.iso8608.speed": 3.0})["road.type"] == "iso8608"
    with pytest.raises(ConfigError, match="keys of the roads csv and iso8608"):
        scenario_flat({}, {"road.iso8608.speed": 3.0, "road.csv.speed": 3.0})
    with pytest.raises(ParameterError, match="k must be finite and >= 0"):
        RobustEvaluator("passive", [EpisodeConfig(duration=DURATION)], k=-1.0)


def _write(tmp_path, text):
    f = tmp_path / "scenarios.yaml"
    f.write_text(text)
    return str(f)


@pytest.mark.parametrize(("text", "extra", "words"), [
    ("- vehicle.mass: 1400\n", [], "scenario 1 (s1): unknown factor 'vehicle.mass' (did you mean vehicle.m?)"),
    ("- payload.y: 0.3\n", [], "payload.y = 0.3 m: the model's corners"),
    ("draw: 2\npayload.mass: {dist: normal, mean: 100, sd: -1}\n", [], "must be > 0"),
    ("[]\n", [], "the list of scenarios is empty"),
    ("- foo: 1\n", [], "unknown key 'foo'"),
    ("- road.iso8608.road_class: Z\n", [], "scenario 1 (s1): "),
    ("- vehicle.m: 1400\n", ["--k", "-1"], "k must be finite and >= 0"),
    ("- vehicle.m: 1400\n", ["--robust", "worst", "--k", "2"], "the worst case takes none"),
])
def test_susp_optimize_robust_refuses_a_bad_file_in_one_line(tmp_path, capsys, text, extra, words):
    f = _write(tmp_path, text)
    assert main(["optimize", "--objective", "robust", "--scenarios", f, "--budget", "8", "--pop-size", "4",
                 *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1, err


def test_scenario_flags_without_the_robust_objective_are_refused(tmp_path, capsys):
    assert main(["optimize", "--scenarios", _write(tmp_path, "- {}\n"), "--objective", "spectral"]) == 2
    assert "belong to --objective robust" in capsys.readouterr().err
    assert main(["optimize", "--objective", "robust"]) == 2
    assert "needs --scenarios" in capsys.readouterr().err


def test_susp_optimize_robust_writes_the_best_designs_breakdown(tmp_path, capsys):
    f = _write(tmp_path, "- name: base\n- name: fast\n  road.paper.speed: 30\n- vehicle.m: 1800\n")
    out, table = tmp_path / "summary.json", tmp_path / "best.csv"
    assert main(["optimize", "--objective", "robust", "--scenarios", f, "--robust", "mean-std", "--k", "1",
                 "--method", "ga", "--budget", "8", "--pop-size", "4", "--seed", "5", "--duration", str(DURATION),
                 "--json", "--out", str(out), "--breakdown", str(table)]) == 0
    best = json.loads(capsys.readouterr().out)
    s = json.loads(out.read_text())
    assert best["optimization"]["robust"]["combine"] == "mean-std" and s["n_evals"] == 8
    assert [r["scenario"] for r in s["breakdown"]] == ["base", "fast", "s3"]
    with table.open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["scenario"] for r in rows] == ["base", "fast", "s3"]
    # the oracle: the best design evaluated again, scenario by scenario
    design = np.array([[best["design"][n] for n in DESIGN_NAMES]])
    again = [evaluate(design, c).one(0) for c in _configs([{}, {"road.paper.speed": 30.0}, {"vehicle.m": 1800.0}])]
    ys = [r["objective"] for r in again]
    assert best["objective"] == pytest.approx(statistics.fmean(ys) + statistics.pstdev(ys), rel=1e-12)
    for row, r in zip(rows, again, strict=True):
        assert float(row["objective"]) == pytest.approx(r["objective"], rel=1e-12)
        assert float(row["seat_wrms"]) == pytest.approx(r["seat_wrms"], rel=1e-12)
        assert float(row["travel_max"]) == pytest.approx(max(r["travel_max"]), rel=1e-12)
        assert row["violated"].split() == [f"g{i + 1}" for i, g in enumerate(r["g"]) if g > 0]


def test_susp_optimize_robust_with_the_base_as_its_one_scenario_is_the_plain_seeded_ga(tmp_path, capsys):
    out = tmp_path / "summary.json"
    assert main(["optimize", "--objective", "robust", "--scenarios", _write(tmp_path, "- {}\n"), "--budget", "8",
                 "--pop-size", "4", "--seed", "5", "--duration", str(DURATION), "--json", "--out", str(out)]) == 0
    capsys.readouterr()
    s = json.loads(out.read_text())
    plain = run("ga", BatchEvaluator("passive", EpisodeConfig(duration=DURATION), SPACE), SPACE, seed=5, budget=8,
                pop_size=4)
    assert s["best_objective"] == plain.best_objective
    assert [s["best_x"][n] for n in DESIGN_NAMES] == plain.best_x.tolist()
    assert s["history"]["best_objective"] == plain.history_best.tolist()


def test_a_robust_trial_log_resumes_and_refuses_other_scenarios(tmp_path, capsys):
    f = _write(tmp_path, "- vehicle.m: 1800\n")
    log = tmp_path / "t.jsonl"
    args = ["optimize", "--objective", "robust", "--scenarios", f, "--pop-size", "4", "--seed", "1",
            "--duration", str(DURATION), "--json"]
    assert main([*args, "--budget", "8", "--log", str(log)]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main([*args, "--budget", "8", "--resume", str(log), "--out", str(tmp_path / "s.json")]) == 0
    again = json.loads(capsys.readouterr().out)
    assert json.loads((tmp_path / "s.json").read_text())["n_replayed"] == 8  # answered from the log
    assert again["objective"] == first["objective"] and again["design"] == first["design"]
    other = tmp_path / "other.yaml"
    other.write_text("- vehicle.m: 1700\n")
    assert main([*args[:4], str(other), *args[5:], "--budget", "8", "--resume", str(log)]) == 2
    assert "meta" in capsys.readouterr().err


def test_a_failed_episodes_metrics_combine_quietly():
    import warnings

    from susp_ros.optim.robust import combine

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        y = combine(np.array([[np.inf, 1.0], [1.0, 3.0]]), "mean-std", 1.0)
        assert not np.isfinite(y[0]) and y[1] == 2.0 + 1.0  # mean 2, population std 1
        assert combine(np.array([[1.0, 5.0], [4.0, 3.0]]), "worst").tolist() == [4.0, 5.0]
