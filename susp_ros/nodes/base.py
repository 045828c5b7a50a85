""":class:`SuspNode`: the base of every susp_ros node (declared, validated parameters; episode snapshots).

Accepted parameter changes are stored by ROS and *latched* by the node at the
start of the next episode (:meth:`SuspNode.snapshot`), never in the middle of one.
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile

from ..core.params import Design, Vehicle
from ..errors import ConfigError, SuspError
from .lane import Lane
from .params import ParamSpec
from .qos import lockstep_qos

if TYPE_CHECKING:
    from ..core.nonlinear import CarOptions

__all__ = ["SuspNode"]


class SuspNode(Node):
    """Node with declared, validated parameters and episode-latched snapshots."""

    def __init__(self, name: str, specs: Sequence[ParamSpec], **kw: Any) -> None:
        super().__init__(name, **kw)
        self._specs = {s.name: s for s in specs}
        for s in specs:
            self.declare_parameter(s.name, s.default, s.descriptor())
        bad = [r for s in specs if (r := s.check(self.get_parameter(s.name).value))]
        if bad:
            raise ConfigError(f"node {name}: {bad[0]}")
        if self._options_declared():  # the car's elements together (each value was checked by its row)
            try:
                self.car_options()
            except SuspError as exc:
                raise SuspError(f"node {name}: {exc}") from None
        self.add_on_set_parameters_callback(self._on_set)
        self._warned: dict[str, float] = {}
        self._console_only = False
        self.lane: Lane | None = None

    def console_logger(self) -> Any:
        """The node's logger; once the node stops (SIGINT / SIGTERM, :meth:`destroy_node`), one for the
        console only.

        rclpy's signal handler shuts the context down from another thread, so the node's /rosout
        publisher can turn invalid between any check and the log call; rcl then printed 'Failed to
        publish log message to rosout: publisher's context is invalid' for every line logged while a
        node wound down (a recorder closing its bags on Ctrl-C).
        """
        if not self._console_only and self.context.ok():
            return self.get_logger()
        return rclpy.logging.get_logger(f"{self.get_logger().name}.shutdown")  # registered with no rosout

    def begin_stop(self) -> None:
        """From now on, log on the console only (:meth:`console_logger`)."""
        self._console_only = True

    def destroy_node(self) -> None:
        self._console_only = True
        if self.lane is not None:
            self.lane.destroy()
            self.lane = None
        super().destroy_node()

    def _on_set(self, params: list[rclpy.parameter.Parameter]) -> SetParametersResult:
        """Each value by its row; the nonlinear car's elements together (a rate limit needs a bandwidth), as
        the next episode will latch them."""
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            reason = spec.check(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        from ..core.nonlinear import OPTION_KEYS, car_options_from_mapping

        if any(p.name in OPTION_KEYS for p in params):
            try:
                car_options_from_mapping({**self.snapshot("vehicle."), **{p.name: p.value for p in params}})
            except SuspError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _options_declared(self) -> bool:
        from ..core.nonlinear import OPTION_KEYS

        return any(k in self._specs for k in OPTION_KEYS)

    def lockstep_qos(self) -> QoSProfile:
        """QoS of the lockstep topics with this node's read-only ``qos_depth``
        (:func:`~susp_ros.nodes.params.qos_depth_spec`)."""
        return lockstep_qos(int(self.get_parameter("qos_depth").value))

    def snapshot(self, prefix: str = "") -> dict[str, Any]:
        """Current values of every declared parameter starting with ``prefix``."""
        return {n: self.get_parameter(n).value for n in self._specs if n.startswith(prefix)}

    def vehicle(self) -> Vehicle:
        """The vehicle parameters as declared now (the fields of :class:`~susp_ros.core.params.Vehicle`)."""
        from ..core.nonlinear import OPTION_KEYS

        return Vehicle(**{k[len("vehicle."):]: v for k, v in self.snapshot("vehicle.").items() if k not in OPTION_KEYS})

    def car_options(self) -> CarOptions:
        """The nonlinear car's elements as declared now (``vehicle.<option>``; raises on a bad combination)."""
        from ..core.nonlinear import car_options_from_mapping

        return car_options_from_mapping(self.snapshot("vehicle."))

    def design(self) -> Design:
        """The design parameters as declared now."""
        return Design(**{k[len("design."):]: v for k, v in self.snapshot("design.").items()})

    def warn_throttled(self, key: str, text: str, period: float = 2.0) -> None:
        """Log a warning at most once per ``period`` wall seconds per key."""
        now = time.monotonic()
        if now - self._warned.get(key, -1e9) >= period:
            self._warned[key] = now
            self.console_logger().warning(text)
