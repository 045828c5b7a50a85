"""The frequency-domain figures of the demo report: real FRFs and spectral values, PNGs read back."""
from __future__ import annotations

import numpy as np
import pytest

from susp_ros import plots
from susp_ros.core import frequency as fq
from susp_ros.core import iso2631
from susp_ros.core import spectral_comfort as sc
from susp_ros.core.model import build_model
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.road import ISO8608Road


def _check_png(path):
    import matplotlib.image as mpimg

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.ndim == 3 and float(np.var(img[..., :3])) > 1e-4
    return img


def test_transmissibility_and_spectral_comfort_png(tmp_path):
    v = Vehicle()
    m = build_model(v, [PAPER_DESIGNS["paper-ga-passive"]])
    f = fq.log_grid(0.1, 100.0, 60)
    frf = fq.frequency_response(m, f, outputs=("seat_acc", "tyre_load_FL"))
    h = frf.H[0].sum(axis=1)
    p = plots.plot_transmissibility({"GA passive": (f, np.abs(h[0]), np.abs(h[1]))}, tmp_path / "t.png",
                                    weighting=(f, np.abs(iso2631.analog_response("Wk", f))))
    _check_png(p)
    speeds = np.array([10.0, 20.0, 30.0])
    vals = {"GA passive": {c: np.array([sc.spectral_metrics(m, ISO8608Road(c, s), method="numpy")
                                        .metrics["seat_wrms"][0] for s in speeds]) for c in "ABC"}}
    _check_png(plots.plot_spectral_comfort(speeds, vals, tmp_path / "c.png"))
    with pytest.raises(ValueError):
        plots.plot_spectral_comfort(speeds, {}, tmp_path / "x.png")
