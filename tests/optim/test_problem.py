"""SearchSpace validation and the in-process batch EvaluateFn."""
from __future__ import annotations

import math

import numpy as np
import pytest

from susp_ros.core.evaluate import EpisodeConfig
from susp_ros.core.lqr import WEIGHT_GROUPS, log_weights
from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES
from susp_ros.errors import DesignError, ParameterError
from susp_ros.optim import LQR_GROUPS, SearchSpace, batch_evaluate_fn


def test_default_space_is_table2() -> None:
    sp = SearchSpace.default()
    assert sp.names == DESIGN_NAMES
    assert sp.n_var == 6 and not sp.with_lqr
    for j, n in enumerate(DESIGN_NAMES):
        assert (sp.lower[j], sp.upper[j]) == DESIGN_BOUNDS[n]
    assert SearchSpace.from_dict(sp.to_dict()) == sp


@pytest.mark.parametrize("j, lo, hi, msg", [
    (0, 120000.0, 90000.0, "inverted"),
    (1, 500.0, 500.0, "inverted"),
    (2, math.nan, 100000.0, "finite"),
    (3, 875.0, math.inf, "finite"),
    (4, -1.0, 70000.0, "positive"),
    (5, 0.0, 3000.0, "positive"),
])
def test_bad_design_bounds_raise(j: int, lo: float, hi: float, msg: str) -> None:
    sp = SearchSpace.default()
    lower, upper = sp.lower.copy(), sp.upper.copy()
    lower[j], upper[j] = lo, hi
    with pytest.raises(DesignError, match=msg) as ei:
        SearchSpace(sp.names, lower, upper)
    assert DESIGN_NAMES[j] in str(ei.value)


def test_bad_names_and_lqr_bounds_raise() -> None:
    sp = SearchSpace.default()
    with pytest.raises(DesignError, match="six design variables"):
        SearchSpace(("cp", "kp", "kf", "cf", "kr", "cr"), sp.lower, sp.upper)
    with pytest.raises(DesignError, match="entries"):
        SearchSpace(sp.names, sp.lower[:5], sp.upper)
    with pytest.raises(ParameterError, match="unknown search variable"):
        SearchSpace(sp.names + ("lqr.nope",), np.r_[sp.lower, 6.0], np.r_[sp.upper, 13.0])
    with pytest.raises(ParameterError, match="repeat"):
        SearchSpace(sp.names + ("lqr.roll", "lqr.roll"), np.r_[sp.lower, 6, 6], np.r_[sp.upper, 13, 13])
    with pytest.raises(ParameterError, match=r"lqr.roll.*inverted"):
        SearchSpace.default(with_lqr=True, lqr_bounds={g: ((13.0, 6.0) if g == "roll" else (6.0, 13.0))
                                                       for g in LQR_GROUPS})
    with pytest.raises(ParameterError, match="log10 weight range"):
        SearchSpace.default(with_lqr=True, lqr_bounds=(6.0, 20.0))
    with pytest.raises(DesignError, match="unknown design variable"):
        SearchSpace.default(design_bounds={"kz": (1.0, 2.0)})
    with pytest.raises(DesignError, match="kp"):
        SearchSpace.default(design_bounds={"kp": (2.0, 1.0)})


def test_lqr_space_and_split() -> None:
    sp = SearchSpace.default(with_lqr=True)
    assert sp.n_var == 6 + 7 and sp.with_lqr and sp.lqr_groups == LQR_GROUPS
    assert np.all(sp.lower[6:] == 6.0) and np.all(sp.upper[6:] == 13.0)
    x = np.r_[sp.lower[:6], np.arange(7) + 6.5]
    d, w = sp.split(x)
    assert d.shape == (6,) and w.shape == (16,)
    assert np.array_equal(d, sp.lower[:6])
    base = log_weights()
    for k, g in enumerate(LQR_GROUPS):
        assert np.all(w[list(WEIGHT_GROUPS[g])] == 6.5 + k)
    for g in set(WEIGHT_GROUPS) - set(LQR_GROUPS):
        assert np.all(w[list(WEIGHT_GROUPS[g])] == base[list(WEIGHT_GROUPS[g])])


def test_check_rejects_out_of_bounds() -> None:
    sp = SearchSpace.default()
    x = sp.lower.copy()
    x[3] = sp.upper[3] * 2
    with pytest.raises(DesignError, match="cf"):
        sp.check(x)


def test_batch_evaluate_fn_matches_core(space: SearchSpace) -> None:
    from susp_ros.core.evaluate import evaluate

    cfg = EpisodeConfig(mode="passive", duration=3.0)
    fn = batch_evaluate_fn("passive", cfg, space)
    X = space.from_unit(np.array([[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], [0.9, 0.8, 0.7, 0.6, 0.5, 0.4]]))
    res = fn(X)
    ref = evaluate(X, cfg).to_dicts()
    assert res == ref
    for r in res:
        for k in ("objective", "feasible", "g", "seat_wrms", "tyre_defl_max", "travel_max", "design"):
            assert k in r
        assert len(r["g"]) == 17 and len(r["travel_max"]) == 4
    assert fn.meta["mode"] == "passive" and fn.meta["duration"] == 3.0


def test_batch_evaluate_fn_lqr() -> None:
    sp = SearchSpace.default(with_lqr=True)
    with pytest.raises(ParameterError, match="active"):
        batch_evaluate_fn("passive", space=sp)
    with pytest.raises(ParameterError, match="mode"):
        batch_evaluate_fn("semi-active")
    fn = batch_evaluate_fn("active", EpisodeConfig(duration=3.0), sp)
    U = np.array([[0.5] * 13, [0.5] * 6 + [0.2] * 7])
    res = fn(sp.from_unit(U))
    assert len(res) == 2 and res[0]["mode"] == "active"
    assert set(res[0]["lqr_log_weights"]) == set(LQR_GROUPS)
    assert res[0]["seat_wrms"] != res[1]["seat_wrms"]   # the weights matter
