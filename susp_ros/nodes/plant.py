"""``plant`` node: integrates the 8-DOF full car and owns the simulation clock.

Episode protocol (served here, action ``/run_episode``, type
``susp_interfaces/action/RunEpisode``):

1. A goal (episode id, duration) arrives.  The plant latches its parameters
   (design, vehicle, mode, rate) and calls ``/<node>/reset_episode`` of
   ``road_profile``, ``controller`` (active mode) and ``iso_metrics`` with the
   episode id, duration, plant rate, mode and design.  A node that does not
   answer within ``reset_timeout`` fails the episode with a reason.
2. Step loop, for k = 0..N (N = duration * rate):
   publish ``/clock`` = t_k; once the road sample k has arrived (and, for
   k > 0 in active mode, the actuator command answering state k-1), compute
   x_k exactly (first-order hold on the road, zero-order hold on the force),
   publish ``/vehicle_state`` k.  In lockstep mode nothing advances without
   its inputs, so the episode is deterministic whatever the speed of the other
   processes; with ``realtime`` the clock is paced at ``rate_factor`` x wall time.
3. After state N the ``iso_metrics`` node publishes the episode's
   ``/episode_result``; the plant returns it as the action result.
   A missing road sample / command / result within its timeout ends the episode
   with a failed result saying why (the plant never hangs).
"""
from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
import scipy.linalg  # noqa: F401 - discretize() needs it at every reset: load it at start-up
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from susp_interfaces.action import RunEpisode
from susp_interfaces.msg import ActuatorCommand, EpisodeResult, RoadInput, VehicleState
from susp_interfaces.srv import ResetEpisode

from ..core.discretize import discretize_model
from ..core.metrics import backward_jerk
from ..core.model import OUT, build_model, output_matrices, outputs
from ..core.simulate import Stepper
from ..dds import POLL, MatchWait, flush
from ..topics import (
    EPISODE_ACTION,
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_RESULT,
    TOPIC_ROAD,
    TOPIC_STATE,
    reset_service_name,
)
from .base import SuspNode
from .convert import design_to_msg, failed_result, fill_state, stamp, vehicle_to_msg
from .lane import Lane
from .params import ParamSpec, node_specs
from .qos import clock_qos, lockstep_qos, result_qos
from .runner import run_node

NODE = "plant"
_ACC = [OUT["seat_acc"], OUT["body_acc"]]
_JERK = [OUT["seat_jerk"], OUT["body_jerk"]]
SPECS: list[ParamSpec] = node_specs("plant")


@dataclass
class _Episode:
    id: int
    mode: str
    n_steps: int
    rate: float
    dt: float
    stepper: Stepper
    cx: np.ndarray
    dq: np.ndarray
    df: np.ndarray
    design: Any
    duration: float
    feedback_every: int
    clock_every: int
    k: int = 0
    road: dict[int, np.ndarray] = field(default_factory=dict)
    cmd: dict[int, np.ndarray] = field(default_factory=dict)
    q_prev: np.ndarray | None = None
    f_prev: np.ndarray = field(default_factory=lambda: np.zeros(4))
    last_progress: float = field(default_factory=time.monotonic)
    wall0: float = field(default_factory=time.monotonic)
    done: Future = field(default_factory=Future)
    failure: str | None = None
    started: bool = False
    command_every: int = 1
    acc_prev: np.ndarray = field(default_factory=lambda: np.zeros(2))


_F = TypeVar("_F", bound=Callable[..., Any])


def _locked(method: _F) -> _F:
    """The method run holding the node's lock (the lockstep lane's re-entrant lock)."""
    @functools.wraps(method)
    def run(self: PlantNode, *args: Any) -> Any:
        with self._lock:
            return method(self, *args)
    return run  # type: ignore[return-value]


class PlantNode(SuspNode):
    """Integrates the plant; serves the episode action; publishes /clock and the state."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        depth = int(self.get_parameter("qos_depth").value)
        self.lane = Lane(self)
        self._lock = self.lane.lock
        self._pub_clock = self.create_publisher(ClockMsg, TOPIC_CLOCK, clock_qos(depth))
        self._pub_state = self.create_publisher(VehicleState, TOPIC_STATE, lockstep_qos(depth))
        self.lane.subscribe(RoadInput, TOPIC_ROAD, self.road_callback, lockstep_qos(depth))
        self.lane.subscribe(ActuatorCommand, TOPIC_COMMAND, self.command_callback, lockstep_qos(depth))
        self.create_subscription(EpisodeResult, TOPIC_RESULT, self.result_callback, result_qos())
        self._reset_clients = {n: self.create_client(ResetEpisode, reset_service_name(n))
                               for n in self.get_parameter("reset_nodes").value}
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watchdog = self.create_timer(0.05, self.watchdog_callback, clock=self._steady)
        self._pace = None
        self._ep: _Episode | None = None
        self._results: dict[int, EpisodeResult] = {}
        self._result_waiters: dict[int, Future] = {}
        self._server = ActionServer(self, RunEpisode, EPISODE_ACTION, execute_callback=self.execute_callback,
                                    goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
                                    )
        self.lane.start()
        self.get_logger().info(f"plant ready: action {EPISODE_ACTION}, rate {self.get_parameter('rate').value} Hz")

    # ------------------------------------------------------------------ action
    def goal_callback(self, goal: RunEpisode.Goal) -> GoalResponse:
        if self._ep is not None:
            self.get_logger().warning("rejecting episode goal: an episode is running")
            return GoalResponse.REJECT
        if not (goal.duration >= 0 and np.isfinite(goal.duration)):
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def cancel_callback(self, _goal: Any) -> CancelResponse:
        return CancelResponse.ACCEPT

    async def execute_callback(self, goal_handle: Any) -> RunEpisode.Result:
        goal = goal_handle.request
        p = self.snapshot()
        duration = float(goal.duration) or float(p["duration"])
        rate = float(p["rate"])
        design = self.design()
        mode = str(p["mode"])
        n_steps = int(round(duration * rate))
        ep_id = int(goal.episode_id)
        result = RunEpisode.Result()
        try:
            vehicle = self.vehicle()
            model = build_model(vehicle, [design])
            disc = discretize_model(model, 1.0 / rate)  # road-rate input too (tyre damping)
            cx, dq, df = output_matrices(model)
        except Exception as exc:  # noqa: BLE001 - bad parameters end this episode only
            result.result = failed_result(f"model could not be built: {exc}", mode, design, ep_id, 0.0, duration, 0)
            goal_handle.abort()
            return result
        # the episode exists (and buffers its inputs) before the other nodes reset
        ep = _Episode(id=ep_id, mode=mode, n_steps=n_steps, rate=rate, dt=1.0 / rate, stepper=Stepper(disc),
                      cx=cx[0], dq=dq[0], df=df[0], design=design, duration=duration,
                      feedback_every=max(1, int(round(float(p["feedback_period"]) * rate))),
                      clock_every=max(1, int(round(float(p["clock_period"]) * rate))))
        self._ep = ep
        self._goal_handle = goal_handle
        self._results.pop(ep_id, None)
        reason = await self._reset_all(ep_id, duration, rate, mode, design, vehicle)
        if reason:
            self._ep = None
            result.result = failed_result(reason, mode, design, ep_id, 0.0, duration, 0)
            goal_handle.abort()
            return result
        # a subscriber that joined just before the episode (recorder, topic echo) gets every sample
        matching = MatchWait(self, [(self._pub_state, TOPIC_STATE), (self._pub_clock, TOPIC_CLOCK)], 3.0)
        while matching.pending():
            await self._sleep(POLL)
        ep.started = True
        ep.last_progress = ep.wall0 = time.monotonic()
        if bool(p["realtime"]):
            self._pace = self.create_timer(0.002, self.advance, clock=self._steady)
        self._publish_clock(0.0)
        self.advance()
        await ep.done
        if self._pace is not None:
            self.destroy_timer(self._pace)
            self._pace = None
        # every matched reader (recorder, topic echo) has the episode before it is reported done
        flush(self, [(self._pub_state, TOPIC_STATE), (self._pub_clock, TOPIC_CLOCK)],
              float(self.get_parameter("flush_timeout").value), f"episode {ep_id}: ")
        self._ep = None
        if ep.failure is not None:
            result.result = failed_result(ep.failure, mode, design, ep_id, ep.k * ep.dt, duration, ep.k)
            if goal_handle.is_cancel_requested:
                goal_handle.canceled()
            else:
                goal_handle.abort()
            return result
        res = await self._wait_result(ep_id, float(p["result_timeout"]))
        if res is None:
            result.result = failed_result(
                f"no /episode_result for episode {ep_id} from iso_metrics within {p['result_timeout']} s",
                mode, design, ep_id, n_steps * ep.dt, duration, n_steps)
            goal_handle.abort()
            return result
        result.result = res
        goal_handle.succeed()
        return result

    async def _reset_all(self, ep_id: int, duration: float, rate: float, mode: str, design: Any,
                         vehicle: Any) -> str | None:
        timeout = float(self.get_parameter("reset_timeout").value)
        req = ResetEpisode.Request(episode_id=ep_id, duration=duration, plant_rate=rate, mode=mode,
                                   design=design_to_msg(design), vehicle=vehicle_to_msg(vehicle))
        for name, client in self._reset_clients.items():
            if name == "controller" and mode == "passive" and not client.service_is_ready():
                continue  # passive episodes need no controller
            t0 = time.monotonic()
            while not client.service_is_ready():
                if time.monotonic() - t0 > timeout:
                    return f"node {name!r} is not running (no service {reset_service_name(name)} within {timeout} s)"
                await self._sleep(0.05)
            for _attempt in range(3):  # a reset is idempotent; a first response can be lost while DDS matches
                fut = client.call_async(req)
                ok = await self._wait_future(fut, timeout / 3)
                if ok:
                    break
            if not ok:
                return f"node {name!r} did not answer its reset within {timeout} s"
            resp = fut.result()
            if not resp.success:
                return f"node {name!r} refused the reset: {resp.message}"
            if name == "controller" and self._ep is not None:
                self._ep.command_every = max(1, int(resp.command_every))
        return None

    async def _sleep(self, sec: float) -> None:
        fut: Future = Future()
        await self._gate(fut, sec)

    async def _gate(self, fut: Future, timeout: float) -> bool:
        """Await ``fut`` for at most ``timeout`` wall seconds; True if it completed."""
        gate: Future = Future()
        fut.add_done_callback(lambda _f: gate.done() or gate.set_result(True))
        timer = self.create_timer(timeout, lambda: gate.done() or gate.set_result(False), clock=self._steady)
        try:
            return bool(await gate) and fut.done()
        finally:
            self.destroy_timer(timer)

    async def _wait_future(self, fut: Future, timeout: float) -> bool:
        return await self._gate(fut, timeout)

    async def _wait_result(self, ep_id: int, timeout: float) -> EpisodeResult | None:
        if ep_id not in self._results:
            waiter: Future = Future()
            self._result_waiters[ep_id] = waiter
            await self._gate(waiter, timeout)
            self._result_waiters.pop(ep_id, None)
        return self._results.pop(ep_id, None)

    # ---------------------------------------------------------------- inputs
    @_locked
    def road_callback(self, msg: RoadInput) -> None:
        got = self._input(msg, msg.elevation, "road sample", "elevation")
        if got is not None:
            got[0].road[int(msg.step)] = got[1]
        self.advance()

    @_locked
    def command_callback(self, msg: ActuatorCommand) -> None:
        got = self._input(msg, msg.force, "actuator command", "force")
        if got is not None and got[0].mode == "active":
            got[0].cmd[int(msg.step)] = got[1]
            self.advance()

    def _input(self, msg: Any, values: Any, what: str, quantity: str) -> tuple[_Episode, np.ndarray] | None:
        """The current episode and a message's values, or None: another episode's, or a non-finite value (logged)."""
        ep = self._ep
        if ep is None or msg.episode_id != ep.id:
            return None
        v = np.array(values, dtype=float)
        if not np.all(np.isfinite(v)):
            self.warn_throttled(what, f"dropping {what} {msg.step} with a non-finite {quantity}")
            return None
        return ep, v

    def result_callback(self, msg: EpisodeResult) -> None:
        self._results[int(msg.episode_id)] = msg
        w = self._result_waiters.get(int(msg.episode_id))
        if w is not None and not w.done():
            w.set_result(True)
        while len(self._results) > 100:
            self._results.pop(next(iter(self._results)))

    # ------------------------------------------------------------------ loop
    def _running(self) -> _Episode | None:
        """The episode being stepped, None before it starts and once it is done."""
        ep = self._ep
        return ep if ep is not None and ep.started and not ep.done.done() else None

    @_locked
    def advance(self) -> None:
        """Integrate and publish every step whose inputs are available."""
        ep = self._running()
        if ep is None:
            return
        lockstep = bool(self.get_parameter("lockstep").value)
        realtime = self._pace is not None
        factor = float(self.get_parameter("rate_factor").value)
        while ep.k <= ep.n_steps:
            k = ep.k
            if realtime and k * ep.dt > (time.monotonic() - ep.wall0) * factor:
                return
            q = ep.road.get(k)
            if q is None:
                if lockstep or ep.q_prev is None:
                    return
                q = ep.q_prev
            if k > 0 and not self._integrate(ep, k, q, lockstep):
                return
            x = ep.stepper.x[0]
            if not np.all(np.isfinite(x)):
                self._fail(ep, f"the response diverged at step {k} (non-finite state)")
                return
            ep.q_prev = q
            self._publish_step(ep, k, x, q)
            ep.k += 1
            if ep.k > ep.n_steps:
                ep.done.set_result(True)
                return
            if ep.k % ep.clock_every == 0:
                self._publish_clock(ep.k * ep.dt)

    def _integrate(self, ep: _Episode, k: int, q: np.ndarray, lockstep: bool) -> bool:
        """Step the plant from k - 1 to k (active: with the command of step k - 1, else the last one when not
        lockstep); False, having done nothing, while a lockstep command has not arrived."""
        if ep.mode == "active" and (k - 1) % ep.command_every == 0:
            f = ep.cmd.pop(k - 1, None)
            if f is None:
                if lockstep:
                    return False
                f = ep.f_prev
            ep.f_prev = f
        ep.stepper.step(ep.q_prev, q, ep.f_prev)
        ep.road.pop(k - 1, None)
        return True

    def _publish_step(self, ep: _Episode, k: int, x: np.ndarray, q: np.ndarray) -> None:
        """Publish the state of step k (outputs, jerk) and, every ``feedback_every`` steps, the goal's feedback."""
        y = outputs(ep.cx, ep.dq, ep.df, x, q, ep.f_prev)
        acc = y[_ACC]
        y[_JERK] = backward_jerk(acc[:, None], ep.rate, ep.acc_prev if k > 0 else None)[:, 0]
        ep.acc_prev = acc
        t = k * ep.dt
        msg = VehicleState()
        msg.header.stamp = stamp(t)
        msg.header.frame_id = "base_link"
        msg.episode_id = ep.id
        msg.step = k
        self._pub_state.publish(fill_state(msg, y, x))
        ep.last_progress = time.monotonic()
        if k % ep.feedback_every == 0 or k == ep.n_steps:
            fb = RunEpisode.Feedback(progress=k / max(ep.n_steps, 1), sim_time=t, step=k)
            self._goal_handle.publish_feedback(fb)

    def _publish_clock(self, t: float) -> None:
        self._pub_clock.publish(ClockMsg(clock=stamp(t)))

    @_locked
    def _fail(self, ep: _Episode, reason: str) -> None:
        if not ep.done.done():
            ep.failure = reason
            self.get_logger().error(f"episode {ep.id} failed: {reason}")
            ep.done.set_result(False)

    @_locked
    def watchdog_callback(self) -> None:
        ep = self._running()
        if ep is None:
            return
        if self._goal_handle.is_cancel_requested:
            self._fail(ep, "cancelled by the client")
            return
        if self._pace is not None:
            return  # realtime pacing: the loop waits on wall time by design
        timeout = float(self.get_parameter("input_timeout").value)
        if time.monotonic() - ep.last_progress > timeout:
            k = ep.k
            if k not in ep.road:
                what = f"road sample {k} from road_profile"
            else:
                what = f"actuator command for step {k - 1} from the controller (dead or not answering?)"
            self._fail(ep, f"no {what} within {timeout} s")


def main(args: list[str] | None = None) -> int:
    return run_node(PlantNode, SPECS, NODE, args)


