"""The plant's lockstep episode as a state machine: events in, actions out, time injected, no ROS.

The ``plant`` node (:mod:`susp_ros.nodes.plant`) turns each message, service
answer and timer tick into one call of :class:`LockstepEpisode` and each
returned action into a publish or the action's result; this module knows
nothing of rclpy, so every rule of the protocol is unit-tested with plain calls
(``tests/episode/test_lockstep.py``).

Protocol of one episode (phases of :class:`Phase`):

1. ``RESET``: the nodes of ``reset_nodes`` are reset one after the other
   (:class:`CallReset`; the node answers :meth:`~LockstepEpisode.reset_answered`
   or, when its service is not there, :meth:`~LockstepEpisode.reset_unavailable`).
   A node whose service does not appear within ``reset_timeout`` is "not
   running"; a reset is idempotent, so an unanswered one is sent again, three
   times in all, ``reset_timeout / 3`` apart; a refused one fails the episode.
   A passive episode skips a controller that is not running.  The controller's
   answer says how many plant steps it holds a command (``command_every``).
2. ``READERS``: the node waits until its publishers matched the subscribers the
   graph shows (:class:`AwaitReaders`, answered by :meth:`~LockstepEpisode.readers_ready`).
3. ``RUN``, for k = 0..N (N = duration * rate): once the road sample k has
   arrived (and, for k > 0 in active mode every ``command_every`` steps, the
   command answering state k-1) the state x_k is integrated exactly by the plant
   stepper and published with its outputs (:class:`PublishState`), with
   :class:`PublishClock` every ``clock_period`` (and, at a tick that finds the
   road sample k missing, at step k: a road whose lookahead is shorter than the
   clock period is not left waiting for the clock) and :class:`PublishFeedback`
   every ``feedback_period``.  In lockstep mode nothing advances without its
   inputs; otherwise a missing input is held; with ``realtime`` the steps are
   paced at ``rate_factor`` x wall time by the ticks.  A missing input for
   ``input_timeout`` wall seconds, a non-finite state, a cancel or a shutdown
   fails the episode (:class:`Fail`); a non-finite input is dropped with a
   :class:`Warn`.
4. ``FLUSH`` after state N (:class:`StepsDone`: the node lets its readers
   acknowledge everything, then calls :meth:`~LockstepEpisode.flushed`), and
   ``RESULT``: the episode's result (:meth:`~LockstepEpisode.result`, from
   iso_metrics) ends it with :class:`Done`, or ``result_timeout`` with :class:`Fail`.

Every event takes ``now``, a monotonic wall time in seconds, and returns the
list of actions to carry out in order; after :class:`Fail` or :class:`Done`
(phase ``OVER``) every event returns nothing.
"""
from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..core.metrics import backward_jerk
from ..core.model import OUT, outputs
from ..core.nonlinear import CarOptions, CarStepper, corrected_outputs
from ..core.params import Design, Vehicle
from ..core.plan import EpisodePlan
from ..core.simulate import Stepper
from ..topics import reset_service_name

__all__ = ["Phase", "EpisodeSettings", "ResetReply", "ResetAnswer", "PlantStepper", "LockstepPlant",
           "NonlinearLockstepPlant", "build_plant",
           "LockstepEpisode",
           "CallReset", "AwaitReaders", "PublishClock", "PublishState", "PublishFeedback", "Warn", "StepsDone",
           "Fail", "Done", "CONTROLLER", "goal_error"]

#: the node whose reset answer carries ``command_every`` (and which a passive episode may do without)
CONTROLLER = "controller"
_ACC = np.array([OUT["seat_acc"], OUT["body_acc"]])
_JERK = np.array([OUT["seat_jerk"], OUT["body_jerk"]])


class Phase(enum.Enum):
    RESET = "reset"
    READERS = "readers"
    RUN = "run"
    FLUSH = "flush"
    RESULT = "result"
    OVER = "over"


# ------------------------------------------------------------------- events
class ResetReply(Protocol):
    """What the machine reads of a node's answer to its reset (``susp_interfaces/srv/ResetEpisode``'s response)."""

    success: bool
    message: str
    command_every: int


@dataclass(frozen=True)
class ResetAnswer:
    """A :class:`ResetReply` in plain Python."""

    success: bool
    message: str = ""
    command_every: int = 0  #: controller only: plant steps between two actuator commands [-]


# ------------------------------------------------------------------ actions
@dataclass(frozen=True)
class CallReset:
    """Call the reset service of ``node`` (answer with ``reset_answered`` or ``reset_unavailable``)."""

    node: str


@dataclass(frozen=True)
class AwaitReaders:
    """Every node reset: wait until the publishers matched their subscribers, then call ``readers_ready``."""


@dataclass(frozen=True)
class PublishClock:
    t: float  #: sim time [s]


@dataclass(frozen=True)
class PublishState:
    """State ``x`` (16,) of step ``step`` at sim time ``t`` with its outputs ``y`` (model.OUTPUT_NAMES order) and
    the suspension elements' forces ``element_force`` (4,) (N; zero for the linear car)."""

    step: int
    t: float
    x: np.ndarray
    y: np.ndarray
    element_force: np.ndarray = field(default_factory=lambda: np.zeros(4))


@dataclass(frozen=True)
class PublishFeedback:
    progress: float  #: fraction of the steps published [-]
    sim_time: float  #: [s]
    step: int


@dataclass(frozen=True)
class Warn:
    """Log ``text`` (throttled per ``key``): an input was dropped."""

    key: str
    text: str


@dataclass(frozen=True)
class StepsDone:
    """State N published: let every reader acknowledge the episode, then call ``flushed``."""

    steps: int


@dataclass(frozen=True)
class Fail:
    """The episode ended without a result, for ``reason``, after ``steps`` steps (sim time ``t_end``)."""

    reason: str
    steps: int
    t_end: float
    cancelled: bool = False


@dataclass(frozen=True)
class Done:
    """The episode ended with ``result`` (whatever :meth:`LockstepEpisode.result` was given)."""

    result: Any


Action = CallReset | AwaitReaders | PublishClock | PublishState | PublishFeedback | Warn | StepsDone | Fail | Done


# ------------------------------------------------------------------- plant
class PlantStepper(Protocol):
    """What the machine integrates through: a state, one step, the output equation, the elements' forces.

    ``outputs(x, q, f)`` is the output vector of the current state ``x`` over road ``q`` with the commanded
    force ``f`` held over the last step (the actuator's force rows are the force it delivered), and
    ``element_force()`` the suspension elements' forces at the current state (zero for the linear car).
    """

    @property
    def x(self) -> np.ndarray: ...

    def step(self, q_k: np.ndarray, q_k1: np.ndarray, f_k: np.ndarray) -> None: ...

    def outputs(self, x: np.ndarray, q: np.ndarray, f: np.ndarray) -> np.ndarray: ...

    def element_force(self) -> np.ndarray: ...


@dataclass
class LockstepPlant:
    """One design's discretised car: :class:`~susp_ros.core.simulate.Stepper` and its output rows."""

    stepper: Stepper
    cx: np.ndarray  #: (n_out, 16)
    dq: np.ndarray  #: (n_out, 4)
    df: np.ndarray  #: (n_out, 4)

    @property
    def x(self) -> np.ndarray:
        """The state (16,) at the last step."""
        return self.stepper.x[0]

    def step(self, q_k: np.ndarray, q_k1: np.ndarray, f_k: np.ndarray) -> None:
        self.stepper.step(q_k, q_k1, f_k)

    def outputs(self, x: np.ndarray, q: np.ndarray, f: np.ndarray) -> np.ndarray:
        return outputs(self.cx, self.dq, self.df, x, q, f)

    def element_force(self) -> np.ndarray:
        return np.zeros(4)


_FORCE_ROWS = np.array([OUT[f"force_{i}"] for i in range(1, 5)])


@dataclass
class NonlinearLockstepPlant:
    """One design's nonlinear car (an element of :class:`~susp_ros.core.nonlinear.CarOptions` on): the compiled
    stepper :class:`~susp_ros.core.nonlinear.CarStepper`, one plant step per :meth:`step`, and the output rows
    with the elements' forces (:func:`~susp_ros.core.nonlinear.corrected_outputs`)."""

    stepper: CarStepper
    cx: np.ndarray  #: (n_out, 16)
    dq: np.ndarray  #: (n_out, 4)
    df: np.ndarray  #: (n_out, 4)

    @property
    def x(self) -> np.ndarray:
        """The state (16,) at the last step (a copy: the stepper's state moves on)."""
        return self.stepper.x[0].copy()

    def step(self, q_k: np.ndarray, q_k1: np.ndarray, f_k: np.ndarray) -> None:
        self.stepper.step(q_k, q_k1, f_k)

    def outputs(self, x: np.ndarray, q: np.ndarray, f: np.ndarray) -> np.ndarray:
        """The outputs with the delivered force (the actuator's lag, when on, stands between ``f`` and it)."""
        F = self.stepper.force[0]
        fc = self.element_force()
        return corrected_outputs(self.cx[None], self.dq[None], self.df[None], _FORCE_ROWS, x[None, :, None],
                                 q[:, None], F[None, :, None], fc[None, :, None])[0, :, 0]

    def element_force(self) -> np.ndarray:
        return self.stepper.element_forces()[0].copy()


def build_plant(vehicle: Vehicle, design: Design, rate: float, mode: str = "passive",
                duration: float = 10.0, options: CarOptions | None = None,
                ) -> LockstepPlant | NonlinearLockstepPlant:
    """The plant of one episode: the plan of ``design`` on ``vehicle`` at ``rate`` [Hz]
    (:meth:`~susp_ros.core.plan.EpisodePlan.for_plant`: discretised with the road-rate input, tyre
    damping, and the output rows), with the nonlinear car's ``options`` (default: every element off, the
    linear stepper).  The one place the lockstep episode builds its model."""
    plan = EpisodePlan.for_plant(vehicle, design, mode, rate, duration, options=options)
    cx, dq, df = plan.output_rows()
    if not plan.options.linear:
        return NonlinearLockstepPlant(stepper=CarStepper(plan.car, plan.n_steps), cx=cx[0], dq=dq[0], df=df[0])
    return LockstepPlant(stepper=plan.stepper(), cx=cx[0], dq=dq[0], df=df[0])


# ----------------------------------------------------------------- settings
@dataclass(frozen=True)
class EpisodeSettings:
    """The plant's parameters latched at the start of an episode (units as the node's parameters)."""

    episode_id: int
    duration: float  #: [s]
    rate: float  #: plant rate [Hz]
    mode: str = "passive"  #: "passive" or "active"
    lockstep: bool = True
    realtime: bool = False
    rate_factor: float = 1.0  #: sim seconds per wall second in realtime mode [-]
    input_timeout: float = 5.0  #: [s]
    reset_timeout: float = 10.0  #: [s]
    result_timeout: float = 20.0  #: [s]
    clock_period: float = 0.1  #: [s]
    feedback_period: float = 0.1  #: [s]
    reset_nodes: Sequence[str] = ("road_profile", CONTROLLER, "iso_metrics")

    @property
    def n_steps(self) -> int:
        return int(round(self.duration * self.rate))

    @classmethod
    def from_params(cls, p: Mapping[str, Any], episode_id: int, duration: float,
                    reset_nodes: Sequence[str]) -> EpisodeSettings:
        """The settings from the plant's parameter values by name; ``duration`` 0: the ``duration`` parameter."""
        return cls(episode_id=int(episode_id), duration=float(duration) or float(p["duration"]),
                   rate=float(p["rate"]), mode=str(p["mode"]), lockstep=bool(p["lockstep"]),
                   realtime=bool(p["realtime"]), rate_factor=float(p["rate_factor"]),
                   input_timeout=float(p["input_timeout"]), reset_timeout=float(p["reset_timeout"]),
                   result_timeout=float(p["result_timeout"]), clock_period=float(p["clock_period"]),
                   feedback_period=float(p["feedback_period"]), reset_nodes=tuple(reset_nodes))


def goal_error(duration: float) -> str | None:
    """Why an episode goal of ``duration`` [s] is refused, or None (0: the plant's ``duration`` parameter)."""
    if duration >= 0 and math.isfinite(duration):
        return None
    return f"duration {duration} must be a finite number >= 0 s (0: the plant's duration parameter)"


def _finite(values: Any) -> np.ndarray | None:
    v = np.array(values, dtype=float)
    return v if _all_finite(v) else None


def _all_finite(v: np.ndarray) -> bool:
    """``np.isfinite(v).all()`` for the few values of one step, at a fifth of its cost."""
    return all(map(math.isfinite, v.ravel().tolist()))


class LockstepEpisode:
    """One lockstep episode of the plant (see the module's docstring for the protocol)."""

    def __init__(self, plant: PlantStepper, settings: EpisodeSettings) -> None:
        s = settings
        self.plant = plant
        self.s = s
        self.n_steps = s.n_steps
        self.dt = 1.0 / s.rate
        self.feedback_every = max(1, int(round(s.feedback_period * s.rate)))
        self.clock_every = max(1, int(round(s.clock_period * s.rate)))
        self.clock_k = -1  # the step of the last PublishClock
        self.phase = Phase.RESET
        self.k = 0
        self.command_every = 1
        self.road: dict[int, np.ndarray] = {}
        self.cmd: dict[int, np.ndarray] = {}
        self.q_prev: np.ndarray | None = None
        self.f_prev = np.zeros(4)
        self.acc_prev = np.zeros(2)
        self.last_progress = 0.0
        self.wall0 = 0.0
        self._result: Any = None
        self._has_result = False
        self._since = 0.0  # start of the current wait (reset of a node, result)
        # reset of the current node: index, a call in flight since, attempts made
        self._node_i = 0
        self._call_at: float | None = None
        self._attempts = 0
        self._probed = False

    # ------------------------------------------------------------- reset
    def begin(self, now: float) -> list[Action]:
        """Start the episode: reset the first node."""
        return self._next_node(now, first=True)

    def _next_node(self, now: float, first: bool = False) -> list[Action]:
        if not first:
            self._node_i += 1
        self._since, self._call_at, self._attempts, self._probed = now, None, 0, False
        if self._node_i >= len(self.s.reset_nodes):
            self.phase = Phase.READERS
            return [AwaitReaders()]
        return self._call(now)

    def _node(self) -> str:
        return self.s.reset_nodes[self._node_i]

    def _call(self, now: float) -> list[Action]:
        self._call_at = now
        return [CallReset(self._node())]

    def reset_unavailable(self, node: str, now: float) -> list[Action]:
        """``node``'s reset service is not there (the call of the last :class:`CallReset` was not sent)."""
        if self.phase is not Phase.RESET or node != self._node():
            return []
        first = not self._probed
        self._probed = True
        self._call_at = None
        if first and node == CONTROLLER and self.s.mode == "passive":
            return self._next_node(now)  # passive episodes need no controller
        return []

    def reset_answered(self, node: str, answer: ResetReply | None, now: float) -> list[Action]:
        """``node`` answered a reset (any attempt of it: a reset is idempotent; None: no answer after all)."""
        if self.phase is not Phase.RESET or node != self._node() or answer is None:
            return []
        if not answer.success:
            return self._fail(f"node {node!r} refused the reset: {answer.message}")
        if node == CONTROLLER:
            self.command_every = max(1, int(answer.command_every))
        return self._next_node(now)

    def _reset_tick(self, now: float) -> list[Action]:
        timeout = self.s.reset_timeout
        name = self._node()
        if self._call_at is None:  # the service has not appeared yet: look again
            self._probed = True
            if now - self._since > timeout:
                return self._fail(f"node {name!r} is not running (no service {reset_service_name(name)} "
                                  f"within {timeout} s)")
            return self._call(now)
        if now - self._call_at > timeout / 3:
            self._attempts += 1
            if self._attempts >= 3:
                return self._fail(f"node {name!r} did not answer its reset within {timeout} s")
            return self._call(now)
        return []

    def readers_ready(self, now: float) -> list[Action]:
        """The publishers matched their subscribers (or the wait gave up): step 0 and on."""
        if self.phase is not Phase.READERS:
            return []
        self.phase = Phase.RUN
        self.last_progress = self.wall0 = now
        self.clock_k = 0
        return [PublishClock(0.0), *self.advance(now)]

    # ------------------------------------------------------------ inputs
    def road_sample(self, episode_id: int, step: int, elevation: Any, now: float) -> list[Action]:
        """Road sample ``step`` (4 elevations, m) of episode ``episode_id``."""
        if episode_id != self.s.episode_id or self.phase is Phase.OVER:
            return []
        q = _finite(elevation)
        if q is None:
            return [Warn("road sample", f"dropping road sample {step} with a non-finite elevation"),
                    *self.advance(now)]
        self.road[int(step)] = q
        return self.advance(now)

    def command(self, episode_id: int, step: int, force: Any, now: float) -> list[Action]:
        """Actuator command (4 forces, N) answering state ``step`` of episode ``episode_id`` (active only)."""
        if episode_id != self.s.episode_id or self.phase is Phase.OVER:
            return []
        f = _finite(force)
        if f is None:
            return [Warn("actuator command", f"dropping actuator command {step} with a non-finite force")]
        if self.s.mode != "active":
            return []
        self.cmd[int(step)] = f
        return self.advance(now)

    def result(self, episode_id: int, result: Any, now: float) -> list[Action]:
        """The episode's result from iso_metrics (kept until the steps are flushed)."""
        if episode_id != self.s.episode_id or self.phase is Phase.OVER:
            return []
        self._result, self._has_result = result, True
        return self._finish() if self.phase is Phase.RESULT else []

    def flushed(self, now: float) -> list[Action]:
        """The readers acknowledged the episode (or the wait gave up): wait for the result."""
        if self.phase is not Phase.FLUSH:
            return []
        self.phase = Phase.RESULT
        self._since = now
        return self._finish() if self._has_result else []

    def _finish(self) -> list[Action]:
        self.phase = Phase.OVER
        return [Done(self._result)]

    # ------------------------------------------------------------ control
    def tick(self, now: float) -> list[Action]:
        """Wall time passed: timeouts, and the steps a realtime episode paces."""
        if self.phase is Phase.RESET:
            return self._reset_tick(now)
        if self.phase is Phase.RESULT and now - self._since > self.s.result_timeout:
            return self._fail(f"no /episode_result for episode {self.s.episode_id} from iso_metrics "
                              f"within {self.s.result_timeout} s")
        if self.phase is not Phase.RUN:
            return []
        if self.s.realtime:
            return self.advance(now)  # the loop waits on wall time by design: no input timeout
        timeout = self.s.input_timeout
        k = self.k
        if k not in self.road and self.clock_k < k:  # the road publishes ahead of the clock: say where the plant is
            self.clock_k = k
            return [PublishClock(k * self.dt)]
        if now - self.last_progress > timeout:
            if k not in self.road:
                what = f"road sample {k} from road_profile"
            else:
                what = f"actuator command for step {k - 1} from the controller (dead or not answering?)"
            return self._fail(f"no {what} within {timeout} s")
        return []

    def cancel(self, now: float) -> list[Action]:
        """The client asked to cancel the goal."""
        return self._fail("cancelled by the client", cancelled=True)

    def shutdown(self, reason: str, now: float) -> list[Action]:
        """The plant is stopping (a signal): the episode ends now, saying ``reason``."""
        return self._fail(reason)

    def _fail(self, reason: str, cancelled: bool = False) -> list[Action]:
        if self.phase is Phase.OVER:
            return []
        self.phase = Phase.OVER
        steps = min(self.k, self.n_steps)
        return [Fail(reason, steps, steps * self.dt, cancelled)]

    # -------------------------------------------------------------- steps
    def advance(self, now: float) -> list[Action]:
        """Integrate and publish every step whose inputs are available."""
        out: list[Action] = []
        if self.phase is not Phase.RUN:
            return out
        s = self.s
        while self.k <= self.n_steps:
            k = self.k
            if s.realtime and k * self.dt > (now - self.wall0) * s.rate_factor:
                return out
            q = self.road.get(k)
            if q is None:
                if s.lockstep or self.q_prev is None:
                    return out
                q = self.q_prev
            if k > 0 and not self._integrate(k, q):
                return out
            x = self.plant.x
            if not _all_finite(x):
                out += self._fail(f"the response diverged at step {k} (non-finite state)")
                return out
            self.q_prev = q
            self._publish_step(out, k, x, q, now)
            self.k += 1
            if self.k > self.n_steps:
                self.phase = Phase.FLUSH
                out.append(StepsDone(self.n_steps))
                return out
            if self.k % self.clock_every == 0:
                self.clock_k = self.k
                out.append(PublishClock(self.k * self.dt))
        return out

    def _integrate(self, k: int, q: np.ndarray) -> bool:
        """Step the plant from k - 1 to k (active: with the command of step k - 1, else the last one when not
        lockstep); False, having done nothing, while a lockstep command has not arrived."""
        if self.s.mode == "active" and (k - 1) % self.command_every == 0:
            f = self.cmd.pop(k - 1, None)
            if f is None:
                if self.s.lockstep:
                    return False
                f = self.f_prev
            self.f_prev = f
        q_prev = self.q_prev
        assert q_prev is not None  # set by step k - 1
        self.plant.step(q_prev, q, self.f_prev)
        self.road.pop(k - 1, None)
        return True

    def _publish_step(self, out: list[Action], k: int, x: np.ndarray, q: np.ndarray, now: float) -> None:
        """State k with its outputs (jerk: backward difference) and, every ``feedback_every`` steps, feedback."""
        y = self.plant.outputs(x, q, self.f_prev)
        acc = y[_ACC]
        y[_JERK] = backward_jerk(acc[:, None], self.s.rate, self.acc_prev if k > 0 else None)[:, 0]
        self.acc_prev = acc
        t = k * self.dt
        out.append(PublishState(k, t, x, y, self.plant.element_force()))
        self.last_progress = now
        if k % self.feedback_every == 0 or k == self.n_steps:
            out.append(PublishFeedback(k / max(self.n_steps, 1), t, k))
