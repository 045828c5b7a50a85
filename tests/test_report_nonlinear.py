"""The report's section "Where the linear car stops being true": its cells are the batch evaluator's numbers.

A tiny configuration (one ISO 8608 road, 2 s episodes, a GA of two generations of four): cells of
each table are recomputed here with ``evaluate_one`` and formatted here, and every table has the
shape its header says.
"""
from __future__ import annotations

from dataclasses import replace

import pytest

from susp_ros.core.evaluate import EpisodeConfig, evaluate_one
from susp_ros.core.nonlinear import CarOptions, load_curve
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.road import make_road
from susp_ros.report_nonlinear import CAR, damper_curve_path, nonlinear_lines, nonlinear_study

V = Vehicle()
ROAD = make_road({"type": "iso8608", "road_class": "D", "speed": 20.0, "seed": 3}, a=V.a, b=V.b)
NL = CarOptions(**CAR)


@pytest.fixture(scope="module")
def section():
    study = nonlinear_study(classes=("D",), speeds=(20.0,), seed=3, duration=2.0, budget=8, pop_size=4)
    return study, nonlinear_lines(study)


def _tables(lines):
    """Each Markdown table of the section as (header cells, rows of cells)."""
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


def _ev(design, mode, options):
    return evaluate_one(design, EpisodeConfig(mode=mode, road=ROAD, options=options, duration=2.0))


def _pair(a, b, fmt):
    return f"{a:{fmt}} / {b:{fmt}}"


def test_the_tables_have_their_headers_shape(section):
    _, lines = section
    assert lines[0] == "## Where the linear car stops being true"
    tables = _tables(lines)
    assert len(tables) == 4
    # one road: 2 designs; the damper: linear and asymmetric; the actuator: ideal + 3 bandwidths; 2 optima
    for (head, rows), n in zip(tables, (2, 2, 4, 2), strict=True):
        assert len(rows) == n
        assert all(len(r) == len(head) for r in rows), head
    assert [r[1] for r in tables[2][1]] == ["ideal", "20 Hz", "10 Hz", "5 Hz"]


def test_the_linear_against_nonlinear_cells_are_the_evaluators(section):
    _, lines = section
    head, rows = _tables(lines)[0]
    gp, ga = PAPER_DESIGNS["paper-ga-passive"], PAPER_DESIGNS["paper-ga-active"]
    lin, non = _ev(gp, "passive", CarOptions()), _ev(gp, "passive", NL)
    assert non["time_airborne"] != [0.0] * 4, "the road must lift a wheel off, else the check is empty"
    row = dict(zip(head, rows[0], strict=True))
    assert row["design"] == "GA passive" and row["road (class, speed)"] == "D, 20 m/s"
    assert row["seat a_w (m/s^2)"] == _pair(lin["seat_wrms"], non["seat_wrms"], ".3f")
    assert row["max travel (mm)"] == _pair(1000 * max(lin["travel_max"]), 1000 * max(non["travel_max"]), ".1f")
    assert row["max tyre load ratio"] == _pair(max(lin["tyre_load_ratio_max"]), max(non["tyre_load_ratio_max"]),
                                               ".2f")
    assert row["time airborne (s)"] == _pair(max(lin["time_airborne"]), max(non["time_airborne"]), ".3f")
    assert ("lift-off" in row["linear model"]) == any("lift off" in v for v in lin["validity"])
    # the LQR: its nonlinear car has the 10 Hz actuator
    act = _ev(ga, "active", replace(NL, actuator_bandwidth_hz=10.0))
    row = dict(zip(head, rows[1], strict=True))
    assert row["peak force (kN)"].endswith(f" / {max(act['actuator_force_max']) / 1000:.2f}")
    assert row["RMS force (kN)"].endswith(f" / {max(act['actuator_force_rms']) / 1000:.2f}")


def test_the_damper_actuator_and_optimum_cells_are_the_evaluators(section):
    study, lines = section
    _, (_, dmp), (_, act), (ohead, opt) = _tables(lines)
    gp, ga = PAPER_DESIGNS["paper-ga-passive"], PAPER_DESIGNS["paper-ga-active"]
    curve = load_curve(damper_curve_path())
    assert curve(-1.0) == pytest.approx(-0.8) and curve(1.0) == pytest.approx(1.2)  # rebound 1.5 x bump
    asym = _ev(gp, "passive", replace(NL, damper_curve_front=curve, damper_curve_rear=curve))
    assert dmp[1][2:] == [f"{asym['seat_wrms']:.3f}", f"{1000 * max(asym['travel_max']):.1f}",
                          f"{max(asym['tyre_load_ratio_max']):.2f}", f"{max(asym['time_airborne']):.3f}"]
    slow = _ev(ga, "active", replace(NL, actuator_bandwidth_hz=5.0))
    assert act[3][6:] == [f"{max(slow['actuator_force_max']) / 1000:.2f}",
                          f"{max(slow['actuator_force_rms']) / 1000:.2f}"]
    assert act[3][2] != act[0][2]  # the 5 Hz lag changes the ride
    best = study["optim"]["nonlinear"]["design"]
    on_nl, on_lin = _ev(best, "passive", NL), _ev(best, "passive", CarOptions())
    row = dict(zip(ohead, opt[1], strict=True))
    assert row["objective"] == _pair(on_lin["objective"], on_nl["objective"], ".4g")
    assert row["seat a_w (m/s^2)"] == _pair(on_lin["seat_wrms"], on_nl["seat_wrms"], ".3f")
    assert study["optim"]["nonlinear"]["n_evals"] == 8


def test_the_section_renders_as_four_html_tables(section):
    from susp_ros.report import _html

    _, lines = section
    page = _html("\n".join(["# report", "", *lines]))
    assert page.count("<table>") == 4
    assert "<h2>Where the linear car stops being true</h2>" in page
