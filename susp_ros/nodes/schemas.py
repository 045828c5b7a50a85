"""The parameter families the nodes share: ``vehicle.*``, ``design.*``, ``lqr.*``, from the core's defaults.

Ranges, units and texts are the core's rules (:mod:`susp_ros.core.rules`), the
defaults the core's: :class:`~susp_ros.core.params.Vehicle` (Table 1), the
paper's GA passive design (:data:`~susp_ros.core.params.PAPER_DESIGNS`) and
:data:`~susp_ros.core.lqr.DEFAULT_LOG_WEIGHTS`.
"""
from __future__ import annotations

from ..core.lqr import DEFAULT_LOG_WEIGHTS, WEIGHT_GROUPS
from ..core.params import DESIGN_BOUNDS, DESIGN_NAMES, PAPER_DESIGNS, Design, Vehicle
from ..core.road import road_parameters
from ..core.rules import LOG_WEIGHT_RULE, RULES
from .params import ParamSpec, core_spec

__all__ = ["VEHICLE_SPECS", "DESIGN_SPECS", "LQR_SPECS", "DEFAULT_DESIGN"]

#: the design a plant starts with: the paper's GA passive optimum (Table 3)
DEFAULT_DESIGN = "paper-ga-passive"


def _vehicle_specs() -> list[ParamSpec]:
    out = []
    for k, val in Vehicle().as_dict().items():
        rule = RULES[f"vehicle.{k}"]
        out.append(core_spec(f"vehicle.{k}", float(val), f"{rule.text} [{rule.unit}]"))
    return out


VEHICLE_SPECS: list[ParamSpec] = _vehicle_specs()
DESIGN_SPECS: list[ParamSpec] = [
    core_spec(f"design.{n}", float(PAPER_DESIGNS[DEFAULT_DESIGN].as_dict()[n]),
              Design.describe(n).replace("(", "[").replace(")", "]")
              + f" (paper Table 2 bounds [{DESIGN_BOUNDS[n][0]:g}, {DESIGN_BOUNDS[n][1]:g}]: outside them a "
              "design is evaluated and flagged)")
    for n in DESIGN_NAMES
]
LQR_SPECS: list[ParamSpec] = [
    ParamSpec(f"lqr.log_weight.{g}", float(DEFAULT_LOG_WEIGHTS[g]),
              f"log10 of the LQR state weight of {g} (states {list(WEIGHT_GROUPS[g])}) [-]",
              LOG_WEIGHT_RULE.lo, LOG_WEIGHT_RULE.hi)
    for g in WEIGHT_GROUPS
] + [core_spec("lqr.r", 1.0, "LQR control weight R = r I on forces in N [1/N^2]")]
#: ``road.type`` and every ``road.<type>.<key>`` (the core's road registry; checked by its road_key_reason)
ROAD_SPECS: list[ParamSpec] = [ParamSpec(p.name, p.default, p.description, choices=p.choices)
                               for p in road_parameters()]
