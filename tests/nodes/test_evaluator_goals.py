"""An evaluator answers odd goals without a traceback: an empty batch succeeds with no results, a goal
whose per-design arrays do not match its designs is aborted with a one-line error in the node's log."""
from __future__ import annotations

import signal

from waiting import wait_until

from susp_ros.config import config_dir
from susp_ros.core.params import DESIGN_NAMES, PAPER_DESIGNS
from susp_ros.rosenv import NodeProcess, ros_env

PARAMS = [str(config_dir() / n) for n in ("vehicle.yaml", "road_paper.yaml", "lqr.yaml", "sim.yaml")]


def test_empty_and_malformed_goals(tmp_path):
    import rclpy
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient
    from susp_interfaces.action import EvaluateDesigns
    from susp_interfaces.msg import Design as DesignMsg

    args = ["--ros-args", *[a for f in PARAMS for a in ("--params-file", f)], "-r", "__node:=evaluator_goals",
            "-p", "duration:=1.0"]
    log = tmp_path / "evaluator.log"
    p = NodeProcess("evaluator", args, ros_env(), log)
    owned = not rclpy.ok()
    if owned:
        rclpy.init()
    node = rclpy.create_node("evaluator_goals_client")
    client = ActionClient(node, EvaluateDesigns, "/evaluator_goals/evaluate")
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    d = PAPER_DESIGNS["paper-ga-passive"].as_dict()
    one = [DesignMsg(**{k: d[k] for k in DESIGN_NAMES})]

    def answer(goal: EvaluateDesigns.Goal):  # (status, result) of the goal, sent again until it is accepted
        for _ in range(6):
            fut = client.send_goal_async(goal)
            if wait_until_done(fut, 10.0):
                break
        assert fut.done() and fut.result().accepted, "the goal was not accepted"
        res = fut.result().get_result_async()
        wait_until(res.done, 60, "the goal's result", step=spin)
        return res.result().status, res.result().result

    def wait_until_done(fut, timeout: float) -> bool:
        try:
            wait_until(fut.done, timeout, "an answer", step=spin)
        except AssertionError:
            return False
        return True

    try:
        wait_until(client.server_is_ready, 60, "the evaluator's action server", step=spin)
        status, result = answer(EvaluateDesigns.Goal(mode="passive", batch_id=1, designs=[]))
        assert status == GoalStatus.STATUS_SUCCEEDED and len(result.results) == 0
        status, result = answer(EvaluateDesigns.Goal(mode="passive", batch_id=2, designs=one))
        assert status == GoalStatus.STATUS_SUCCEEDED and len(result.results) == 1
        status, _ = answer(EvaluateDesigns.Goal(mode="active", batch_id=3, designs=one,
                                                lqr_log_weights=[0.0] * 15))  # 16 per design
        assert status == GoalStatus.STATUS_ABORTED
        assert p.stop(15.0, signal.SIGINT) == 0
    finally:
        client.destroy()
        node.destroy_node()
        if owned:
            rclpy.try_shutdown()
        p.stop(5.0, signal.SIGKILL)
    text = log.read_text(errors="replace")
    assert "Traceback" not in text, text[-3000:]
    errors = [ln for ln in text.splitlines() if "batch 3" in ln]
    assert len(errors) == 1 and "lqr_log_weights has 15 values for 1 designs (16 per design)" in errors[0], \
        text[-3000:]
