"""SIGINT ends every node cleanly in every state: exit code 0 and no traceback in its output.

Idle, mid-episode (graph nodes) and mid-batch (evaluator, optimizer), each repeated with a
random delay so that a shutdown racing the executor (an idle evaluator once printed
``RCLError: failed to initialize wait set: the given context is not valid``) is caught.
"""
from __future__ import annotations

import random
import signal
import sys
import time
from pathlib import Path

import pytest
from waiting import poll_until, wait_until

from susp_ros.config import config_dir
from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.rosenv import NodeProcess, ros_env

PARAMS = [str(config_dir() / n) for n in ("vehicle.yaml", "road_paper.yaml", "lqr.yaml", "sim.yaml")]
BAD = ("Traceback", "RCLError", "Exception", "context is not valid")


def _clean(log: Path) -> None:
    text = log.read_text(errors="replace") if log.exists() else ""
    for b in BAD:
        assert b not in text, f"{log.name}: {b!r} in\n{text[-3000:]}"


def _params() -> list[str]:
    out = ["--ros-args"]
    for f in PARAMS:
        out += ["--params-file", f]
    return out


def _wait_line(log: Path, text: str, timeout: float = 60.0) -> None:
    wait_until(lambda: log.exists() and text in log.read_text(errors="replace"), timeout, f"{text!r} in {log}",
               poll=0.02)


def test_idle_evaluator_sigint_repeated(tmp_path):
    rng = random.Random(0)
    env = ros_env()
    for i in range(12):
        log = tmp_path / f"evaluator_{i}.log"
        p = NodeProcess("evaluator", [*_params(), "-r", f"__node:=evaluator_sd{i}"], env, log)
        _wait_line(log, "evaluator ready")
        time.sleep(rng.uniform(0.0, 0.3))
        assert p.stop(10.0, signal.SIGINT) == 0, log.read_text()
        _clean(log)


def test_evaluator_sigint_mid_batch(tmp_path):
    import rclpy
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient
    from susp_interfaces.action import EvaluateDesigns
    from susp_interfaces.msg import Design as DesignMsg

    from susp_ros.core.params import DESIGN_NAMES

    d = PAPER_DESIGNS["paper-ga-passive"].as_dict()
    owned = not rclpy.ok()
    if owned:
        rclpy.init()
    node = rclpy.create_node("sigint_batch_client")
    try:
        for i in range(3):
            log = tmp_path / f"evaluator_b{i}.log"
            p = NodeProcess("evaluator", [*_params(), "-r", f"__node:=evaluator_b{i}", "-p", "duration:=10.0"],
                            ros_env(), log)
            client = ActionClient(node, EvaluateDesigns, f"/evaluator_b{i}/evaluate")
            spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
            wait_until(client.server_is_ready, 60, f"the action server of evaluator_b{i}", step=spin)
            # a goal of one passive design first, asked again until answered: an answer can be lost before
            # the server's response writer has matched this client (the batch's acceptance once never came)
            one = [DesignMsg(**{k: d[k] for k in DESIGN_NAMES})]
            probes = (client.send_goal_async(EvaluateDesigns.Goal(mode="passive", batch_id=0, designs=one))
                      for _ in range(6))
            assert any(poll_until(f.done, 10, step=spin) for f in probes), "no goal answered within 60 s"
            goal = EvaluateDesigns.Goal(mode="active", batch_id=1,
                                        designs=[DesignMsg(**{k: d[k] for k in DESIGN_NAMES})] * 600)
            fut = client.send_goal_async(goal)
            wait_until(fut.done, 60, "the goal's acceptance", step=spin)
            assert fut.result().accepted
            result = fut.result().get_result_async()
            time.sleep(0.3 + 0.2 * i)  # inside the batch (600 active 10 s episodes take seconds)
            spin()
            # the batch is running when the signal lands: its result has not come (the evaluator sends
            # it the moment the batch ends), and below, it never comes as a success
            assert not result.done(), "the batch ended before the signal: make it bigger"
            assert p.stop(15.0, signal.SIGINT) == 0, log.read_text()
            poll_until(result.done, 1.0, step=spin)
            assert not (result.done() and result.result().status == GoalStatus.STATUS_SUCCEEDED), \
                "the batch had finished when the signal landed: make it bigger"
            _clean(log)
            client.destroy()
    finally:
        node.destroy_node()
        if owned:
            rclpy.try_shutdown()


@pytest.mark.parametrize("state", ["idle", "mid-episode"])
def test_graph_nodes_sigint(tmp_path, state):
    from susp_ros.graph import GRAPH_NODES, Graph

    rng = random.Random(1)
    for i in range(3):
        logs = tmp_path / f"{state}_{i}"
        g = Graph(log_dir=logs)
        try:
            g.start(timeout=60.0)
            g.set_design(PAPER_DESIGNS["paper-ga-active"], "active")
            if state == "mid-episode":
                import rclpy
                seen = []
                from susp_interfaces.action import RunEpisode
                g._action.send_goal_async(RunEpisode.Goal(episode_id=i + 1, duration=10.0),
                                          feedback_callback=lambda m, s=seen: s.append(m.feedback.progress))
                poll_until(lambda s=seen: s and s[-1] >= 0.1, 60,
                           step=lambda g=g: rclpy.spin_once(g._node, timeout_sec=0.05))
                assert seen and seen[-1] < 1.0, "the episode was not running"
            time.sleep(rng.uniform(0.0, 0.3))
        finally:
            codes = g.stop(timeout=10.0)
        assert codes == {n: 0 for n in reversed(GRAPH_NODES)}, codes
        for n in GRAPH_NODES:
            _clean(logs / f"{n}.log")


def test_optimizer_sigint_mid_run(tmp_path):
    env = ros_env()
    for i in range(3):
        ev_log, opt_log, trials = tmp_path / f"ev{i}.log", tmp_path / f"opt{i}.log", tmp_path / f"t{i}.jsonl"
        ev = NodeProcess("evaluator", [*_params(), "-r", f"__node:=evaluator_o{i}", "-p", "duration:=10.0"],
                         env, ev_log)
        opt = NodeProcess("optimizer", ["--ros-args", "-p", f"evaluators:=[evaluator_o{i}]", "-p", "budget:=4000",
                                        "-p", "pop_size:=40", "-p", f"trial_log:={trials}",
                                        "-p", "mode:=active"], env, opt_log)
        try:
            if not poll_until(lambda i=i, t=trials: t.exists() and len(t.read_text().splitlines()) > 1 + 40 * (i + 1),
                              120, poll=0.02):
                raise AssertionError(opt_log.read_text())
            assert opt.alive()
            assert opt.stop(15.0, signal.SIGINT) == 0, opt_log.read_text()
            assert ev.stop(15.0, signal.SIGINT) == 0, ev_log.read_text()
        finally:
            opt.stop(5.0)
            ev.stop(5.0)
        _clean(opt_log)
        _clean(ev_log)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
