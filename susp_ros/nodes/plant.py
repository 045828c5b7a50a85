"""``plant`` node: integrates the 8-DOF full car, owns the simulation clock, serves ``/run_episode``: an adapter
(a ros2_control controller's ``update()``) around :class:`susp_ros.episode.LockstepEpisode`, the protocol: messages,
replies and ticks become its events, its actions publishes and results; every accepted goal gets one, also on SIGINT.

With an element of the nonlinear car on (``vehicle.<option>``: lift-off, stops, curves, the actuator's lag and rate
limit; latched at the next episode) it steps the core's compiled nonlinear car one plant step at a time, publishes the
elements' forces with each state and sends the elements to the other nodes in the reset request's ``car``.
"""
from __future__ import annotations

import signal
import time
from typing import Any

import scipy.linalg  # noqa: F401 - discretize() needs it at every reset: load it at start-up
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from susp_interfaces.action import RunEpisode
from susp_interfaces.msg import ActuatorCommand, EpisodeResult, RoadInput, VehicleState
from susp_interfaces.srv import ResetEpisode

from .. import episode, topics
from ..dds import MatchWait, flush
from . import steptrace, wire
from .base import SuspNode
from .convert import design_to_msg, failed_result, options_to_msg, stamp, vehicle_to_msg
from .lane import Lane
from .params import ParamSpec, node_specs
from .qos import clock_qos, lockstep_qos, result_qos
from .runner import run_node

NODE = "plant"
SPECS: list[ParamSpec] = node_specs("plant")


class PlantNode(SuspNode):
    """Integrates the plant; serves the episode action; publishes /clock and the state."""

    def __init__(self) -> None:
        super().__init__(NODE, SPECS)
        depth, p_rate = int(self.get_parameter("qos_depth").value), self.get_parameter("rate").value
        self.lane = Lane(self)
        self._lock = self.lane.lock  # held by every call of the machine (lane thread and executor)
        self._pub_clock = self.create_publisher(ClockMsg, topics.TOPIC_CLOCK, clock_qos(depth))
        self._pub_state = self.create_publisher(VehicleState, topics.TOPIC_STATE, lockstep_qos(depth))
        self._pubs = [(self._pub_state, topics.TOPIC_STATE), (self._pub_clock, topics.TOPIC_CLOCK)]
        self._state = wire.StateWriter()  # the state's bytes (publish takes them as they are)
        self.lane.subscribe(RoadInput, topics.TOPIC_ROAD, lambda data: self._event(
            "road_sample", *wire.road_sample(data)), lockstep_qos(depth), raw=True)
        self.lane.subscribe(ActuatorCommand, topics.TOPIC_COMMAND, self.command_callback, lockstep_qos(depth), raw=True)
        self.create_subscription(EpisodeResult, topics.TOPIC_RESULT, self.result_callback, result_qos())
        self._reset_clients = {n: self.create_client(ResetEpisode, topics.reset_service_name(n))
                               for n in self.get_parameter("reset_nodes").value}
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self.tick_callback, clock=self._steady)
        self._stop_gc = self.create_guard_condition(self.stop_callback)
        self._goal: Any = None  # the goal handle being executed
        self._ep: Any = None  # its episode.LockstepEpisode
        self._id, self._outcome, self._wake = 0, None, Future()  # its id, Fail or Done, the coroutine's wake
        self._stopping: str | None = None
        self._matching: Any = None  # a MatchWait while the episode waits for its readers
        self._pace: Any = None
        self._server = ActionServer(self, RunEpisode, topics.EPISODE_ACTION, self.execute_callback,
                                    goal_callback=self.goal_callback, cancel_callback=lambda _g: CancelResponse.ACCEPT)
        self.lane.start()
        steptrace.start(NODE)
        self.get_logger().info(f"plant ready: action {topics.EPISODE_ACTION}, rate {p_rate} Hz")

    def goal_callback(self, goal: RunEpisode.Goal) -> GoalResponse:
        why = ("an episode is running" if self._goal is not None else "the plant is stopping" if self._stopping
               else episode.goal_error(goal.duration))
        if why:
            self.get_logger().warning(f"rejecting episode goal {goal.episode_id}: {why}")
            return GoalResponse.REJECT
        self._goal = goal  # a result is owed from now on (the handle replaces the request when it executes)
        return GoalResponse.ACCEPT

    async def execute_callback(self, goal_handle: Any) -> RunEpisode.Result:
        self._goal = goal_handle
        try:
            return await self._execute(goal_handle)
        finally:  # the goal is answered (also if this raised: rclpy aborts it); a stopping node then ends
            with self._lock:
                self._goal, self._ep, self._matching, pace, self._pace = None, None, None, self._pace, None
                if pace is not None:
                    self.destroy_timer(pace)
            if self._stopping:  # the result goes out in the executor's next turns
                self.create_timer(0.1, self.context.try_shutdown, clock=self._steady)

    async def _execute(self, goal_handle: Any) -> RunEpisode.Result:
        p, design, result = self.snapshot(), self.design(), RunEpisode.Result()
        s = episode.EpisodeSettings.from_params(p, goal_handle.request.episode_id, goal_handle.request.duration,
                                                tuple(self._reset_clients))
        try:
            vehicle, options = self.vehicle(), self.car_options()
            plant = episode.build_plant(vehicle, design, s.rate, s.mode, s.duration, options)
        except Exception as exc:  # noqa: BLE001 - bad parameters end this episode only
            out: Any = episode.Fail(f"model could not be built: {exc}", 0, 0.0)
        else:
            self._req = ResetEpisode.Request(episode_id=s.episode_id, duration=s.duration, plant_rate=s.rate,
                                             mode=s.mode, design=design_to_msg(design), vehicle=vehicle_to_msg(vehicle),
                                             car=options_to_msg(options))
            ep = episode.LockstepEpisode(plant, s)
            with self._lock:  # the episode exists (and buffers its inputs) before the other nodes reset
                self._ep, self._id, self._outcome, self._wake = ep, s.episode_id, None, Future()
                self._write(ep.begin(time.monotonic()))
                if self._stopping:  # a signal between the goal's acceptance and its execution
                    self._write(ep.shutdown(self._stopping, time.monotonic()))
            await self._wake
            out = self._outcome
        done = isinstance(out, episode.Done)
        result.result = out.result if done else failed_result(out.reason, s.mode, design, s.episode_id, out.t_end,
                                                              s.duration, out.steps)
        (goal_handle.succeed if done else goal_handle.canceled if goal_handle.is_cancel_requested
         else goal_handle.abort)()
        return result

    def _write(self, actions: list[Any]) -> None:
        """Carry out the machine's actions in order (holding the lock)."""
        for a in actions:
            if isinstance(a, episode.PublishState):
                steptrace.mark("fill", a.step)
                msg = self._state(self._id, a.step, a.t, a.y, a.x, a.element_force)
                steptrace.mark("publish", a.step)
                self._pub_state.publish(msg)
                steptrace.mark("sent", a.step)
            elif isinstance(a, episode.PublishClock):
                self._pub_clock.publish(ClockMsg(clock=stamp(a.t)))
            elif isinstance(a, episode.PublishFeedback):
                self._goal.publish_feedback(RunEpisode.Feedback(progress=a.progress, sim_time=a.sim_time, step=a.step))
            elif isinstance(a, episode.CallReset):
                self._call_reset(a.node)
            elif isinstance(a, episode.AwaitReaders):  # a subscriber that joined just before gets every sample
                self._matching = MatchWait(self, self._pubs, 3.0)
                self._readers()
            elif isinstance(a, episode.Warn):
                self.warn_throttled(a.key, a.text)
            elif isinstance(a, episode.StepsDone):  # every matched reader has the episode before it is done
                flush(self, self._pubs, float(self.get_parameter("flush_timeout").value), f"episode {self._id}: ")
                self._write(self._ep.flushed(time.monotonic()))
            else:  # Fail or Done: the goal's coroutine goes on
                if isinstance(a, episode.Fail):
                    self.get_logger().error(f"episode {self._id} failed: {a.reason}")
                self._outcome = a
                self._wake.set_result(True)  # the machine ends an episode once

    def _call_reset(self, node: str) -> None:
        ep, client = self._ep, self._reset_clients[node]
        if not client.service_is_ready():
            self._write(ep.reset_unavailable(node, time.monotonic()))
            return

        def answered(f: Any) -> None:  # a ResetReply; to this episode only
            if f.exception() is None:
                self._event("reset_answered", node, f.result(), ep=ep)

        client.call_async(self._req).add_done_callback(answered)

    def command_callback(self, data: bytes) -> None:  # its bytes (wire): no Python message per step
        steptrace.mark("command", (c := wire.command(data))[1])
        self._event("command", *c)

    def result_callback(self, msg: Any) -> None:
        self._event("result", int(msg.episode_id), msg)

    def _event(self, name: str, *args: Any, ep: Any = None) -> None:
        with self._lock:
            if self._ep is not None and ep in (None, self._ep):
                self._write(getattr(self._ep, name)(*args, time.monotonic()))

    def _readers(self) -> None:  # step 0 once the publishers matched (looked at again at every tick, <= 3 s)
        if self._matching is None or self._matching.pending():
            return
        self._matching = None
        if self._ep.s.realtime:
            self._pace = self.create_timer(0.002, self.tick_callback, clock=self._steady)
        self._write(self._ep.readers_ready(time.monotonic()))

    def tick_callback(self) -> None:
        with self._lock:
            self._readers()
        self._event("cancel" if getattr(self._goal, "is_cancel_requested", False) else "tick")  # a handle's

    def drain_on_stop(self, signum: int) -> bool:
        """SIGINT / SIGTERM (node runner): True while a goal runs; it ends aborted, then the node (<= 2 s)."""
        if self._goal is not None:
            self._stopping = self._stopping or f"the plant was stopped by {signal.Signals(signum).name} mid-episode"
            self._stop_gc.trigger()  # the machine is called from the executor, never from inside the signal handler
        return self._goal is not None

    def stop_callback(self) -> None:
        self._event("shutdown", self._stopping)
        self.create_timer(2.0, self.context.try_shutdown, clock=self._steady)  # bounded, whatever the episode does


def main(args: list[str] | None = None) -> int:
    return run_node(PlantNode, SPECS, NODE, args)
