"""No metric is ``-0.0``: a passive episode's actuator forces printed ``max actuator force ... -0 -0 -0 -0 N``.

The peak |y| was max(max y, -min y): for an all-zero row -min y is -0.0 and numpy's maximum of two equal
zeros is its second argument.  Oracle: ``np.abs`` of the same samples (|x| has no sign) and IEEE's sign bit.
"""
from __future__ import annotations

import numpy as np
import pytest

from susp_ros.core.evaluate import EpisodeConfig, evaluate
from susp_ros.core.metrics import NEEDED_OUTPUTS, EpisodeAccumulator
from susp_ros.core.params import PAPER_DESIGNS


@pytest.mark.parametrize("zero", [0.0, -0.0])
def test_peak_of_zero_rows_is_plus_zero(zero):
    rng = np.random.default_rng(3)
    acc = EpisodeAccumulator(2, 1000.0)
    rows = acc.force_rows  # the forces of a passive episode: zero throughout
    y = rng.normal(size=(2, len(NEEDED_OUTPUTS), 50))
    y[:, rows, :] = zero
    acc.update(y)
    acc.update(y)
    np.testing.assert_array_equal(acc._max[:, rows], np.abs(y).max(axis=2)[:, rows])
    assert not np.signbit(acc._max).any()


@pytest.mark.parametrize("method", ["modal", "stepper"])
def test_passive_episode_has_no_negative_zero(method):
    designs = np.vstack([PAPER_DESIGNS["paper-ga-passive"].as_array()] * 2)
    r = evaluate(designs, EpisodeConfig(mode="passive", duration=1.0), method=method)
    for k in ("actuator_force_max", "actuator_force_rms", "actuator_power_mean", "actuator_power_max"):
        v = np.asarray(r.metrics[k], dtype=float)
        assert (v == 0.0).all() and not np.signbit(v).any(), (k, v)
