"""Every path to the ISO 2631-1 metrics gives the same numbers, the zero signal included.

Paths: the record functions (``assessment``, ``weighted_rms``, ``mtvv``, ``vdv``,
``crest_factor``, ``running_rms``), the streaming ``RunningAssessment`` (raw signal,
any block size), the episode accumulator of the batch evaluator and the
``iso_metrics`` node (``EpisodeAccumulator``, seat and body rows), and the hand-over
of totals computed elsewhere (``EpisodeAccumulator.set_totals``, as the fused kernel
does).  The oracle is the definitions of ISO 2631-1:1997 clause 6 written out here
with numpy (window sums by ``np.convolve``), on signals weighted by
``scipy.signal.sosfilt``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import sosfilt

from susp_ros.core import iso2631 as iso
from susp_ros.core.metrics import NEEDED_OUTPUTS, EpisodeAccumulator
from susp_ros.core.model import build_model
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.errors import ParameterError

FS = 500.0
N = 2600  # 5.2 s: longer than the 1 s window, not a multiple of it


def _signals() -> dict[str, np.ndarray]:
    """Raw (unweighted) seat and body accelerations, shape (2, N)."""
    rng = np.random.default_rng(5)
    t = np.arange(N) / FS
    shock = rng.standard_normal((2, N)) * 0.2
    shock[0, 1700] += 30.0  # crest factor > 9 on the seat
    return {
        "zero": np.zeros((2, N)),
        "sine": np.stack([np.sin(2 * np.pi * 4.0 * t), 0.3 * np.sin(2 * np.pi * 1.5 * t)]),
        "noise+shock": shock,
        "late start": np.concatenate([np.zeros((2, N - 40)), np.ones((2, 40))], axis=1),
    }


SIGNALS = _signals()


def _oracle(aw: np.ndarray, fs: float, tau: float = 1.0) -> dict[str, np.ndarray]:
    """ISO 2631-1:1997 clause 6 from the definitions, per row of ``aw``."""
    m = int(round(tau * fs))
    sq = aw * aw
    win = np.array([np.convolve(r, np.ones(m))[: aw.shape[-1]] for r in sq])  # zeros before t = 0
    a_w = np.sqrt(sq.mean(axis=-1))
    peak = np.abs(aw).max(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        crest = np.where(a_w > 0, peak / a_w, np.nan)  # peak / RMS, undefined (NaN) for a zero signal
    return {"a_w": a_w, "mtvv": np.sqrt(win.max(axis=-1) / m), "vdv": (np.sum(sq * sq, axis=-1) / fs) ** 0.25,
            "crest_factor": crest, "running": np.sqrt(np.maximum(win, 0.0) / m), "peak": peak}


def _close(a: object, b: object, what: str) -> None:
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=1e-9,
                               atol=1e-14, equal_nan=True, err_msg=what)


def _blocks(rng: np.random.Generator, n: int) -> list[slice]:
    out, i = [], 0
    while i < n:
        k = int(rng.choice([1, 3, 64, 499, 500, 501, 1200]))
        out.append(slice(i, min(n, i + k)))
        i += k
    return out


@pytest.mark.parametrize("name", sorted(SIGNALS))
def test_record_functions_and_streaming_agree_with_the_definitions(name: str) -> None:
    x = SIGNALS[name]
    aw = sosfilt(iso.weighting_sos("Wk", FS), x, axis=-1)
    ref = _oracle(aw, FS)
    # the record functions
    got = iso.assessment(aw, FS)
    for key in ("a_w", "mtvv", "vdv", "crest_factor", "peak"):
        _close(got[key], ref[key], f"assessment {key}")
    _close(iso.weighted_rms(aw, FS), ref["a_w"], "weighted_rms")
    _close(iso.mtvv(aw, FS), ref["mtvv"], "mtvv")
    _close(iso.vdv(aw, FS), ref["vdv"], "vdv")
    _close(iso.crest_factor(aw), ref["crest_factor"], "crest_factor")
    _close(iso.running_rms(aw, FS), ref["running"], "running_rms")
    # streaming, raw signal in uneven blocks
    ra = iso.RunningAssessment("Wk", FS, shape=(2,))
    for sl in _blocks(np.random.default_rng(1), N):
        ra.update(x[:, sl])
    stream = ra.result()
    assert set(stream) == set(got)
    for key in got:
        _close(stream[key], got[key], f"RunningAssessment {key}")
    # the episode accumulator (batch evaluator and iso_metrics node): seat and body rows
    y = np.zeros((1, len(NEEDED_OUTPUTS), N))
    acc = EpisodeAccumulator(1, FS)
    y[0, acc.acc_rows] = x
    for sl in _blocks(np.random.default_rng(2), N):
        acc.update(y[:, :, sl])
    model = build_model(Vehicle(), [PAPER_DESIGNS["paper-ga-passive"]])
    res = acc.result(model)
    for col, sig in enumerate(("seat", "body")):
        _close(res[f"{sig}_wrms"][0], ref["a_w"][col], f"{sig}_wrms")
        _close(res[f"{sig}_mtvv"][0], ref["mtvv"][col], f"{sig}_mtvv")
        _close(res[f"{sig}_vdv"][0], ref["vdv"][col], f"{sig}_vdv")
    _close(res["seat_crest_factor"][0], ref["crest_factor"][0], "seat_crest_factor")
    running = acc.running()
    _close(running["seat_running_rms"][0], ref["running"][0, -1], "running seat RMS now")
    _close(running["seat_wrms"][0], ref["a_w"][0], "running seat_wrms")
    # totals computed elsewhere (the fused kernel's hand-over): same result
    s = ra.sums
    stats = np.concatenate([s.sum2, s.sum4, s.peak, s.max_window])[None]
    other = EpisodeAccumulator(1, FS)
    other.set_totals(acc._max, stats, np.ones(1, dtype=bool), samples=N)
    res2 = other.result(model)
    for key in ("seat_wrms", "body_wrms", "seat_mtvv", "body_mtvv", "seat_vdv", "body_vdv", "seat_crest_factor"):
        _close(res2[key], res[key], f"set_totals {key}")


def test_zero_signal_is_nan_crest_factor_on_every_path() -> None:
    """Crest factor = peak / a_w is undefined for a_w = 0: NaN everywhere, the rules not triggered."""
    z = np.zeros(1000)
    r = iso.assessment(z, FS)
    assert (r["a_w"], r["mtvv"], r["vdv"], r["peak"]) == (0.0, 0.0, 0.0, 0.0)
    assert math.isnan(r["crest_factor"]) and math.isnan(r["mtvv_ratio"]) and math.isnan(r["vdv_ratio"])
    assert r["basic_method_sufficient"] is True
    assert math.isnan(float(iso.crest_factor(z)))
    acc = EpisodeAccumulator(2, FS)
    acc.update(np.zeros((2, len(NEEDED_OUTPUTS), 700)))
    res = acc.result(build_model(Vehicle(), [PAPER_DESIGNS["paper-ga-passive"]] * 2))
    assert np.isnan(res["seat_crest_factor"]).all()
    assert (res["seat_wrms"] == 0).all() and (res["seat_mtvv"] == 0).all()


def test_merge_of_two_accumulators_equals_one() -> None:
    """``take`` (the batch evaluator's merge of redone designs) copies every ISO 2631-1 sum."""
    x = SIGNALS["noise+shock"]
    y = np.zeros((3, len(NEEDED_OUTPUTS), N))
    full = EpisodeAccumulator(3, FS)
    y[:, full.acc_rows] = np.stack([x, 2 * x, 0 * x])
    full.update(y)
    part = EpisodeAccumulator(1, FS)
    part.update(y[1:2])
    merged = EpisodeAccumulator(3, FS)
    merged.update(np.zeros_like(y))
    merged.take(part, np.array([1]))
    model = build_model(Vehicle(), [PAPER_DESIGNS["paper-ga-passive"]] * 3)
    a, b = full.result(model), merged.result(model)
    for key in ("seat_wrms", "body_wrms", "seat_mtvv", "body_mtvv", "seat_vdv", "seat_crest_factor"):
        _close(b[key][1], a[key][1], key)
    assert np.isnan(b["seat_crest_factor"][[0, 2]]).all()


def test_running_sums_do_not_keep_the_past() -> None:
    """The running window sums come from cumulative sums over at most one window, re-based: two
    windows after a large transient a small signal's running r.m.s. is exact (a cumulative sum
    carried over the record holds ~1e9 m^2/s^4 and misses the 1e-3 m/s^2 signal by 2 %)."""
    fs, small = 1000.0, 1e-3
    x = np.concatenate([np.full(1000, 1000.0), np.full(20_000, small)])
    rr = iso.running_rms(x, fs)
    np.testing.assert_allclose(rr[3000:], small, rtol=1e-9)
    sums = iso.MetricSums(fs, 1.0)
    for k in range(0, x.size, 777):
        sums.add(x[k:k + 777])
    assert float(np.sqrt(sums.current_window() / sums.window)) == pytest.approx(small, rel=1e-9)
    assert float(sums.mtvv) == pytest.approx(1000.0, rel=1e-12)


def test_metric_sums_refuses_bad_arguments_in_the_rules_words() -> None:
    with pytest.raises(ParameterError, match=r"fs = 0\.0 must be > 0 Hz"):
        iso.MetricSums(0.0)
    with pytest.raises(ParameterError, match=r"tau = -1\.0 must be > 0 s"):
        iso.MetricSums(100.0, tau=-1.0)
    with pytest.raises(ParameterError, match="shorter than one sample"):
        iso.window_length(100.0, 0.001)
    with pytest.raises(ParameterError, match="no samples"):
        iso.MetricSums(100.0).result()


def test_package_serves_every_name_of_its_modules() -> None:
    """``susp_ros.core.iso2631`` re-exports both modules, so imports of the one-module days work."""
    from susp_ros.core.iso2631 import evaluation, weighting

    assert sorted(iso.__all__) == sorted(weighting.__all__ + evaluation.__all__)
    for name in iso.__all__:
        assert getattr(iso, name) is getattr(weighting if name in weighting.__all__ else evaluation, name)
