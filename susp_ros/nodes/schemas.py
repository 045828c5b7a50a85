"""The parameter families the nodes share: ``vehicle.*``, ``design.*``, ``lqr.*``, ``road.*``.

Rows of the one parameter table (:mod:`susp_ros.parameters`), whose ranges, units and texts
are the core's rules (:mod:`susp_ros.core.rules`) and defaults the core's:
:class:`~susp_ros.core.params.Vehicle` (Table 1), the paper's GA passive design
(:data:`~susp_ros.core.params.PAPER_DESIGNS`), :data:`~susp_ros.core.lqr.DEFAULT_LOG_WEIGHTS`
and the road registry.
"""
from __future__ import annotations

from ..parameters import DEFAULT_DESIGN
from .params import ParamSpec, node_specs

__all__ = ["VEHICLE_SPECS", "DESIGN_SPECS", "LQR_SPECS", "ROAD_SPECS", "DEFAULT_DESIGN"]


def _family(node: str, prefix: str) -> list[ParamSpec]:
    return [s for s in node_specs(node) if s.name.startswith(prefix)]


VEHICLE_SPECS: list[ParamSpec] = _family("plant", "vehicle.")
DESIGN_SPECS: list[ParamSpec] = _family("plant", "design.")
LQR_SPECS: list[ParamSpec] = _family("controller", "lqr.")
#: ``road.type`` and every ``road.<type>.<key>`` (the core's road registry; checked by its road_key_reason)
ROAD_SPECS: list[ParamSpec] = _family("road_profile", "road.")
