"""Shared checks of the node tests: a live episode against the batch evaluator, two optimiser back-ends."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

#: scalar and per-corner metrics compared between a live episode and the batch evaluator
KEYS = ("seat_wrms", "body_wrms", "seat_acc_max", "seat_jerk_max", "body_jerk_max", "pitch_max_rad", "roll_max_rad",
        "seat_vdv", "seat_mtvv", "objective")
CORNERS = ("travel_max", "tyre_defl_max", "wheel_disp_max", "actuator_force_max", "actuator_force_rms",
           "actuator_power_mean", "actuator_power_max")


def compare_live_batch(live: dict, batch: dict, rtol: float = 1e-9) -> None:
    """The live episode's result equals the batch evaluator's (``rtol``; 1e-12 absolute for zeros)."""
    assert live["error"] is None, live["error"]
    for k in KEYS:
        assert live[k] == pytest.approx(batch[k], rel=rtol, abs=1e-12), k
    for k in CORNERS:
        np.testing.assert_allclose(live[k], batch[k], rtol=rtol, atol=1e-12, err_msg=k)


def compare_episode_keys(live: dict, batch: dict, rtol: float = 1e-9) -> None:
    """The per-wheel contact, the travel beyond the stops and the validity lines (EpisodeResult's) equal the batch
    evaluator's: numbers to ``rtol`` (None, a lift-off that never happened, on both sides), the lines exactly."""
    from susp_ros.core.evaluate import EPISODE_KEYS

    for k in EPISODE_KEYS:
        if k == "validity":
            assert live[k] == batch[k], (live[k], batch[k])
            continue
        assert [v is None for v in live[k]] == [v is None for v in batch[k]], (k, live[k], batch[k])
        got = [0.0 if v is None else v for v in live[k]]
        want = [0.0 if v is None else v for v in batch[k]]
        np.testing.assert_allclose(got, want, rtol=rtol, atol=1e-12, err_msg=k)


def batch_and_graph_trials(optimize: Any, tmp_path: Path, **kw: Any) -> tuple[Any, Any, list, list]:
    """The same GA run (3 generations, 8 evaluations, active) through both back-ends: results and trial logs."""
    from susp_ros.optim import read_trial_log

    a = optimize("ga", "active", 3, 8, backend="batch", log=str(tmp_path / "a.jsonl"), **kw)
    b = optimize("ga", "active", 3, 8, backend="graph", log=str(tmp_path / "b.jsonl"), **kw)
    _, ta, _ = read_trial_log(tmp_path / "a.jsonl")
    _, tb, _ = read_trial_log(tmp_path / "b.jsonl")
    assert len(ta) == len(tb) == 8
    return a, b, ta, tb
