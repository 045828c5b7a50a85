"""The plant's lockstep episode as a plain state machine: every rule and failure case, no ROS, time injected.

The oracle of the numbers is the batch evaluator's :func:`~susp_ros.core.evaluate.time_histories`
(the in-process stepper with the controller in the loop): the same episode stepped through the
machine, its inputs fed the way the graph's nodes feed them, gives the same states bit for bit.
"""
from __future__ import annotations

import os
import subprocess
import sys
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from susp_ros.core import lqr as lqr_mod
from susp_ros.core.evaluate import EpisodeConfig, time_histories
from susp_ros.core.model import OUTPUT_NAMES, build_model
from susp_ros.core.params import PAPER_DESIGNS, Vehicle
from susp_ros.core.road import sample_road
from susp_ros.core.simulate import Controller
from susp_ros.episode import (
    AwaitReaders,
    CallReset,
    Done,
    EpisodeSettings,
    Fail,
    LockstepEpisode,
    Phase,
    PublishClock,
    PublishFeedback,
    PublishState,
    ResetAnswer,
    StepsDone,
    Warn,
    build_plant,
    goal_error,
)

ROOT = Path(__file__).resolve().parents[2]
NODES = ("road_profile", "controller", "iso_metrics")
PASSIVE = PAPER_DESIGNS["paper-ga-passive"]
ACTIVE = PAPER_DESIGNS["paper-ga-active"]


def episode(mode: str = "passive", duration: float = 0.05, design: Any = PASSIVE, **kw: Any) -> LockstepEpisode:
    s = EpisodeSettings(episode_id=7, duration=duration, rate=1000.0, mode=mode, **kw)
    return LockstepEpisode(build_plant(Vehicle(), design, s.rate), s)


def started(ep: LockstepEpisode, now: float = 0.0, command_every: int = 1) -> list[Any]:
    """Reset every node (each answers at once) and let the readers match: the actions of step 0."""
    acts = ep.begin(now)
    for name in ep.s.reset_nodes:
        assert acts == [CallReset(name)]
        acts = ep.reset_answered(name, ResetAnswer(True, "", command_every), now)
    assert acts == [AwaitReaders()]
    return ep.readers_ready(now)


def of(acts: list[Any], kind: type) -> list[Any]:
    return [a for a in acts if isinstance(a, kind)]


def road(duration: float) -> np.ndarray:
    _, q, _ = sample_road(EpisodeConfig().road, duration, 1000.0)
    return q


def drive(ep: LockstepEpisode, q: np.ndarray, ctrl: Controller | None = None, nan_first: bool = False) -> list[Any]:
    """Feed the episode as the graph does: road sample k, and (active) the controller's command answering
    each state it publishes every ``ctrl.every`` steps; every action the machine returned, in order."""
    acts: list[Any] = started(ep, command_every=ctrl.every if ctrl else 1)
    todo: deque[Any] = deque(acts)
    out: list[Any] = list(acts)
    k = 0
    while True:
        while todo:
            a = todo.popleft()
            if isinstance(a, PublishState) and ctrl is not None and a.step % ctrl.every == 0:
                f, _ = ctrl.force(a.x[None])
                more = []
                if nan_first:
                    more += ep.command(7, a.step, [np.nan] * 4, 0.0)
                more += ep.command(7, a.step, f[0], 0.0)
                todo.extend(more)
                out += more
            elif isinstance(a, StepsDone):
                more = ep.flushed(0.0) + ep.result(7, "the result", 0.0)
                todo.extend(more)
                out += more
        if ep.phase is Phase.OVER or k >= len(q):
            return out
        more = []
        if nan_first:
            more += ep.road_sample(7, k, [np.inf, 0.0, 0.0, 0.0], 0.0)
        more += ep.road_sample(7, k, q[k], 0.0)
        todo.extend(more)
        out += more
        k += 1


def states(acts: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    st = of(acts, PublishState)
    assert [a.step for a in st] == list(range(len(st)))
    return np.array([a.x for a in st]), np.array([a.y for a in st]).T


def lqr_controller(cfg: EpisodeConfig) -> Controller:
    model = build_model(cfg.vehicle, [ACTIVE])
    K = lqr_mod.lqr_gain(model.A[0], model.G, np.asarray(cfg.lqr_log_weights), cfg.lqr_r)[None]
    return Controller(K=K, every=cfg.controller_every, limit=cfg.force_limit)


def assert_equals_time_histories(acts: list[Any], design: Any, cfg: EpisodeConfig) -> None:
    assert isinstance(acts[-1], Done) and acts[-1].result == "the result"
    x, y = states(acts)
    _, ref = time_histories(design, cfg)
    assert x.shape == ref["x"].shape
    np.testing.assert_array_equal(x, ref["x"])  # the same stepper, the same inputs: bit for bit
    tol = {}
    for i, name in enumerate(OUTPUT_NAMES):  # outputs sample by sample against one block product
        if name.endswith("_jerk"):
            continue
        tol[name] = 1e-12 * max(1.0, float(np.max(np.abs(ref[name]))))
        np.testing.assert_allclose(y[i], ref[name], rtol=1e-12, atol=tol[name], err_msg=name)
    for part in ("seat", "body"):  # jerk: the backward difference of two accelerations each within tol, times fs
        i, acc = OUTPUT_NAMES.index(f"{part}_jerk"), y[OUTPUT_NAMES.index(f"{part}_acc")]
        np.testing.assert_array_equal(y[i], np.diff(acc, prepend=acc[0]) * 1000.0)
        np.testing.assert_allclose(y[i], ref[f"{part}_jerk"], rtol=0, atol=2 * 1000.0 * tol[f"{part}_acc"])


# ------------------------------------------------------------ the numbers
def test_passive_episode_equals_time_histories():
    cfg = EpisodeConfig(mode="passive", duration=3.0)
    ep = episode("passive", 3.0)
    assert_equals_time_histories(drive(ep, road(3.0)), PASSIVE, cfg)


@pytest.mark.parametrize("controller_rate,force_limit", [(1000.0, None), (250.0, 1500.0)])
def test_active_lqr_episode_equals_time_histories(controller_rate, force_limit):
    """The command answering state k drives step k -> k+1, held for command_every steps, as in the evaluator."""
    cfg = EpisodeConfig(mode="active", duration=3.0, controller_rate=controller_rate, force_limit=force_limit)
    ctrl = lqr_controller(cfg)
    assert ctrl.every == int(1000 / controller_rate)
    ep = episode("active", 3.0, ACTIVE)
    acts = drive(ep, road(3.0), ctrl)
    assert ep.command_every == ctrl.every
    if force_limit is not None:
        assert np.max(np.abs(np.array([a.y for a in of(acts, PublishState)])[:, [OUTPUT_NAMES.index(
            f"force_{i}") for i in range(1, 5)]])) == pytest.approx(force_limit)
    assert_equals_time_histories(acts, ACTIVE, cfg)


def test_non_finite_inputs_are_dropped_and_never_integrated():
    """A NaN / inf before every valid road sample and command: warned, dropped, the same episode."""
    cfg = EpisodeConfig(mode="active", duration=1.0)
    ctrl = lqr_controller(cfg)
    acts = drive(episode("active", 1.0, ACTIVE), road(1.0), ctrl, nan_first=True)
    warns = of(acts, Warn)
    assert {w.key for w in warns} == {"road sample", "actuator command"}
    assert "dropping road sample 0 with a non-finite elevation" in [w.text for w in warns]
    assert "dropping actuator command 0 with a non-finite force" in [w.text for w in warns]
    assert_equals_time_histories(acts, ACTIVE, cfg)


def test_clock_and_feedback_periods():
    ep = episode("passive", 0.1, clock_period=0.02, feedback_period=0.05)
    acts = drive(ep, road(0.1))
    # the clock t_k goes out before state k
    assert [a.t for a in of(acts, PublishClock)] == pytest.approx([0.0, 0.02, 0.04, 0.06, 0.08, 0.1])
    assert [(a.step, a.progress) for a in of(acts, PublishFeedback)] == [(0, 0.0), (50, 0.5), (100, 1.0)]
    assert isinstance(acts[-1], Done)


def test_not_lockstep_holds_a_missing_command():
    """Without lockstep a missing command holds the last force (here: none ever, zero): the passive car."""
    q = road(1.0)
    ep = episode("active", 1.0, PASSIVE, lockstep=False)
    acts = ep.begin(0.0)
    for k in range(len(q)):  # the whole road is there before the start: nothing is missing but commands
        ep.road_sample(7, k, q[k], 0.0)
    for name in NODES:
        acts += ep.reset_answered(name, ResetAnswer(True), 0.0)
    acts += ep.readers_ready(0.0)
    acts += ep.flushed(0.0) + ep.result(7, "the result", 0.0)
    assert_equals_time_histories(acts, PASSIVE, EpisodeConfig(mode="passive", duration=1.0))


def test_not_lockstep_holds_a_missing_road_sample():
    ep = episode("passive", 0.01, lockstep=False)
    acts = started(ep) + ep.road_sample(7, 0, [0.01] * 4, 0.0)
    assert [a.step for a in of(acts, PublishState)] == list(range(11))  # every step on sample 0
    assert acts[-1] == StepsDone(10)


def test_realtime_paces_the_steps_by_the_ticks():
    ep = episode("passive", 0.05, realtime=True, rate_factor=0.5)
    q = road(0.05)
    started(ep, now=100.0)
    for k in range(len(q)):
        ep.road_sample(7, k, q[k], 100.0)
    assert ep.k == 1  # step 0 at wall 0
    acts = ep.tick(100.0205)  # 0.0205 wall s at half speed: sim 0.01025 s, steps 1..10
    assert [a.step for a in of(acts, PublishState)] == list(range(1, 11))
    acts = ep.tick(100.02 + 600.0)  # long after: no input timeout in realtime mode, every step is due
    assert not of(acts, Fail) and acts[-1] == StepsDone(50)


# ------------------------------------------------------- failures: inputs
def test_missing_road_sample_fails_after_the_input_timeout():
    ep = episode("passive", 0.05, input_timeout=5.0)
    q = road(0.05)
    started(ep, now=10.0)
    for k in range(10):
        ep.road_sample(7, k, q[k], 10.0 + 0.001 * k)
    assert ep.tick(10.009 + 5.0) == [PublishClock(pytest.approx(0.01))]  # the road is told where the plant is
    assert ep.tick(10.009 + 5.0) == []
    acts = ep.tick(10.009 + 5.01)
    assert acts == [Fail("no road sample 10 from road_profile within 5.0 s", 10, pytest.approx(0.01))]
    assert ep.phase is Phase.OVER
    assert ep.road_sample(7, 10, q[10], 20.0) == [] and ep.tick(30.0) == []


def test_a_tick_short_of_road_publishes_the_clock_once():
    """A road whose lookahead (here 20 steps) is shorter than the clock period (0.1 s: 100 steps) publishes
    up to the last clock plus its lookahead and waits for the next clock; the plant, short of sample k, says
    t_k at its next tick (once), and the episode goes on instead of running into the input timeout."""
    ep = episode("passive", 0.2)
    q, look = road(0.2), 20
    acts = started(ep)
    sent = 0

    def road_until(k_last: int) -> list[Any]:  # the road node: samples up to the clock's step + lookahead
        nonlocal sent
        out: list[Any] = []
        while sent <= min(k_last, len(q) - 1):
            out += ep.road_sample(7, sent, q[sent], 0.0)
            sent += 1
        return out

    acts += road_until(look)
    ticks = 0
    while not of(acts, StepsDone):
        clocks = of(acts, PublishClock)
        acts = road_until(round(clocks[-1].t * 1000) + look) if clocks else []
        if not acts:  # the road is waiting for the clock: the plant's tick says where it is
            acts = ep.tick(0.0)
            ticks += 1
            assert acts == [PublishClock(pytest.approx(ep.k * 1e-3))] and ep.tick(0.0) == []
    assert ep.k == 201 and ticks == 8  # k = 21, 42, 63, 84 and 121, 142, 163, 184: short of the road


def test_missing_command_fails_naming_the_controller():
    ep = episode("active", 0.05, ACTIVE, input_timeout=1.0)
    q = road(0.05)
    acts = started(ep)
    for k in range(len(q)):
        acts += ep.road_sample(7, k, q[k], 0.0)
    assert [a.step for a in of(acts, PublishState)] == [0] and ep.k == 1  # state 0 out, waiting for command 0
    acts = ep.tick(1.5)
    assert [a.reason for a in of(acts, Fail)] == [
        "no actuator command for step 0 from the controller (dead or not answering?) within 1.0 s"]


def test_commands_in_passive_mode_and_inputs_of_other_episodes_are_ignored():
    ep = episode("passive", 0.01)
    q = road(0.01)
    started(ep)
    assert ep.road_sample(8, 0, q[0], 0.0) == [] and ep.command(7, 0, [1e4] * 4, 0.0) == []
    acts = []
    for k in range(len(q)):
        acts += ep.road_sample(7, k, q[k], 0.0)
    assert ep.cmd == {}
    assert isinstance(acts[-1], StepsDone)


def test_diverged_state_fails_the_episode():
    class Diverging:
        x = np.zeros(16)

        def step(self, q_k: Any, q_k1: Any, f_k: Any) -> None:
            self.x = self.x + (np.inf if q_k1[0] > 0 else 0.0)

        def outputs(self, x: Any, q: Any, f: Any) -> np.ndarray:
            return np.zeros(len(OUTPUT_NAMES))

        def element_force(self) -> np.ndarray:
            return np.zeros(4)

    ep = LockstepEpisode(Diverging(), EpisodeSettings(episode_id=7, duration=0.01, rate=1000.0))
    started(ep)
    acts = ep.road_sample(7, 0, [0.0] * 4, 0.0) + ep.road_sample(7, 1, [0.0] * 4, 0.0)
    acts += ep.road_sample(7, 2, [0.01] * 4, 0.0)
    assert [a.step for a in of(acts, PublishState)] == [0, 1]
    assert acts[-1] == Fail("the response diverged at step 2 (non-finite state)", 2, pytest.approx(0.002))


# ------------------------------------------------------- failures: result
def test_missing_result_fails_after_the_result_timeout_counted_from_the_flush():
    ep = episode("passive", 0.01, result_timeout=20.0)
    q = road(0.01)
    started(ep)
    acts = []
    for k in range(len(q)):
        acts += ep.road_sample(7, k, q[k], 0.0)
    assert acts[-1] == StepsDone(10) and ep.phase is Phase.FLUSH
    assert ep.tick(100.0) == []  # the flush is the node's: no result timeout yet
    assert ep.flushed(100.0) == [] and ep.tick(120.0) == []
    assert ep.tick(120.01) == [Fail("no /episode_result for episode 7 from iso_metrics within 20.0 s", 10,
                                    pytest.approx(0.01))]


def test_a_result_before_the_flush_ends_the_episode_at_the_flush():
    ep = episode("passive", 0.01)
    q = road(0.01)
    started(ep)
    for k in range(len(q)):
        ep.road_sample(7, k, q[k], 0.0)
    assert ep.result(6, "other", 0.0) == [] and ep.result(7, "mine", 0.0) == []
    assert ep.flushed(0.1) == [Done("mine")]


# -------------------------------------------------------- failures: reset
def test_node_not_running_fails_after_the_reset_timeout():
    ep = episode("active", reset_timeout=3.0)
    assert ep.begin(0.0) == [CallReset("road_profile")]
    assert ep.reset_unavailable("road_profile", 0.0) == []
    for t in (0.05, 1.0, 2.99):  # looked for again at every tick
        assert ep.tick(t) == [CallReset("road_profile")]
        assert ep.reset_unavailable("road_profile", t) == []
    assert ep.tick(3.01) == [Fail("node 'road_profile' is not running (no service road_profile/reset_episode "
                                  "within 3.0 s)", 0, 0.0)]


def test_active_episode_needs_the_controller_a_passive_one_does_not():
    for mode, expect in (("passive", [CallReset("iso_metrics")]), ("active", [])):
        ep = episode(mode)
        ep.begin(0.0)
        assert ep.reset_answered("road_profile", ResetAnswer(True), 0.0) == [CallReset("controller")]
        assert ep.reset_unavailable("controller", 0.0) == expect, mode
    ep = episode("active", reset_timeout=1.0)
    ep.begin(0.0)
    ep.reset_answered("road_profile", ResetAnswer(True), 0.0)
    ep.reset_unavailable("controller", 0.0)
    ep.tick(0.5)
    ep.reset_unavailable("controller", 0.5)
    assert [a.reason for a in of(ep.tick(1.1), Fail)] == [
        "node 'controller' is not running (no service controller/reset_episode within 1.0 s)"]


def test_a_late_controller_in_a_passive_episode_is_reset_when_it_is_there():
    """Skipped only when it is not there at the first look; once looked for again it is waited for."""
    ep = episode("passive")
    ep.begin(0.0)
    ep.reset_answered("road_profile", ResetAnswer(True), 0.0)
    assert ep.reset_answered("controller", ResetAnswer(True, "", 4), 0.0) == [CallReset("iso_metrics")]
    assert ep.command_every == 4


def test_refused_reset_fails_with_the_nodes_message():
    ep = episode("passive")
    ep.begin(0.0)
    ep.reset_answered("road_profile", ResetAnswer(True), 0.0)
    ep.reset_answered("controller", ResetAnswer(True), 0.0)
    assert ep.reset_answered("iso_metrics", ResetAnswer(False, "design.kf = -1 must be > 0"), 0.0) == [
        Fail("node 'iso_metrics' refused the reset: design.kf = -1 must be > 0", 0, 0.0)]


def test_unanswered_reset_is_sent_three_times_then_fails():
    ep = episode("passive", reset_timeout=3.0)
    assert ep.begin(0.0) == [CallReset("road_profile")]
    assert ep.tick(0.9) == []
    assert ep.tick(1.01) == [CallReset("road_profile")]  # second attempt
    assert ep.tick(2.02) == [CallReset("road_profile")]  # third
    assert ep.tick(3.03) == [Fail("node 'road_profile' did not answer its reset within 3.0 s", 0, 0.0)]


def test_an_answer_to_an_earlier_attempt_is_accepted_and_stale_answers_are_ignored():
    ep = episode("passive", reset_timeout=3.0)
    ep.begin(0.0)
    ep.tick(1.01)
    assert ep.reset_answered("iso_metrics", ResetAnswer(True), 1.2) == []  # not its turn
    assert ep.reset_answered("road_profile", ResetAnswer(True), 1.5) == [CallReset("controller")]
    assert ep.reset_answered("road_profile", ResetAnswer(False, "late"), 1.6) == []


def test_inputs_that_arrive_during_the_reset_are_kept():
    ep = episode("passive", 0.002)
    q = road(0.002)
    ep.begin(0.0)
    for k in range(len(q)):
        assert ep.road_sample(7, k, q[k], 0.0) == []
    for name in NODES:
        ep.reset_answered(name, ResetAnswer(True), 0.0)
    acts = ep.readers_ready(0.0)
    assert [a.step for a in of(acts, PublishState)] == [0, 1, 2] and acts[-1] == StepsDone(2)


# ------------------------------------------------- failures: the client, the node
@pytest.mark.parametrize("phase", ["reset", "run", "result"])
def test_cancel_and_shutdown_end_the_episode_in_every_phase(phase):
    for how in ("cancel", "shutdown"):
        ep = episode("passive", 0.01)
        q = road(0.01)
        if phase != "reset":
            started(ep)
            for k in range(3 if phase == "run" else len(q)):
                ep.road_sample(7, k, q[k], 0.0)
        if phase == "result":
            ep.flushed(0.0)
        steps = {"reset": 0, "run": 3, "result": 10}[phase]
        if how == "cancel":
            assert ep.cancel(1.0) == [Fail("cancelled by the client", steps, pytest.approx(steps / 1000), True)]
        else:
            assert ep.shutdown("the plant was stopped by SIGINT during the episode", 1.0) == [
                Fail("the plant was stopped by SIGINT during the episode", steps, pytest.approx(steps / 1000))]
        assert ep.phase is Phase.OVER
        assert ep.cancel(2.0) == [] and ep.shutdown("again", 2.0) == [] and ep.result(7, "late", 2.0) == []


def test_zero_duration_episode_is_state_0_only():
    ep = episode("passive", 0.0)
    acts = started(ep) + ep.road_sample(7, 0, [0.0] * 4, 0.0)
    assert [a.step for a in of(acts, PublishState)] == [0]
    assert of(acts, PublishFeedback) == [PublishFeedback(0.0, 0.0, 0)] and acts[-1] == StepsDone(0)


def test_the_machine_imports_no_ros():
    code = ("import sys\nimport susp_ros.episode, susp_ros.episode.lockstep\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces', 'rosidl_parser',"
            " 'susp_interfaces', 'rosgraph_msgs', 'builtin_interfaces') or m.startswith('susp_ros.nodes'))\n"
            "assert not bad, bad\nprint('ok')\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.startswith("ok"), p.stderr


def test_settings_from_the_plants_parameters():
    p = {"duration": 10.0, "rate": 500, "mode": "active", "lockstep": True, "realtime": False, "rate_factor": 2,
         "input_timeout": 1, "reset_timeout": 3, "result_timeout": 4, "clock_period": 0.01, "feedback_period": 0.5,
         "flush_timeout": 1.0, "design.kf": 1.0}
    s = EpisodeSettings.from_params(p, 3, 0.0, ["road_profile"])
    assert (s.episode_id, s.duration, s.rate, s.n_steps, s.mode, s.rate_factor, s.reset_nodes) == (
        3, 10.0, 500.0, 5000, "active", 2.0, ("road_profile",))
    assert EpisodeSettings.from_params(p, 3, 0.25, []).n_steps == 125  # a goal's duration wins over the parameter


@pytest.mark.parametrize("duration,ok", [(0.0, True), (2.5, True), (-1.0, False), (float("nan"), False),
                                         (float("inf"), False)])
def test_goal_error_names_the_bad_duration(duration, ok):
    why = goal_error(duration)
    assert (why is None) == ok
    if not ok:
        assert f"duration {duration}" in why and ">= 0 s" in why
