"""The graph's per-step budget: the active graph's lockstep step beside the floor of two rclpy processes.

    python bench/bench_step_budget.py [--steps 5000] [--duration 5] [--repeat 3] [--trace]

Measured side by side in one run:

* **floor**: a ping-pong between two rclpy processes on this machine with the graph's two lockstep
  message types and QoS (``VehicleState`` out, filled as the plant fills it; ``ActuatorCommand``
  back, reliable keep-last 10000 volatile), each side taking its messages from a
  :class:`~susp_ros.nodes.lane.Lane`: one state, wait for its command, the next state.  Twice: as
  typed messages (rclpy builds, converts and serialises a Python message on each publish and take,
  the floor as first measured), and as their serialised bytes (:mod:`susp_ros.nodes.wire`, the way
  the nodes exchange them since);
* **in-process parts of a plant step**: the lockstep state machine's step (integrate, outputs,
  jerk: :class:`~susp_ros.episode.LockstepEpisode` driven with an LQR law in the loop, no ROS), and
  building, filling and publishing one ``VehicleState`` with no subscriber;
* **the active graph** (road_profile, plant, controller at 1 kHz, iso_metrics as processes):
  wall time of a ``--duration`` episode per step.

With ``--trace`` it also runs one traced active episode (:mod:`susp_ros.nodes.steptrace`: the plant and
the controller note CLOCK_MONOTONIC at each point of a step) and prints where the mean step goes: the
plant's machine step, filling and publishing the state, its delivery to the controller, the control law,
publishing and delivering the command.  The parts add up to the traced step.

Not a test: it prints markdown tables (best of ``--repeat``).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
STATE, COMMAND = "bench_step_budget/state", "bench_step_budget/command"


def _state_msg(k: int) -> object:
    from susp_interfaces.msg import VehicleState

    from susp_ros.core.model import OUTPUT_NAMES
    from susp_ros.nodes.convert import fill_state, stamp

    m = VehicleState(episode_id=1, step=k)
    m.header.stamp, m.header.frame_id = stamp(k * 1e-3), "base_link"
    return fill_state(m, np.full(len(OUTPUT_NAMES), 1e-3 * k), np.full(16, 1e-3))


def echo(raw: bool) -> None:
    """The controller side: every state answered by a command for its step (until stdin closes)."""
    import rclpy
    from susp_interfaces.msg import ActuatorCommand, VehicleState

    from susp_ros.nodes import wire
    from susp_ros.nodes.lane import Lane
    from susp_ros.nodes.qos import lockstep_qos

    rclpy.init()
    node = rclpy.create_node("bench_echo")
    pub = node.create_publisher(ActuatorCommand, COMMAND, lockstep_qos())
    lane = Lane(node)
    command, zero = wire.CommandWriter(), np.zeros(4)

    def on_state(m: VehicleState) -> None:
        c = ActuatorCommand(episode_id=m.episode_id, step=m.step, force=[0.0] * 4)
        c.header = m.header
        pub.publish(c)

    def on_state_bytes(data: bytes) -> None:
        pub.publish(command.answer(wire.control_view(data)[0], zero, False))

    lane.subscribe(VehicleState, STATE, on_state_bytes if raw else on_state, lockstep_qos(), raw=raw)
    lane.start()
    print("ready", flush=True)
    sys.stdin.read()
    lane.destroy()
    node.destroy_node()
    rclpy.try_shutdown()


def floor(steps: int, env: dict[str, str], raw: bool = False) -> float:
    """Seconds per round trip state -> command between two processes (mean over ``steps``); ``raw``: as bytes."""
    import rclpy
    from susp_interfaces.msg import ActuatorCommand, VehicleState

    from susp_ros.core.model import OUTPUT_NAMES
    from susp_ros.nodes import wire
    from susp_ros.nodes.lane import Lane
    from susp_ros.nodes.qos import lockstep_qos

    child = subprocess.Popen([sys.executable, __file__, "--echo", *(["--raw"] if raw else [])], env=env,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ready"
        node = rclpy.create_node("bench_ping")
        pub = node.create_publisher(VehicleState, STATE, lockstep_qos())
        got = threading.Event()
        last = [-1]

        def on_command(m: ActuatorCommand) -> None:
            last[0] = m.step
            got.set()

        def on_command_bytes(data: bytes) -> None:
            last[0] = wire.command(data)[1]
            got.set()

        lane = Lane(node)
        lane.subscribe(ActuatorCommand, COMMAND, on_command_bytes if raw else on_command, lockstep_qos(), raw=raw)
        lane.start()
        end = time.monotonic() + 30
        while pub.get_subscription_count() < 1 or node.count_publishers(COMMAND) < 1:
            assert time.monotonic() < end, "the echo process did not match"
            time.sleep(0.01)
        writer = wire.StateWriter()  # the plant's bytes of each state, written before the clock starts
        msgs: list[Any] = [writer(1, k, k * 1e-3, np.full(len(OUTPUT_NAMES), 1e-3 * k), np.full(16, 1e-3))
                           for k in range(steps + 100)] if raw else [_state_msg(k) for k in range(steps + 100)]
        for k in range(100):  # warm-up
            got.clear()
            pub.publish(msgs[k])
            got.wait(5)
        t0 = time.perf_counter()
        for k in range(100, steps + 100):
            got.clear()
            pub.publish(msgs[k])
            if not got.wait(5):
                raise RuntimeError(f"no answer to state {k}")
        wall = time.perf_counter() - t0
        assert last[0] == steps + 99
        lane.destroy()
        node.destroy_node()
        return wall / steps
    finally:
        if child.stdin:
            child.stdin.close()
        child.wait(timeout=10)


def machine_step(steps: int) -> float:
    """Seconds per step of the lockstep state machine with an LQR law answering each state (no ROS)."""
    from susp_ros.core import lqr as lqr_mod
    from susp_ros.core.evaluate import EpisodeConfig
    from susp_ros.core.model import build_model
    from susp_ros.core.params import PAPER_DESIGNS
    from susp_ros.core.road import sample_road
    from susp_ros.core.simulate import Controller
    from susp_ros.episode import EpisodeSettings, LockstepEpisode, PublishState, ResetAnswer, build_plant

    d, cfg = PAPER_DESIGNS["paper-ga-active"], EpisodeConfig(mode="active")
    model = build_model(cfg.vehicle, [d])
    ctrl = Controller(K=lqr_mod.lqr_gain(model.A[0], model.G, np.asarray(cfg.lqr_log_weights), cfg.lqr_r)[None])
    duration = steps / 1000.0
    _, q, _ = sample_road(cfg.road, duration, 1000.0)
    ep = LockstepEpisode(build_plant(cfg.vehicle, d, 1000.0),
                         EpisodeSettings(episode_id=1, duration=duration, rate=1000.0, mode="active"))
    ep.begin(0.0)
    for n in ep.s.reset_nodes:
        ep.reset_answered(n, ResetAnswer(True, "", 1), 0.0)
    pending = ep.readers_ready(0.0)
    t0 = time.perf_counter()
    for k in range(len(q)):
        pending += ep.road_sample(1, k, q[k], 0.0)
        while pending:
            a = pending.pop(0)
            if isinstance(a, PublishState):
                pending += ep.command(1, a.step, ctrl.force(a.x[None])[0][0], 0.0)
    return (time.perf_counter() - t0) / len(q)


def publish_cost(steps: int) -> float:
    """Seconds to build, fill and publish one VehicleState with no subscriber."""
    import rclpy
    from susp_interfaces.msg import VehicleState

    from susp_ros.nodes.qos import lockstep_qos

    node = rclpy.create_node("bench_publish")
    pub = node.create_publisher(VehicleState, "bench_step_budget/alone", lockstep_qos())
    t0 = time.perf_counter()
    for k in range(steps):
        pub.publish(_state_msg(k))
    wall = time.perf_counter() - t0
    node.destroy_node()
    return wall / steps


def graph_step(duration: float) -> float:
    """Seconds per step of an active episode (controller at 1 kHz) through the four node processes."""
    from susp_ros.core.params import PAPER_DESIGNS
    from susp_ros.graph import Graph

    with Graph() as g:
        g.set_design(PAPER_DESIGNS["paper-ga-active"], "active")
        g.set_parameters("controller", {"rate": 1000.0})
        g.run_episode(1, 1.0)  # warm-up
        t0 = time.perf_counter()
        r = g.run_episode(2, duration)
        wall = time.perf_counter() - t0
    assert r["error"] is None, r["error"]
    return wall / (duration * 1000.0 + 1)


#: the parts of one traced step k -> k + 1: (label, node of the end point, end point, node of the start, start)
TRACE_PARTS = (
    ("plant: command k taken -> state k+1 to fill (the machine's step: integrate, outputs, jerk, checks)",
     "plant", "fill", 1, "plant", "command", 0),
    ("plant: write the state's bytes (wire.StateWriter)", "plant", "publish", 1, "plant", "fill", 1),
    ("plant: publish the state (readers: controller, iso_metrics)", "plant", "sent", 1, "plant", "publish", 1),
    ("state: published -> taken by the controller (DDS, wake-up, take)", "controller", "state", 1, "plant", "sent", 1),
    ("controller: read the state, the law, the command's bytes", "controller", "publish", 1, "controller", "state",
     1),
    ("controller: publish the command", "controller", "sent", 1, "controller", "publish", 1),
    ("command: published -> taken by the plant (DDS, wake-up, take)", "plant", "command", 1, "controller", "sent", 1),
)


def traced_step(duration: float) -> list[tuple[str, float, float]]:
    """(part, mean us, median us) of the steps of one traced active episode (1 kHz controller), and the step."""
    import json
    import tempfile

    from susp_ros.nodes.steptrace import ENV

    with tempfile.TemporaryDirectory(prefix="susp_steptrace_") as tmp:
        os.environ[ENV] = tmp
        try:
            graph_step(duration)  # the node processes write their points when they exit, at the graph's stop
        finally:
            del os.environ[ENV]
        pts: dict[str, dict[str, dict[int, int]]] = {}
        for node in ("plant", "controller"):
            pts[node] = {}
            for point, step, ns in json.loads((Path(tmp) / f"{node}.json").read_text()):
                pts[node].setdefault(point, {})[step] = ns  # the last episode's (the warm-up's come first)
    n = int(round(duration * 1000))
    ks = [k for k in range(100, n - 100) if all(k in pts[a][b] and k + 1 in pts[a][b]
                                                 for a in pts for b in pts[a])]
    rows = []
    for label, n_end, p_end, d_end, n_start, p_start, d_start in TRACE_PARTS:
        d = np.array([pts[n_end][p_end][k + d_end] - pts[n_start][p_start][k + d_start] for k in ks]) / 1e3
        rows.append((label, float(d.mean()), float(np.median(d))))
    step = np.array([pts["plant"]["command"][k + 1] - pts["plant"]["command"][k] for k in ks]) / 1e3
    rows.append(("the step: command k taken -> command k+1 taken", float(step.mean()), float(np.median(step))))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=5000, help="ping-pong round trips (default 5000)")
    ap.add_argument("--duration", type=float, default=5.0, help="graph episode length (s), default 5")
    ap.add_argument("--repeat", type=int, default=3, help="rounds, best kept (default 3)")
    ap.add_argument("--graph-from", default=None, help="source tree whose nodes the graph runs (default: this "
                    "one; another checkout for a before / after comparison in one sitting)")
    ap.add_argument("--trace", action="store_true", help="also trace one active episode: where the step goes")
    ap.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--raw", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from susp_ros.rosenv import discovery_defaults, ros_env

    if a.echo:
        echo(a.raw)
        return
    discovery_defaults(os.environ)
    env = ros_env()
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    env["PYTHONPATH"] = str(ROOT)
    os.environ["PYTHONPATH"] = str(Path(a.graph_from).resolve()) if a.graph_from else str(ROOT)  # the graph's nodes
    import rclpy

    rclpy.init()
    best: dict[str, float] = {}
    rows: list[tuple[str, float, float]] = []
    try:
        for _ in range(a.repeat):  # the parts alternate round by round, so a change of load hits all alike
            for key, f in (("floor", lambda: floor(a.steps, env)), ("floor_raw", lambda: floor(a.steps, env, True)),
                           ("machine", lambda: machine_step(a.steps)),
                           ("publish", lambda: publish_cost(a.steps)), ("graph", lambda: graph_step(a.duration))):
                best[key] = min(best.get(key, float("inf")), f())
        if a.trace:
            rows = traced_step(a.duration)
    finally:
        rclpy.try_shutdown()
    us = {k: v * 1e6 for k, v in best.items()}
    print(f"best of {a.repeat} (load average {os.getloadavg()[0]:.1f}; graph nodes from {os.environ['PYTHONPATH']}); "
          "per step, in microseconds")
    print("| ping-pong floor (2 processes): typed messages / bytes | machine step (integrate, outputs, jerk) "
          "| fill + publish a typed state | active graph step, 1 kHz controller | graph / floor: typed / bytes "
          "| graph RTF |")
    print("|---|---|---|---|---|---|")
    print(f"| {us['floor']:.0f} / {us['floor_raw']:.0f} | {us['machine']:.0f} | {us['publish']:.0f} "
          f"| {us['graph']:.0f} "
          f"| {best['graph'] / best['floor']:.2f}x / {best['graph'] / best['floor_raw']:.2f}x "
          f"| {1e-3 / best['graph']:.2f}x |")
    if rows:
        print(f"\none traced {a.duration:g} s active episode (steps 100 to {int(a.duration * 1000) - 100}), "
              "per step, in microseconds")
        print("| part of the step | mean | median |")
        print("|---|---|---|")
        for label, mean, median in rows:
            print(f"| {label} | {mean:.0f} | {median:.0f} |")


if __name__ == "__main__":
    main()
