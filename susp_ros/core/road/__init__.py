"""Road inputs of the 8-DOF full-car model.

Every road gives the four wheel elevations ``Q`` (m, positive upward) and
their rates ``dQ/dt`` (m/s) as functions of time ``t`` (s).  Corner order is,
everywhere in susp_ros, on the **last** axis of every array:

====  =====  ===================
idx   name   corner
====  =====  ===================
0     Q1     front-left  (FL)
1     Q2     rear-left   (RL)
2     Q3     front-right (FR)
3     Q4     rear-right  (RR)
====  =====  ===================

The rear wheel of each side runs on the same track as the front wheel of that
side, delayed by ``tau = (a + b) / V`` where ``a`` and ``b`` are the distances
from the centre of gravity to the front and rear axle (m) and ``V`` is the
forward speed (m/s).

Profiles provided
-----------------
* :class:`PaperDoubleDepression` -- the road of the reference paper
  ("Road Profile" section): two successive 1 - cos waves, right side delayed.
* :class:`Bump`, :class:`Pothole` -- a single 1 - cos bump / pothole.
* :class:`Step` -- a step in elevation, optionally with a smooth rise.
* :class:`ISO8608Road` -- random roughness following the ISO 8608 displacement
  power spectral density, by superposition of sinusoids.
* :class:`MeasuredRoad` -- a measured profile read from CSV.

:func:`make_road` builds any of them from a configuration mapping,
:func:`road_from_flat` from flat ``road.*`` parameters, and
:func:`sample_road` samples a road on a uniform time grid.

All rates are analytic derivatives of the elevation (never finite
differences).  All road objects are immutable.

Modules: :mod:`.base` (the :class:`Road` base class, its validators and
:func:`sample_road`), :mod:`.events` (paper road, bump, pothole, step),
:mod:`.iso8608`, :mod:`.measured` (profile and CSV reader) and
:mod:`.registry` (the one table of road types and their keys).
"""
from __future__ import annotations

from .base import DEFAULT_A, DEFAULT_B, Road, sample_road
from .events import Bump, EventRoad, PaperDoubleDepression, Pothole, Step
from .iso8608 import ISO8608_CLASSES, ISO8608_N0, ISO8608Road
from .measured import MeasuredRoad
from .registry import (
    CSV_KEYS,
    ROAD_TYPES,
    RoadParameter,
    RoadType,
    make_road,
    parameter_reason,
    road_from_flat,
    road_key_reason,
    road_keys,
    road_parameters,
)

__all__ = [
    "parameter_reason",
    "DEFAULT_A",
    "DEFAULT_B",
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "Road",
    "EventRoad",
    "PaperDoubleDepression",
    "Bump",
    "Pothole",
    "Step",
    "ISO8608Road",
    "MeasuredRoad",
    "make_road",
    "sample_road",
    "road_key_reason",
    "road_keys",
    "road_from_flat",
    "road_parameters",
    "RoadParameter",
    "RoadType",
    "ROAD_TYPES",
    "CSV_KEYS",
]
