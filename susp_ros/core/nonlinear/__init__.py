"""The car as it really is: tyre lift-off, bump and rebound stops, measured curves, actuator dynamics.

* :mod:`.options`: :class:`CarOptions` (every element off by default), :class:`Curve` and
  :func:`load_curve` (CSV), the conventions and the forms of each element.
* :mod:`.stepper`: :class:`NonlinearCar` (the linear model's matrices plus the elements'
  correction inputs, discretised), :func:`nonlinear_response` and :func:`nonlinear_metrics`; for a car
  stepped one sample at a time (the plant node), :class:`CarStepper` and :class:`ContactTracker`.
* :mod:`.kernel`: the compiled (numba) stepper, imported on first use.
"""
from __future__ import annotations

from .options import (
    AXLES,
    OPTION_KEYS,
    CarOptions,
    Curve,
    car_options_from_mapping,
    car_options_from_record,
    linear_curve,
    load_curve,
    option_reason,
)
from .stepper import (
    CarStepper,
    Contact,
    ContactTracker,
    NonlinearCar,
    corrected_outputs,
    nonlinear_metrics,
    nonlinear_response,
)

__all__ = ["AXLES", "OPTION_KEYS", "CarOptions", "Curve", "car_options_from_mapping", "car_options_from_record",
           "linear_curve", "load_curve",
           "option_reason", "CarStepper", "Contact", "ContactTracker", "NonlinearCar", "corrected_outputs",
           "nonlinear_metrics", "nonlinear_response"]
