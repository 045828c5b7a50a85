"""The report's section "Which parameter matters": it runs, its tables have their headers' shape, and its
nominal and Monte Carlo cells are the evaluators' numbers recomputed here, draw by draw.

A tiny configuration: 2 s episodes on the paper's road, Sobol with N = 4 (time) and 8 (spectral) base
samples, 6 Monte Carlo draws per road.
"""
from __future__ import annotations

import statistics

import numpy as np
import pytest

from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.plan import EpisodePlan
from susp_ros.core.road import ISO8608Road, PaperDoubleDepression
from susp_ros.core.spectral_comfort import PEAK_FACTOR, spectral_metrics
from susp_ros.report_studies import OUTPUTS, PAYLOAD, ROADS, SPEED, studies_lines, studies_study
from susp_ros.studies.space import payload_vehicle

ROADS_2S = {"paper's road": ("time", {**ROADS["paper's road"][1], "duration": 2.0}),
            "ISO 8608 class C, 20 m/s": ROADS["ISO 8608 class C, 20 m/s"]}
GP = PAPER_DESIGNS["paper-ga-passive"]
N_MC = 6


@pytest.fixture(scope="module")
def section():
    study = studies_study(sobol_time=4, sobol_spectral=8, mc_samples=N_MC, seed=2, roads=ROADS_2S)
    return study, studies_lines(study)


def _tables(lines):
    out, cur = [], None
    for line in lines + [""]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            if cur is None:
                cur = (cells, [])
            elif set(cells) != {"---"}:
                cur[1].append(cells)
        elif cur is not None:
            out.append(cur)
            cur = None
    return out


def test_the_tables_have_their_headers_shape(section):
    study, lines = section
    assert lines[0] == "## Which parameter matters"
    (shead, srows), (rhead, rrows), (vhead, vrows) = _tables(lines)
    assert len(shead) == 1 + 2 * 3 and [r[0] for r in srows] == ["kp", "cp", "kf", "cf", "kr", "cr"]
    assert len(rrows) == 2 * 3 and len(rhead) == 9
    assert len(vhead) == 3 and vrows and all(r[0].startswith("g") for r in vrows)
    for head, rows in ((shead, srows), (rhead, rrows), (vhead, vrows)):
        assert all(len(r) == len(head) for r in rows), head
    for label in ROADS_2S:
        r = study["roads"][label]
        assert r["sobol_runs"] == (4 if r["method"] == "time" else 8) * 8
        for k in OUTPUTS:
            assert len(r["sobol"][k]["ST"]) == 6 and all(np.isfinite(r["sobol"][k]["ST"]))
        assert r["mc"]["samples"] == N_MC and r["mc"]["failed"] == 0


def _draws(seed):
    """The Monte Carlo draws: payload mass, position, speed (uniform over their ranges), the section's seed."""
    U = np.random.default_rng(seed).random((N_MC, 3))
    lo = np.array([PAYLOAD["payload.mass"][0], PAYLOAD["payload.x"][0], SPEED[0]])
    hi = np.array([PAYLOAD["payload.mass"][1], PAYLOAD["payload.x"][1], SPEED[1]])
    return lo + U * (hi - lo)


def test_the_nominal_and_monte_carlo_cells_are_the_evaluators(section):
    _, lines = section
    _, rows = _tables(lines)[1]
    cell = {(r[0], r[1]): r for r in rows}
    v = Vehicle()
    # the paper's road: every draw evaluated again, one episode each
    runs = []
    for m, x, s in _draws(2):
        veh = payload_vehicle(v, m, x)
        road = PaperDoubleDepression(speed=s, a=veh.a, b=veh.b)
        runs.append(evaluate_one(GP, EpisodeConfig(vehicle=veh, road=road, duration=2.0)))
    nominal = evaluate_one(GP, EpisodeConfig(duration=2.0))
    row = cell[("paper's road", "seat a_w")]
    assert row[2] == f"{nominal['seat_wrms']:.3f}"
    assert row[3] == f"{statistics.fmean(r['seat_wrms'] for r in runs):.3f}"
    assert row[4] == f"{statistics.stdev(r['seat_wrms'] for r in runs):.3f}"  # the sample std of the draws
    assert row[8] == f"{max(r['seat_wrms'] for r in runs):.3f}"
    assert cell[("paper's road", "travel")][8] == f"{max(max(r['travel_max']) for r in runs):.3f}"
    # ISO 8608 class C: the spectral 3 sigma tyre load ratio of each draw
    loads = []
    for m, x, s in _draws(2):
        veh = payload_vehicle(v, m, x)
        plan = EpisodePlan.build(veh, [GP], mode="passive", law="lqr")
        r = spectral_metrics(plan, ISO8608Road("C", s, a=veh.a, b=veh.b)).one(0)
        loads.append(PEAK_FACTOR * max(r["tyre_load_ratio_rms"]))
    assert cell[("ISO 8608 class C, 20 m/s", "tyre load")][3] == f"{statistics.fmean(loads):.3f}"


def test_the_section_renders_as_three_html_tables(section):
    from susp_ros.report import _html

    _, lines = section
    page = _html("\n".join(["# report", "", *lines]))
    assert page.count("<table>") == 3
    assert "<h2>Which parameter matters</h2>" in page
