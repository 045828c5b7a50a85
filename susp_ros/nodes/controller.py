"""``controller`` node: a control law at a fixed rate (active episodes).

Parameter ``law`` picks one of :data:`susp_ros.core.control.LAWS` (``lqr``,
``skyhook``, ``groundhook``, ``hybrid``, ``semi_skyhook``); each law's own
parameters are ``<law>.<name>`` (e.g. ``skyhook.c_sky``, N s/m), the LQR's
``lqr.*``.  The forces come from the core's law (:mod:`susp_ros.core.control`),
the same code the batch evaluator runs; the vehicle and design are the
reset request's (the plant's).  ``semi_skyhook`` replaces the plant's
suspension dampers: it refuses a reset whose design's ``cf`` or ``cr`` is not
its ``c_min`` (``susp sim`` and the optimiser set them so).

In a passive episode it publishes nothing: the plant applies no force and its
``/vehicle_state`` says so (``actuator_force`` = 0).

Every ``plant_rate / rate`` samples (``rate`` parameter, default 1 kHz; it
must divide the plant rate) it answers the ``/vehicle_state`` sample k of the
current episode with an ``/actuator_command`` stamped with the state's stamp
and step: the law's force, clipped to ``force_limit`` (N, 0 = none).  The plant holds
it (zero-order hold) until the next one; the reset response tells the plant
how many steps that is (``command_every``).

A ``rate`` that does not divide the plant rate is refused when it is set (and
at start-up), not at the next episode.  The plant rate the controller knows is
the one of the last reset request (the plant's ``rate`` is read-only, so it does
not change while the plant runs); before the first episode it is the plant's
default rate, :data:`PLANT_RATE_DEFAULT`.

The LQR gain is designed by the core (python-control) at each episode start
from the vehicle and the design in the reset request (the plant owns both:
the controller has no copy of them) and this node's LQR weights, so a
parameter change takes effect at the next episode.  With ``lqr.actuator_model``
= ``lag`` it is designed on the plant with the actuator's lag (the bandwidth of
the reset's car options; the reset fails, with the core's reason, when it is 0)
and feeds back the delivered forces too: ``u = -K [x; F]``, ``F`` the state's
``actuator_force`` (what the actuator delivers at the state's time).
"""
from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
from typing import Any

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from susp_interfaces.msg import ActuatorCommand, VehicleState
from susp_interfaces.srv import ResetEpisode

from ..core import lqr as lqr_mod
from ..core.control import LAW_PARAMS, clip_forces, force_limit
from ..core.plan import EpisodePlan, rate_divides
from ..dds import flush, wait_matched
from ..errors import SuspError
from ..parameters import law_values, lqr_groups
from ..parameters import spec as table_spec
from ..topics import TOPIC_COMMAND, TOPIC_STATE, reset_service_name
from . import steptrace, wire
from .base import SuspNode
from .convert import design_from_msg, options_from_msg, vehicle_from_msg
from .lane import Lane
from .params import ParamSpec, node_specs
from .runner import run_node

NODE = "controller"
SPECS: list[ParamSpec] = node_specs("controller")
#: the plant's default rate (its ``rate`` row of the parameter table) [Hz]: what ``rate`` must divide before
#: the first reset request brings the plant's own rate
PLANT_RATE_DEFAULT = float(table_spec("plant", "rate").default)
#: ``law`` and every law's parameters, with unit and range (core.control.LAW_PARAMS)
LAW_SPECS: list[ParamSpec] = [s for s in SPECS if s.name == "law" or s.name.split(".")[0] in set(LAW_PARAMS) - {"lqr"}]


class ControllerNode(SuspNode):
    """Computes actuator forces from the vehicle state."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        self._plant_rate: float | None = None  # the last reset request's
        if (why := self.rate_reason(float(self.get_parameter("rate").value))):
            raise SuspError(f"node {NODE}: {why}")
        self.lane = Lane(self)
        self._lock = self.lane.lock  # the lane thread and the executor take turns
        self._pub = self.create_publisher(ActuatorCommand, TOPIC_COMMAND, self.lockstep_qos())
        self.lane.subscribe(VehicleState, TOPIC_STATE, self.state_callback, self.lockstep_qos(), raw=True)
        self._command = wire.CommandWriter()  # states and commands as their bytes: no Python message per step
        self.create_service(ResetEpisode, reset_service_name(NODE), self.reset_callback)
        self._law: Any = None
        self._episode: int | None = None
        self._every = 1
        self._n_steps = 0
        self._limit: float | None = None
        self._f = np.zeros(4)
        self._sat = False
        self.lane.start()
        steptrace.start(NODE)
        # python-control (the LQR solver) takes seconds to import on a loaded machine: import it now,
        # in the background, rather than inside the first active reset, which the plant times (main()
        # ends a controller stopped during the import without the interpreter's finalisation)
        if _PRELOAD.ident is None:  # once per process (a container may build more than one controller)
            _PRELOAD.start()

    def rate_reason(self, rate: float, plant_rate: float | None = None) -> str | None:
        """Why ``rate`` cannot be the controller's rate for ``plant_rate`` (default: the plant rate known), or None."""
        plant = plant_rate or self._plant_rate or PLANT_RATE_DEFAULT
        if not rate_divides(plant, rate):
            known = " (the plant's default: no episode yet)" if not (plant_rate or self._plant_rate) else ""
            return f"controller rate {rate:g} Hz does not divide the plant rate {plant:g} Hz{known}"
        return None

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        result = super()._on_set(params)
        for p in params if result.successful else ():
            if p.name == "rate" and (why := self.rate_reason(float(p.value))):
                return SetParametersResult(successful=False, reason=why)
        return result

    def reset_callback(self, req: ResetEpisode.Request, resp: ResetEpisode.Response) -> ResetEpisode.Response:
        with self._lock:
            return self._reset(req, resp)

    def _reset(self, req: ResetEpisode.Request, resp: ResetEpisode.Response) -> ResetEpisode.Response:
        try:
            design = design_from_msg(req.design)
            vehicle = vehicle_from_msg(req.vehicle)
            p = self.snapshot()
            self._plant_rate = float(req.plant_rate)
            if (why := self.rate_reason(float(p["rate"]))):
                raise SuspError(why)
            self._every = int(round(float(req.plant_rate) / float(p["rate"])))
            self._limit = force_limit(p["force_limit"])  # the parameter's 0 = no limit: None in the core
            if req.mode == "active":
                self._law = self._build_law(p, design, vehicle, options_from_msg(req.car))
            else:
                self._law = None
        except SuspError as exc:
            resp.success, resp.message = False, str(exc)
            self._episode = None
            return resp
        self._episode = int(req.episode_id)
        self._n_steps = int(round(float(req.duration) * float(req.plant_rate)))
        self._f = np.zeros(4)
        wait_matched(self, [(self._pub, TOPIC_COMMAND)])
        resp.success = True
        resp.command_every = self._every
        return resp

    @staticmethod
    def _build_law(p: dict[str, Any], design: Any, vehicle: Any, options: Any) -> Any:
        """The core law of this episode for the plant's design, vehicle and car options (raises SuspError)."""
        name = str(p["law"])
        params = law_values(p, name)
        return EpisodePlan.for_controller(vehicle, design, name, params,
                                          lqr_log_weights=lqr_mod.log_weights(lqr_groups(p)),
                                          lqr_r=float(p["lqr.r"]), options=options,
                                          lqr_actuator_model=str(p["lqr.actuator_model"])).law

    def state_callback(self, data: bytes) -> None:
        head, x, f_delivered = wire.control_view(data)
        steptrace.mark("state", head[3])
        with self._lock:
            self._answer(head, x, f_delivered)

    def _answer(self, head: tuple[int, int, int, int], x: np.ndarray, f_delivered: np.ndarray) -> None:
        step = head[3]
        if self._episode is None or head[2] != self._episode:
            return
        K = self._law.K if self._law is not None else None
        if K is not None and K.shape[2] > x.size:  # the LQR designed on the lag: u = -K [x; F delivered]
            x = np.concatenate([x, f_delivered])
        if not all(map(math.isfinite, x.tolist())):
            self.warn_throttled("x", f"dropping state {step} with a non-finite value")
            return
        if step % self._every:
            return  # the plant holds the last command until the next update
        if self._law is None:
            return  # passive: no actuator, nothing to command
        f, sat = clip_forces(self._law.force(x[None]), self._limit)
        self._f, self._sat = f[0], bool(sat[0])
        cmd = self._command.answer(head, self._f, self._sat)  # the state's stamp, episode and step
        steptrace.mark("publish", step)
        self._pub.publish(cmd)
        steptrace.mark("sent", step)
        if step + self._every > self._n_steps:  # the episode's last command
            flush(self, [(self._pub, TOPIC_COMMAND)], float(self.get_parameter("flush_timeout").value),
                  f"episode {self._episode}: ")


def _preload_lqr() -> None:
    with contextlib.suppress(Exception):  # the reset reports a missing solver with its own words
        import control  # noqa: F401 - warms the import for lqr_mod.lqr_gain


#: the background import of python-control (started by the node)
_PRELOAD = threading.Thread(target=_preload_lqr, name="preload_lqr", daemon=True)


def main(args: list[str] | None = None) -> int:
    code = run_node(ControllerNode, SPECS, NODE, args)
    if _PRELOAD.is_alive():
        # stopped while python-control is still being imported: a thread inside an extension module's import
        # aborted the interpreter's finalisation ('terminate called without an active exception'), and waiting
        # for the import would take the stop past its 2 s; so the process ends here, its output flushed
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code
