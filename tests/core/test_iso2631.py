"""Tests of susp_ros.core.iso2631 against oracles from the standards and analytic results.

Oracles
-------
* ISO 2631-1:1997 Table 3 (principal weightings Wk, Wd) and Table 4
  (additional weighting Wc): weighting factors x 1000 at the *nominal*
  one-third-octave frequencies, as printed (3 significant figures).  Values
  taken from public transcriptions of the tables found by full-text search
  (a Python ride-comfort script listing Wk and Wd 0.1-400 Hz, and a C#
  ride-comfort class listing Wk, Wd, Wc 0.5-80 Hz; the two agree on every
  common band).  Checked here against the ISO 2631-1 formula at the nominal
  frequencies: every value agrees within one unit of its last printed digit
  (largest deviation 0.7 unit: Wk at 16 Hz, 768 vs 768.70), except the known
  misprint Wd(10 Hz) = 212 where the formula (and ISO 8041) give 201.7.
  The tables are *not* consistent with the formula at the exact band centres
  10^(n/10) Hz (up to 2 % off), nor with a table shifted by one band; both
  are checked below so that the oracle is known to discriminate.
* ISO 8041 weighting factors at the reference frequency 100 rad/s
  (15.915 Hz), 4 significant figures: Wc 0.5145, Wd 0.1261, We 0.06287, as
  listed on https://zetlab.com/en/shop/virtual-devices/frequency-weighting-functions
  (which quotes the ISO 8041 reference values); checked against the formula
  (0.51445, 0.12608, 0.062871).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from susp_ros.core import iso2631 as iso
from susp_ros.errors import ParameterError

# ---------------------------------------------------------------------------
# tabulated weighting factors (x 1000), ISO 2631-1:1997 Tables 3 and 4
# ---------------------------------------------------------------------------
NOMINAL_HZ = (
    0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15,
    4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0, 100.0,
    125.0, 160.0, 200.0, 250.0, 315.0, 400.0,
)
BAND_NUMBER = tuple(range(-10, 27))  # exact centre 10**(n/10) Hz of each nominal band

# Strings keep the printed resolution (e.g. "7.90" -> unit 0.01).
TABLE3_WK = (
    "31.2", "48.6", "79.0", "121", "182", "263", "352", "418", "459", "477", "482", "484",
    "494", "531", "631", "804", "967", "1039", "1054", "1036", "988", "902", "768", "636",
    "513", "405", "314", "246", "186", "132", "88.7", "54.0", "28.5", "15.2", "7.90", "3.98",
    "1.95",
)
TABLE3_WD = (
    "62.4", "97.3", "158", "243", "365", "530", "713", "853", "944", "992", "1011", "1008",
    "968", "890", "776", "642", "512", "409", "323", "253", "212", "161", "125", "100",
    "80.0", "63.2", "49.4", "38.8", "29.5", "21.1", "14.1", "8.63", "4.55", "2.43", "1.26",
    "0.64", "0.31",
)
# Table 4, Wc, 0.5 Hz .. 80 Hz (indices 7..29 of NOMINAL_HZ).
TABLE4_WC_05_80 = (
    "843", "929", "972", "991", "1000", "1007", "1012", "1017", "1022", "1024", "1013", "974",
    "891", "776", "647", "512", "409", "325", "256", "199", "156", "118", "84.4",
)
WD_10HZ_MISPRINT = 20  # index of 10 Hz: Table 3 prints 212, formula/ISO 8041 give 201.7

# ISO 8041 weighting factor at the reference frequency 100 rad/s.
ISO8041_REFERENCE = {"Wc": 0.5145, "Wd": 0.1261, "We": 0.06287}


def _table(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(nominal f, exact centre f, value, printed unit), all factors x 1000."""
    if name == "Wk":
        idx, txt = list(range(37)), TABLE3_WK
    elif name == "Wd":
        idx, txt = [i for i in range(37) if i != WD_10HZ_MISPRINT], [
            v for i, v in enumerate(TABLE3_WD) if i != WD_10HZ_MISPRINT
        ]
    elif name == "Wc":
        idx, txt = list(range(7, 30)), TABLE4_WC_05_80
    else:
        raise KeyError(name)
    nominal = np.array([NOMINAL_HZ[i] for i in idx])
    exact = np.array([10.0 ** (BAND_NUMBER[i] / 10.0) for i in idx])
    value = np.array([float(t) for t in txt])
    unit = np.array([10.0 ** -len(t.split(".")[1]) if "." in t else 1.0 for t in txt])
    return nominal, exact, value, unit


def _formula_x1000(name: str, f: np.ndarray) -> np.ndarray:
    return 1000.0 * np.abs(iso.analog_response(name, f))


# ---------------------------------------------------------------------------
# analog weighting vs tables
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["Wk", "Wd", "Wc"])
def test_analog_matches_iso2631_table_at_nominal_frequencies(name: str) -> None:
    # like with like: the tables are computed at nominal frequencies; tolerance
    # one unit of the last printed digit (rounding 0.5 unit + 0.5 unit slack).
    nominal, _, value, unit = _table(name)
    dev = np.abs(_formula_x1000(name, nominal) - value) / unit
    assert dev.max() <= 1.0, dict(zip(nominal[dev > 1.0], dev[dev > 1.0], strict=True))


def test_wd_10hz_table_misprint_not_reproduced() -> None:
    assert TABLE3_WD[WD_10HZ_MISPRINT] == "212" and NOMINAL_HZ[WD_10HZ_MISPRINT] == 10.0
    wd10 = abs(iso.analog_response("Wd", 10.0))
    assert wd10 == pytest.approx(0.2017, abs=0.5e-4)
    assert abs(wd10 - 0.212) > 0.01


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wc"])
def test_table_oracle_discriminates_exact_centres_and_band_shift(name: str) -> None:
    nominal, exact, value, unit = _table(name)
    # at exact centres 10^(n/10) the formula differs from the table by up to ~2 %
    dev_exact = np.abs(_formula_x1000(name, exact) - value) / unit
    assert dev_exact.max() > 3.0
    # a table shifted by one band (a pitfall seen in public code) is rejected
    shifted = _formula_x1000(name, nominal[1:])
    assert (np.abs(shifted - value[:-1]) / unit[:-1]).max() > 10.0


@pytest.mark.parametrize("name", sorted(ISO8041_REFERENCE))
def test_analog_matches_iso8041_reference_frequency_value(name: str) -> None:
    ref = ISO8041_REFERENCE[name]
    unit = 10.0 ** (math.floor(math.log10(ref)) - 3)  # 4 significant figures
    value = abs(iso.analog_response(name, 100.0 / (2.0 * math.pi)))
    assert abs(value - ref) <= unit


def test_analog_response_stage_structure() -> None:
    f = np.array([0.0, 1.0, 10.0])
    h = iso.analog_response("Wk", f)
    assert h.dtype == np.complex128 and h.shape == (3,)
    assert h[0] == 0.0  # band-limiting high-pass blocks DC
    # Wd, We, Wc differ only in the a-v transition: at f3 = f4 with Q4 = 0.63 the
    # stage is (1 + j) / (j / 0.63) -> |.| = 0.63 sqrt(2); band limits ~1 there
    for name, f3 in (("Wd", 2.0), ("We", 1.0), ("Wc", 8.0)):
        hl = iso.analog_response(name, f3)
        s = 2j * np.pi * f3
        w1, w2 = 2 * np.pi * 0.4, 2 * np.pi * 100.0
        q = 1 / math.sqrt(2)
        band = 1 / (1 + w1 / (q * s) + (w1 / s) ** 2) / (1 + s / (q * w2) + (s / w2) ** 2)
        assert abs(hl / band) == pytest.approx(0.63 * math.sqrt(2), rel=1e-12)
    # vectorised over any shape
    assert iso.analog_response("We", np.ones((2, 3))).shape == (2, 3)


# ---------------------------------------------------------------------------
# digital realisation
# ---------------------------------------------------------------------------
F_BAND = np.geomspace(0.1, 80.0, 3000)


def _gain_error(name: str, fs: float, f: np.ndarray = F_BAND) -> float:
    return float(
        np.max(np.abs(np.abs(iso.digital_response(name, fs, f)) / np.abs(iso.analog_response(name, f)) - 1))
    )


@pytest.mark.parametrize("fs,bound", [(500.0, 0.004), (1000.0, 0.0005), (2000.0, 0.00005)])
@pytest.mark.parametrize("name", ["Wk", "Wd", "We", "Wc"])
def test_digital_gain_within_1_percent_of_analog(name: str, fs: float, bound: float) -> None:
    err = _gain_error(name, fs)
    assert err < 0.01
    assert err < bound  # measured: 0.30 %, 0.036 %, 0.0022 % (worst weighting)


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wc"])
def test_digital_vs_table_at_fs_1000(name: str) -> None:
    nominal, _, value, unit = _table(name)
    inband = nominal <= 80.0
    dig = 1000.0 * np.abs(iso.digital_response(name, 1000.0, nominal[inband]))
    assert np.max(np.abs(dig - value[inband]) / value[inband]) < 0.01


def test_sos_shape_stability_and_cache_copy() -> None:
    sos = iso.weighting_sos("Wk", 1000.0)
    assert sos.shape == (4, 6) and iso.weighting_sos("Wd", 1000.0).shape == (3, 6)
    np.testing.assert_array_equal(sos[:, 3], 1.0)
    for row in sos:
        assert np.all(np.abs(np.roots(row[3:])) < 1.0)
    sos[:] = 0.0  # mutating the copy must not touch the cache
    assert np.any(iso.weighting_sos("Wk", 1000.0) != 0.0)
    assert iso.weighting_sos("Wk", 1000) is not iso.weighting_sos("Wk", 1000)


def test_digital_response_shape() -> None:
    h = iso.digital_response("Wc", 500.0, np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert h.shape == (2, 2) and h.dtype == np.complex128


# ---------------------------------------------------------------------------
# filtering: time domain, streaming
# ---------------------------------------------------------------------------
def test_weighted_1hz_sine_rms_equals_wk_gain_over_sqrt2() -> None:
    fs = 1000.0
    t = np.arange(int(30 * fs)) / fs
    aw = iso.apply_weighting("Wk", np.sin(2 * np.pi * 1.0 * t), fs)
    steady = aw[-int(10 * fs) :]  # last 10 whole periods, transients decayed
    expected = abs(iso.analog_response("Wk", 1.0)) / math.sqrt(2)
    assert expected == pytest.approx(0.48247 / math.sqrt(2), rel=1e-4)
    assert iso.weighted_rms(steady) == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize("name,freq", [("Wd", 5.0), ("Wc", 40.0), ("We", 0.5)])
def test_weighted_sine_rms_other_weightings(name: str, freq: float) -> None:
    fs = 500.0
    t = np.arange(int(40 * fs)) / fs
    aw = iso.apply_weighting(name, 2.0 * np.sin(2 * np.pi * freq * t), fs)
    steady = aw[-int(20 * fs) :]
    expected = 2.0 * abs(iso.analog_response(name, freq)) / math.sqrt(2)
    assert iso.weighted_rms(steady) == pytest.approx(expected, rel=5e-3)


def test_block_streaming_equals_whole_signal() -> None:
    rng = np.random.default_rng(1)
    fs = 1000.0
    x = rng.standard_normal((2, 5000))
    ref = iso.apply_weighting("Wk", x, fs)
    filt = iso.WeightingFilter("Wk", fs, shape=(2,))
    out, i = [], 0
    sizes = [1, 1, 0, 7, 1, 250, 3, 1000, 1, 2]
    while i < x.shape[1]:
        n = sizes[len(out) % len(sizes)] if len(out) < 200 else 997
        out.append(filt.process(x[:, i : i + n]))
        i += n
    got = np.concatenate(out, axis=-1)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))
    # one sample at a time, scalar signal, single-sample (no time axis) calls
    f1 = iso.WeightingFilter("Wd", fs)
    ref1 = iso.apply_weighting("Wd", x[0, :400], fs)
    got1 = np.array([f1.process(v) for v in x[0, :400]])
    np.testing.assert_allclose(got1, ref1, rtol=1e-12, atol=1e-15)
    f1.reset()
    np.testing.assert_allclose(f1.process(x[0, :400]), ref1, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("name,shape", [("Wk", (2,)), ("Wd", ()), ("Wk", (3, 2)), ("Wc", (0,))])
def test_compiled_filter_is_scipy_sosfilt_bit_for_bit(name: str, shape: tuple[int, ...]) -> None:
    """The compiled cascade (a recorded episode's) against scipy's ``sosfilt`` with its state, block by block."""
    import scipy.signal

    rng = np.random.default_rng(len(shape) + 7)
    fs = 1000.0
    x = 3.0 * rng.standard_normal(shape + (3000,))
    ref = scipy.signal.sosfilt(iso.weighting_sos(name, fs), x, axis=-1)
    filt = iso.WeightingFilter(name, fs, shape=shape, compiled=True)
    out, i, sizes = [], 0, [1, 0, 7, 250, 1, 1000, 3]
    while i < x.shape[-1]:
        n = sizes[len(out) % len(sizes)]
        block = x[..., i : i + n]
        out.append(filt.process(block[..., ::-1][..., ::-1]))  # a non-contiguous view is filtered as given
        i += n
    np.testing.assert_array_equal(np.concatenate(out, axis=-1), ref)
    ref_filt = iso.WeightingFilter(name, fs, shape=shape)
    ref_filt.process(x)
    np.testing.assert_array_equal(filt.zi, ref_filt.zi)
    assert filt.zi.shape == ref_filt.zi.shape
    if shape == ():  # one sample without a time axis, as the reference takes it
        filt.reset()
        np.testing.assert_array_equal(np.array([filt.process(v) for v in x[:50]]), ref[:50])


def test_weighting_filter_rejects_bad_blocks() -> None:
    filt = iso.WeightingFilter("Wk", 1000.0, shape=(2,))
    zi = filt.zi.copy()
    with pytest.raises(ParameterError, match="shape"):
        filt.process(np.zeros((3, 10)))
    with pytest.raises(ParameterError, match="x"):
        filt.process(np.array([[0.0, np.nan], [0.0, 0.0]]))
    np.testing.assert_array_equal(filt.zi, zi)  # state untouched


# ---------------------------------------------------------------------------
# metrics: analytic values
# ---------------------------------------------------------------------------
FS = 400.0


def _sine(amp: float, freq: float, seconds: float, fs: float = FS) -> np.ndarray:
    t = np.arange(int(round(seconds * fs))) / fs
    return amp * np.sin(2 * np.pi * freq * t)


def test_rms_and_crest_factor_of_sine() -> None:
    x = _sine(3.0, 5.0, 4.0)  # whole periods, peak sampled (fs multiple of 4 f)
    assert iso.weighted_rms(x, FS) == pytest.approx(3.0 / math.sqrt(2), rel=1e-12)
    assert iso.crest_factor(x) == pytest.approx(math.sqrt(2), rel=1e-12)
    both = np.stack([x, 2 * x])
    np.testing.assert_allclose(iso.weighted_rms(both), [3 / math.sqrt(2), 6 / math.sqrt(2)], rtol=1e-12)


def test_vdv_of_constant_and_sine() -> None:
    c, seconds = 0.7, 8.0
    x = np.full(int(seconds * FS), c)
    assert iso.vdv(x, FS) == pytest.approx(c * seconds**0.25, rel=1e-12)
    s = _sine(2.0, 4.0, seconds)
    assert iso.vdv(s, FS) == pytest.approx(2.0 * (3.0 * seconds / 8.0) ** 0.25, rel=1e-12)


def test_running_rms_of_steady_sine_and_partial_window() -> None:
    x = _sine(1.5, 2.0, 5.0)
    rr = iso.running_rms(x, FS, tau=1.0)
    m = int(FS)
    np.testing.assert_allclose(rr[m - 1 :], 1.5 / math.sqrt(2), rtol=1e-9)
    assert iso.mtvv(x, FS) == pytest.approx(1.5 / math.sqrt(2), rel=1e-9)
    # before tau has elapsed: integrate from 0, divide by tau
    c = np.full(3 * m, 2.0)
    rc = iso.running_rms(c, FS, tau=1.0)
    k = np.arange(m)
    np.testing.assert_allclose(rc[:m], 2.0 * np.sqrt((k + 1) / m), rtol=1e-12)
    np.testing.assert_allclose(rc[m:], 2.0, rtol=1e-12)
    # short record: MTVV = sqrt(sum aw^2 dt / tau)
    short = np.full(m // 2, 1.0)
    assert iso.mtvv(short, FS) == pytest.approx(math.sqrt(0.5), rel=1e-12)


def test_assessment_of_sine_and_of_shock() -> None:
    x = _sine(1.0, 5.0, 10.0)
    r = iso.assessment(x, FS)
    assert r["a_w"] == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    assert r["crest_factor"] == pytest.approx(math.sqrt(2), rel=1e-12)
    assert r["mtvv_ratio"] == pytest.approx(1.0, rel=1e-9)
    assert r["vdv_ratio"] == pytest.approx((3 / 8) ** 0.25 * math.sqrt(2), rel=1e-12)
    assert r["duration"] == pytest.approx(10.0)
    assert r["basic_method_sufficient"] is True
    # low background + one shock: crest factor > 9 and MTVV ratio > 1.5
    y = 0.05 * _sine(1.0, 5.0, 20.0)
    y[4000] = 5.0
    r2 = iso.assessment(y, FS)
    assert r2["crest_factor"] > 9 and r2["mtvv_ratio"] > 1.5 and r2["vdv_ratio"] > 1.75
    assert r2["basic_method_sufficient"] is False
    # vectorised
    r3 = iso.assessment(np.stack([x, 2 * x]), FS)
    np.testing.assert_allclose(r3["a_w"], [1 / math.sqrt(2), math.sqrt(2)], rtol=1e-12)
    assert r3["basic_method_sufficient"].tolist() == [True, True]


def _random_blocks(rng: np.random.Generator, n: int) -> list[tuple[int, int]]:
    edges, i = [], 0
    while i < n:
        k = int(rng.choice([1, 1, 2, 17, 333, 1500]))
        edges.append((i, min(n, i + k)))
        i += k
    return edges


def test_running_assessment_equals_assessment() -> None:
    rng = np.random.default_rng(7)
    fs = 500.0
    x = rng.standard_normal((2, 6000)) * np.array([[1.0], [0.3]])
    x[1, 3000] += 40.0  # a shock on the second channel
    ra = iso.RunningAssessment("Wk", fs, shape=(2,))
    outs = [ra.update(x[:, a:b]) for a, b in _random_blocks(rng, x.shape[1])]
    aw = iso.apply_weighting("Wk", x, fs)
    np.testing.assert_allclose(np.concatenate(outs, axis=-1), aw, rtol=1e-12, atol=1e-13)
    got, ref = ra.result(), iso.assessment(aw, fs)
    assert set(got) == set(ref)
    for key in ref:
        if key == "basic_method_sufficient":
            assert got[key].tolist() == ref[key].tolist() == [True, False]
        else:
            np.testing.assert_allclose(got[key], ref[key], rtol=1e-9, err_msg=key)


def test_running_assessment_one_sample_at_a_time_short_record() -> None:
    rng = np.random.default_rng(3)
    fs, tau = 200.0, 0.5
    x = rng.standard_normal(700)
    ra = iso.RunningAssessment("Wd", fs, tau=tau)
    for v in x:
        ra.update(v)
    ref = iso.assessment(iso.apply_weighting("Wd", x, fs), fs, tau=tau)
    got = ra.result()
    for key in ref:
        assert got[key] == pytest.approx(ref[key], rel=1e-9), key
    ra.reset()
    with pytest.raises(ParameterError, match="no samples"):
        ra.result()


# ---------------------------------------------------------------------------
# comfort bands (ISO 2631-1:1997 Annex C)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "value,labels",
    [
        (0.0, ["not uncomfortable"]),
        (0.2, ["not uncomfortable"]),
        (0.315, ["a little uncomfortable"]),
        (0.4, ["a little uncomfortable"]),
        (0.55, ["a little uncomfortable", "fairly uncomfortable"]),
        (0.7, ["fairly uncomfortable"]),
        (0.9, ["fairly uncomfortable", "uncomfortable"]),
        (1.1, ["uncomfortable"]),
        (1.4, ["uncomfortable", "very uncomfortable"]),
        (1.8, ["very uncomfortable"]),
        (2.2, ["very uncomfortable", "extremely uncomfortable"]),
        (3.0, ["extremely uncomfortable"]),
    ],
)
def test_comfort_band(value: float, labels: list[str]) -> None:
    assert iso.comfort_band(value) == labels
    assert iso.comfort_label(value) == " / ".join(labels)


def test_comfort_label_example() -> None:
    assert iso.comfort_label(0.55) == "a little uncomfortable / fairly uncomfortable"


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "call",
    [
        lambda: iso.weighting_sos("Wz", 1000.0),
        lambda: iso.analog_response("wk", 1.0),
        lambda: iso.digital_response("Wb", 1000.0, 1.0),
        lambda: iso.apply_weighting("Wf", np.zeros(10), 1000.0),
        lambda: iso.WeightingFilter("W k", 1000.0),
        lambda: iso.RunningAssessment("Wj", 1000.0),
    ],
)
def test_unknown_weighting_name(call) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ParameterError, match="name="):
        call()


@pytest.mark.parametrize("fs", [0.0, -1.0, float("nan"), float("inf"), "fast", True])
def test_bad_sampling_rate(fs: object) -> None:
    for call in (
        lambda: iso.weighting_sos("Wk", fs),  # type: ignore[arg-type]
        lambda: iso.apply_weighting("Wk", np.zeros(10), fs),  # type: ignore[arg-type]
        lambda: iso.WeightingFilter("Wd", fs),  # type: ignore[arg-type]
        lambda: iso.vdv(np.ones(10), fs),  # type: ignore[arg-type]
        lambda: iso.running_rms(np.ones(10), fs),  # type: ignore[arg-type]
    ):
        with pytest.raises(ParameterError, match=r"fs = ") as exc:
            call()
        assert repr(fs) in str(exc.value)


def test_other_bad_input() -> None:
    with pytest.raises(ParameterError, match="x"):
        iso.apply_weighting("Wk", [0.0, np.inf], 1000.0)
    with pytest.raises(ParameterError, match="aw"):
        iso.weighted_rms([])
    with pytest.raises(ParameterError, match="aw"):
        iso.assessment([1.0, np.nan], 100.0)
    with pytest.raises(ParameterError, match="tau"):
        iso.running_rms(np.ones(10), 100.0, tau=0.0)
    with pytest.raises(ParameterError, match="tau"):
        iso.mtvv(np.ones(10), 100.0, tau=0.001)
    with pytest.raises(ParameterError, match="f"):
        iso.analog_response("Wk", [1.0, np.nan])
    for bad in (-0.1, float("nan")):
        with pytest.raises(ParameterError, match="aw_value"):
            iso.comfort_band(bad)
