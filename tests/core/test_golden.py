"""Every number of the evaluator and the frequency domain is what it was before the episode plan.

The fixture ``golden_episodes.json`` was written by ``golden_episodes.py`` on the
code before ``core/plan.py`` existed (the paper's designs, both modes, every law,
every evaluate method, a force limit, a 100 Hz controller, ``ct = 0`` in the
frequency domain); the code of today must give the same numbers to 1e-12
relative (each list against its largest magnitude).
"""
from __future__ import annotations

import json

import pytest
from golden_episodes import FIXTURE, compare, compute


@pytest.fixture(scope="module")
def values():
    return compute()


@pytest.fixture(scope="module")
def golden():
    return json.loads(FIXTURE.read_text())


@pytest.mark.parametrize("part", ["evaluate", "time_histories", "metrics_from_states", "frequency_response",
                                  "spectral_metrics"])
def test_numbers_are_those_recorded_before_the_plan(values, golden, part):
    assert set(values[part]) == set(golden[part])
    bad = []
    for case in golden[part]:
        # issue 19: the semi-active skyhook's default engine is the nonlinear car's compiled stepper (numba
        # loops) instead of the numpy stepper: the same recursion summed in another order, measured up to 1.0e-11
        # relative (the objective, through the jerk's difference quotient); the numpy path ("stepper") stays
        # at 1e-12
        rtol = SEMI_RTOL if part == "evaluate" and case.startswith("semi_skyhook") and case.endswith("/auto") \
            else 1e-12
        bad += compare(golden[part][case], values[part][case], f"{part}/{case}", rtol)
    assert not bad, f"{len(bad)} differences, first: {bad[:5]}"


SEMI_RTOL = 1e-10


def test_the_comparison_sees_a_change(golden):
    """The oracle can fail: one value off by 1e-11 relative is reported."""
    import copy
    changed = copy.deepcopy(golden["evaluate"])
    changed["passive/auto"][0]["seat_wrms"] *= 1 + 1e-11
    assert compare(golden["evaluate"], changed) == [
        f"/passive/auto[0]/seat_wrms: {golden['evaluate']['passive/auto'][0]['seat_wrms']!r} != "
        f"{changed['passive/auto'][0]['seat_wrms']!r}"]
