"""The car as it really is: tyre lift-off, bump and rebound stops, measured curves, actuator dynamics.

* :mod:`.options`: :class:`CarOptions` (every element off by default), :class:`Curve` and
  :func:`load_curve` (CSV), the conventions and the forms of each element.
* :mod:`.stepper`: :class:`NonlinearCar` (the linear model's matrices plus the elements'
  correction inputs, discretised), :func:`nonlinear_response` and :func:`nonlinear_metrics`.
* :mod:`.kernel`: the compiled (numba) stepper, imported on first use.
"""
from __future__ import annotations

from .options import AXLES, OPTION_KEYS, CarOptions, Curve, car_options_from_mapping, linear_curve, load_curve
from .stepper import Contact, NonlinearCar, corrected_outputs, nonlinear_metrics, nonlinear_response, recorded_contact

__all__ = ["AXLES", "OPTION_KEYS", "CarOptions", "Curve", "car_options_from_mapping", "linear_curve", "load_curve",
           "Contact", "NonlinearCar", "corrected_outputs", "nonlinear_metrics", "nonlinear_response",
           "recorded_contact"]
