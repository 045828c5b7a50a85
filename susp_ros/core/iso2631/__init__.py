"""ISO 2631-1:1997 whole-body vibration: frequency weightings and comfort metrics.

Pure numerical core (NumPy/SciPy only, no ROS).  All signal functions take
arrays of shape ``(..., N)`` with time on the last axis; accelerations are in
m/s^2, frequencies in Hz, sampling rates in Hz and times in s.

* :mod:`.weighting`: the weightings Wk, Wd, We, Wc of Annex A, their analog
  transfer functions and the digital second-order-section filters (design
  and measured accuracy in that module's docstring);
* :mod:`.evaluation`: the metrics of clause 6, vibration evaluation
  (weighted r.m.s., running r.m.s. and MTVV, VDV, crest factor, the
  applicability rules of the basic method), all computed by one
  implementation, :class:`MetricSums`, and the comfort reactions of Annex C.

Every name is importable from here (``from susp_ros.core.iso2631 import
assessment``), as it was when this was one module.
"""
from __future__ import annotations

from .evaluation import (
    COMFORT_BANDS,
    MetricSums,
    RunningAssessment,
    assessment,
    comfort_band,
    comfort_label,
    crest_factor,
    mtvv,
    running_rms,
    vdv,
    weighted_rms,
    window_length,
)
from .weighting import (
    WEIGHTING_PARAMETERS,
    WEIGHTINGS,
    WeightingFilter,
    WeightingParameters,
    analog_response,
    apply_weighting,
    digital_response,
    weighting_gain_error,
    weighting_sos,
)

__all__ = [
    # weighting
    "WEIGHTINGS", "WEIGHTING_PARAMETERS", "WeightingParameters", "analog_response", "weighting_sos",
    "digital_response", "weighting_gain_error", "apply_weighting", "WeightingFilter",
    # evaluation
    "COMFORT_BANDS", "MetricSums", "window_length", "weighted_rms", "running_rms", "mtvv", "vdv",
    "crest_factor", "assessment", "comfort_band", "comfort_label", "RunningAssessment",
]
