"""The demo report's frequency-domain section: transmissibility and spectral comfort (no ROS).

:func:`frequency_study` computes the FRFs and the spectral comfort (ISO 8608
classes A-E, 10-40 m/s) of the paper's GA passive design, an optimum passive
design and the paper's GA active design with LQR, draws the two figures and
returns the Markdown lines of the section.  It uses the numpy path (no numba compilation:
a one-design call is cheap either way) and takes a few seconds.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["frequency_study", "CLASSES", "SPEEDS"]

CLASSES: tuple[str, ...] = ("A", "B", "C", "D", "E")
SPEEDS: tuple[float, ...] = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)


def frequency_study(fig_dir: Path, optimum: Mapping[str, float] | None = None) -> tuple[list[str], list[Path]]:
    """Figures and report lines; ``optimum`` is a design mapping (kp .. cr) or None."""
    from . import plots
    from .core import frequency as fq
    from .core import iso2631
    from .core import spectral_comfort as sc
    from .core.params import PAPER_DESIGNS, Design, Vehicle
    from .core.plan import EpisodePlan
    from .core.road import ISO8608_CLASSES, ISO8608Road

    v = Vehicle()
    cases: dict[str, tuple[Design, bool]] = {"paper GA passive": (PAPER_DESIGNS["paper-ga-passive"], False)}
    if optimum:
        cases["our GA passive optimum"] = (Design(**{k: float(optimum[k]) for k in Design.__dataclass_fields__}),
                                           False)
    cases["paper GA active + LQR"] = (PAPER_DESIGNS["paper-ga-active"], True)
    f = fq.log_grid(0.1, 100.0, 300)
    curves: dict[str, Any] = {}
    comfort: dict[str, dict[str, np.ndarray]] = {}
    table: list[str] = []
    for name, (d, active) in cases.items():
        m = EpisodePlan.build(v, [d], mode="active" if active else "passive", law="lqr")
        m.require_gains()
        frf = fq.frequency_response(m, f, outputs=("seat_acc", "tyre_load_FL"))
        heave = frf.H[0].sum(axis=1)  # all four inputs in phase
        curves[name] = (f, np.abs(heave[0]), np.abs(heave[1]))
        by_class = {c: np.empty(len(SPEEDS)) for c in CLASSES}
        for j, sp in enumerate(SPEEDS):
            # every RMS value scales exactly with sqrt(Gd(n0)) of the class (tested), so one road per speed
            a_w = sc.spectral_metrics(m, ISO8608Road("A", sp, a=v.a, b=v.b), threads=1,
                                      method="numpy").metrics["seat_wrms"][0]
            for c in CLASSES:
                by_class[c][j] = a_w * np.sqrt(ISO8608_CLASSES[c] / ISO8608_CLASSES["A"])
        comfort[name] = by_class
        r = sc.spectral_metrics(m, ISO8608Road("C", 20.0, a=v.a, b=v.b), method="numpy").one(0)
        table.append(f"| {name} | {r['seat_wrms']:.3f} | {r['body_wrms']:.3f} | "
                     f"{max(r['travel_rms']) * 1000:.1f} | {max(r['tyre_defl_rms']) * 1000:.2f} | "
                     f"{max(r['tyre_load_ratio_rms']):.3f} | {r['comfort']} |")
    wk = (f, np.abs(iso2631.analog_response("Wk", f)))
    figs = [plots.plot_transmissibility(curves, fig_dir / "transmissibility.png", weighting=wk),
            plots.plot_spectral_comfort(np.array(SPEEDS), comfort, fig_dir / "spectral_comfort.png")]
    lines = ["## Frequency domain (spectral ride comfort on ISO 8608 roads)", "",
             "From the frequency responses of the linear model (`susp_ros/core/frequency.py`, no simulation): "
             "the Wk-weighted RMS seat acceleration is the integral of |Wk|^2 |H|^2 times the road's temporal "
             "PSD, the rear wheels following the front ones with the delay (a+b)/v, left and right tracks "
             "independent. RMS values on ISO 8608 class C at 20 m/s (max over the corners; the optimum was found "
             "for the paper's double depression, not for this road):", "",
             "| design | seat a_w (m/s^2) | body a_w (m/s^2) | travel RMS (mm) | tyre deflection RMS (mm) | "
             "dynamic / static tyre load RMS | ISO 2631-1 comfort |", "|---|---|---|---|---|---|---|", *table, "",
             "Figures `transmissibility.png` (road under all four wheels in phase; Wk dashed on the right axis) "
             "and `spectral_comfort.png` (classes A-E at 10-40 m/s with the ISO 2631-1 comfort bands). "
             "`susp eval --method spectral`, `susp freq` and `susp optimize --objective spectral` reproduce them.", ""]
    return lines, figs
