"""Golden values of the evaluator and the frequency domain, recorded on the code before the episode plan.

``python tests/core/golden_episodes.py`` recomputes every case and writes
``golden_episodes.json`` next to this file (full-precision floats: ``json``
writes ``repr``); ``test_golden.py`` recomputes them and compares at 1e-12.
The cases: the paper's four designs (:data:`~susp_ros.core.params.PAPER_DESIGNS`)
passive and under every law of :data:`~susp_ros.core.control.LAWS`, on 1.5 s
of the paper's road, with ``evaluate`` (default method, ``stepper`` and
``modal-numpy`` where the modal path applies), a force limit and a 100 Hz
controller, per-design LQR weights and law values, a tyre damper ``ct`` in
the time domain; ``time_histories`` and ``metrics_from_states`` of one design
each; ``frequency_response`` and ``spectral_metrics`` with ``ct = 0``.

The values are computed with the public API only (as the callers of today use
it), so the same functions check the code after any refactor.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

FIXTURE = Path(__file__).with_name("golden_episodes.json")
DURATION = 1.5
#: time-history samples kept (every STRIDE-th)
STRIDE = 300
FREQS = (1.3, 8.0)


def _designs() -> list[Any]:
    from susp_ros.core.params import PAPER_DESIGNS
    return [PAPER_DESIGNS[k] for k in sorted(PAPER_DESIGNS)]


def episode_cases() -> dict[str, dict[str, Any]]:
    """name -> keyword arguments of EpisodeConfig (plus ``_methods``, ``_kw`` for evaluate)."""
    from susp_ros.core.params import Vehicle

    cases: dict[str, dict[str, Any]] = {
        "passive": dict(mode="passive", _methods=("auto", "stepper", "modal-numpy")),
        "passive-ct": dict(mode="passive", vehicle=Vehicle(ct=2000.0), _methods=("auto", "stepper")),
        "lqr": dict(mode="active", controller="lqr", _methods=("auto", "stepper", "modal-numpy")),
        "lqr-ct": dict(mode="active", controller="lqr", vehicle=Vehicle(ct=2000.0), _methods=("auto",)),
        "lqr-r": dict(mode="active", controller="lqr", lqr_r=0.3,
                      lqr_log_weights=tuple(float(v) for v in np.linspace(-1.0, 3.0, 16)),
                      _methods=("auto",)),
        "lqr-weights": dict(mode="active", controller="lqr", _methods=("auto", "modal-numpy"),
                            _kw={"lqr_log_weights": np.linspace(0.0, 2.0, 64).reshape(4, 16)}),
        "lqr-limit": dict(mode="active", controller="lqr", force_limit=25.0, _methods=("auto",)),
        "lqr-100hz": dict(mode="active", controller="lqr", controller_rate=100.0, _methods=("auto",)),
        "skyhook": dict(mode="active", controller="skyhook", _methods=("auto", "stepper", "modal-numpy")),
        "skyhook-values": dict(mode="active", controller="skyhook", _methods=("auto",),
                               _kw={"law_values": {"c_sky": np.array([1000.0, 2500.0, 4000.0, 9000.0])}}),
        "skyhook-limit": dict(mode="active", controller="skyhook", force_limit=40.0, _methods=("auto",)),
        "groundhook": dict(mode="active", controller="groundhook", controller_params=(("c_gnd", 1500.0),),
                           _methods=("auto", "stepper")),
        "hybrid": dict(mode="active", controller="hybrid",
                       controller_params=(("c_sky", 3000.0), ("c_gnd", 800.0), ("alpha", 0.3)),
                       _methods=("auto", "modal-numpy")),
        "hybrid-100hz": dict(mode="active", controller="hybrid", controller_rate=100.0, _methods=("auto",)),
        "semi_skyhook": dict(mode="active", controller="semi_skyhook", _methods=("auto", "stepper")),
        "semi_skyhook-params": dict(mode="active", controller="semi_skyhook",
                                    controller_params=(("c_min", 1000.0), ("c_max", 6000.0), ("c_sky", 5000.0)),
                                    _methods=("auto",)),
        "semi_skyhook-100hz-limit": dict(mode="active", controller="semi_skyhook", controller_rate=100.0,
                                         force_limit=300.0, _methods=("auto",)),
    }
    return cases


def _config(spec: dict[str, Any]) -> Any:
    from susp_ros.core.evaluate import EpisodeConfig
    return EpisodeConfig(duration=DURATION, **{k: v for k, v in spec.items() if not k.startswith("_")})


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    return v


def _frf_cases() -> dict[str, tuple[str, Any]]:
    """name -> (law or None, its parameters) for the frequency domain."""
    return {"passive": (None, {}), "lqr": ("lqr", {}), "skyhook": ("skyhook", {}),
            "groundhook": ("groundhook", {"c_gnd": 1500.0}),
            "hybrid": ("hybrid", {"c_sky": 3000.0, "c_gnd": 800.0, "alpha": 0.3}),
            "semi_skyhook": ("semi_skyhook", {})}


def _model_and_gain(law: str | None, params: dict[str, Any]) -> tuple[Any, Any]:
    """The frequency domain's model and gain as callers build them today (``susp freq``, optim/spectral)."""
    from susp_ros.core import lqr
    from susp_ros.core.control import make_law
    from susp_ros.core.model import build_model
    from susp_ros.core.params import Vehicle, design_matrix

    v = Vehicle()
    x = design_matrix(_designs()[:2])  # paper-ga-active, paper-ga-passive
    if law is None:
        return build_model(v, x), None
    if law == "lqr":
        m = build_model(v, x)
        K, errs = lqr.lqr_gains(m.A, m.G, lqr.log_weights())
        assert not any(errs)
        return m, K
    cl = make_law(law, v, len(x), params)
    return build_model(v, cl.plant_designs(x)), cl.K


def compute() -> dict[str, Any]:
    """Every golden value, as plain JSON types."""
    from susp_ros.core.evaluate import evaluate, metrics_from_states, time_histories
    from susp_ros.core.frequency import FRF_OUTPUTS, frequency_response
    from susp_ros.core.params import PAPER_DESIGNS
    from susp_ros.core.road import ISO8608Road
    from susp_ros.core.spectral_comfort import spectral_metrics

    designs = _designs()
    out: dict[str, Any] = {"evaluate": {}, "time_histories": {}, "metrics_from_states": {},
                           "frequency_response": {}, "spectral_metrics": {}}
    for name, spec in episode_cases().items():
        cfg = _config(spec)
        for method in spec["_methods"]:
            br = evaluate(designs, cfg, method=method, **spec.get("_kw", {}))
            out["evaluate"][f"{name}/{method}"] = _plain(br.to_dicts())
        if spec.get("_kw"):
            continue
        d = PAPER_DESIGNS["paper-ga-active" if cfg.mode == "active" else "paper-ga-passive"]
        t, y = time_histories(d, cfg)
        # every STRIDE-th sample, and the sum and sum of squares of every sample of each signal
        out["time_histories"][name] = {"t": _plain(t[::STRIDE]),
                                       **{k: _plain(v[::STRIDE]) for k, v in sorted(y.items())},
                                       **{f"{k}/sum": _plain(v.sum(axis=0)) for k, v in sorted(y.items())},
                                       **{f"{k}/sumsq": _plain((v ** 2).sum(axis=0)) for k, v in sorted(y.items())}}
        if name in ("passive", "lqr", "semi_skyhook", "lqr-limit"):
            from susp_ros.core.road import sample_road
            _, q, _ = sample_road(cfg.road, cfg.duration, cfg.fs)
            f = np.stack([y[f"force_{i}"] for i in range(1, 5)], axis=1)
            out["metrics_from_states"][name] = _plain(metrics_from_states(d, cfg, y["x"], q, f))
    outs = FRF_OUTPUTS
    road = ISO8608Road("C", 20.0)
    for name, (law, params) in _frf_cases().items():
        model, K = _model_and_gain(law, params)
        frf = frequency_response(model, FREQS, K=K, outputs=outs)
        out["frequency_response"][name] = {"re": _plain(frf.H.real), "im": _plain(frf.H.imag)}
        for method in ("numpy", "auto"):
            r = spectral_metrics(model, road, K, method=method, threads=1)
            out["spectral_metrics"][f"{name}/{method}"] = _plain(r.to_dicts())
    return out


def compare(ref: Any, new: Any, path: str = "", rtol: float = 1e-12) -> list[str]:
    """Differences of two JSON trees: numbers at ``rtol`` relative to the largest magnitude of their list."""
    bad: list[str] = []
    if isinstance(ref, dict):
        # keys added since the fixture was recorded (issue 19: contact, validity) are new results, not changes
        if not isinstance(new, dict) or not set(ref) <= set(new):
            return [f"{path}: keys {sorted(ref)} != {sorted(new) if isinstance(new, dict) else type(new)}"]
        for k in ref:
            bad += compare(ref[k], new[k], f"{path}/{k}", rtol)
        return bad
    if isinstance(ref, list):
        if not isinstance(new, list) or len(ref) != len(new):
            return [f"{path}: length {len(ref)} != {len(new) if isinstance(new, list) else type(new)}"]
        if ref and all(isinstance(v, int | float) and not isinstance(v, bool) for v in ref) and \
                all(isinstance(v, int | float) and not isinstance(v, bool) for v in new):
            a, b = np.asarray(ref, dtype=float), np.asarray(new, dtype=float)
            same_nan = np.isnan(a) == np.isnan(b)
            fin = np.isfinite(a) & np.isfinite(b)
            scale = np.max(np.abs(a[fin]), initial=0.0)
            tol = rtol * np.maximum(np.abs(a), scale)
            ok = same_nan & (np.where(fin, np.abs(a - b) <= tol, (a == b) | np.isnan(a)))
            if not np.all(ok):
                i = int(np.argmin(ok))
                bad.append(f"{path}[{i}]: {a[i]!r} != {b[i]!r}")
            return bad
        for i, (r, n) in enumerate(zip(ref, new, strict=True)):
            bad += compare(r, n, f"{path}[{i}]", rtol)
        return bad
    if isinstance(ref, float) and isinstance(new, int | float) and not isinstance(new, bool):
        if not (ref == new or abs(ref - new) <= rtol * abs(ref) or (np.isnan(ref) and np.isnan(new))):
            bad.append(f"{path}: {ref!r} != {new!r}")
        return bad
    if ref != new:
        bad.append(f"{path}: {ref!r} != {new!r}")
    return bad


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    FIXTURE.write_text(json.dumps(compute(), separators=(",", ":")) + "\n")
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size} bytes)")
