"""``susp freq``, ``susp eval --method spectral`` and ``susp optimize --objective spectral`` (in process, no ROS)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from susp_ros.cli import main
from susp_ros.core import frequency as fq
from susp_ros.core import spectral_comfort as sc
from susp_ros.core.model import build_model
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.road import ISO8608Road

V = Vehicle()


def test_susp_freq_json_layout_and_values(capsys):
    assert main(["freq", "--design", "paper-ga-passive", "--freqs", "0,1.5,8", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["freq_hz"] == [0.0, 1.5, 8.0]
    assert set(d["frf"]) == set(fq.FRF_OUTPUTS)
    assert all(set(v) == {"FL", "RL", "FR", "RR"} for v in d["frf"].values())
    ref = fq.frequency_response(build_model(V, [PAPER_DESIGNS["paper-ga-passive"]]), [0.0, 1.5, 8.0])
    got = np.array(d["frf"]["seat_acc"]["FR"]["mag"])
    assert np.allclose(got, np.abs(ref.get("seat_acc", "FR")), rtol=1e-12)
    assert np.allclose(d["frf"]["tyre_load_RL"]["RL"]["phase_deg"], ref.phase_deg[0, -3, 1], rtol=1e-12)
    # static: in-phase road on all four wheels, the body follows (travel 0)
    assert sum(d["frf"]["travel_FL"][c]["mag"][0] * np.cos(np.radians(d["frf"]["travel_FL"][c]["phase_deg"][0]))
               for c in ("FL", "RL", "FR", "RR")) == pytest.approx(0.0, abs=1e-9)


def test_susp_freq_active_table(capsys):
    assert main(["freq", "--design", "paper-ga-active", "--points", "5", "--outputs", "seat_acc,force_FL"]) == 0
    out = capsys.readouterr().out
    assert "(active)" in out and "force_FL" in out and out.count("\n") > 12


def test_susp_eval_spectral_equals_core(capsys):
    assert main(["eval", "--method", "spectral", "--road-class", "D", "--speed", "25", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    m = sc.spectral_metrics(build_model(V, [PAPER_DESIGNS["paper-ga-passive"]]),
                            ISO8608Road("D", 25.0, a=V.a, b=V.b)).one(0)
    assert r["seat_wrms"] == pytest.approx(m["seat_wrms"], rel=1e-12)
    assert r["travel_rms"] == pytest.approx(m["travel_rms"], rel=1e-12)
    assert r["road"]["road_class"] == "D" and r["road"]["speed"] == 25.0 and r["method"] == "spectral"
    assert r["g"][10] is None and len(r["g"]) == 17


def test_susp_eval_spectral_road_from_params_file(tmp_path, capsys):
    f = tmp_path / "road.yaml"
    f.write_text("/**:\n  ros__parameters:\n    road:\n      type: iso8608\n      iso8608:\n"
                 "        road_class: B\n        speed: 30.0\n        n_max: 2.0\n")
    assert main(["eval", "--method", "spectral", "--params-file", str(f), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert (r["road"]["road_class"], r["road"]["speed"], r["road"]["n_max"]) == ("B", 30.0, 2.0)
    assert main(["eval", "--method", "spectral", "--params-file", str(f), "--speed", "10", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["road"]["speed"] == 10.0
    f.write_text("/**:\n  ros__parameters:\n    road:\n      type: paper\n")
    assert main(["eval", "--method", "spectral", "--params-file", str(f)]) == 2
    assert "ISO 8608" in capsys.readouterr().err


def test_susp_optimize_spectral_improves_on_the_paper_design(tmp_path, capsys):
    log = tmp_path / "t.jsonl"
    assert main(["optimize", "--objective", "spectral", "--method", "ga", "--budget", "400", "--seed", "3",
                 "--road-class", "C", "--speed", "20", "--log", str(log), "--json"]) == 0
    best = json.loads(capsys.readouterr().out)
    paper = sc.spectral_metrics(build_model(V, [PAPER_DESIGNS["paper-ga-passive"]]),
                                ISO8608Road("C", 20.0, a=V.a, b=V.b)).one(0)
    assert best["method"] == "spectral" and best["optimization"]["n_evals"] == 400
    assert best["seat_wrms"] < paper["seat_wrms"]
    again = sc.spectral_metrics(build_model(V, [list(best["design"].values())]),
                                ISO8608Road("C", 20.0, a=V.a, b=V.b)).one(0)
    assert again["objective"] == pytest.approx(best["objective"], rel=1e-12)
    assert log.exists()
    assert main(["optimize", "--objective", "spectral", "--method", "nsga2"]) == 2
