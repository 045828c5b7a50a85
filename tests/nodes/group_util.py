"""Graph nodes started as a terminal starts them: one process group, SIGINT's default disposition, a namespace."""
from __future__ import annotations

import re
import signal
import subprocess
import sys
from pathlib import Path

from waiting import poll_until, wait_until

from susp_ros.config import config_dir
from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.rosenv import _die_with_parent, exe_path, ros_env
from susp_ros.topics import EPISODE_ACTION, GRAPH_NODES

PARAMS = [str(config_dir() / n) for n in ("vehicle.yaml", "road_paper.yaml", "lqr.yaml", "sim.yaml")]
#: what a clean exit never prints
BAD = ("Traceback", "RCLError", "context is not valid")

#: rclpy's own finaliser of a Task whose construction the stop's KeyboardInterrupt cut short, printed at
#: the interpreter's exit after a clean shutdown (exit code 0; seen once in 40 node exits): known and
#: not ours to fix in a test; every other traceback still counts
_TASK_DEL = re.compile(r"Exception ignored in: <function Future\.__del__ at 0x[0-9a-f]+>\nTraceback \(most recent call "
                       r"last\):\n(?:  .*\n)+AttributeError: 'Task' object has no attribute '_exception'\n?")


def unclean(text: str) -> bool:
    """A node's log shows a traceback or an RCL error (rclpy's Task finaliser noise at exit aside)."""
    return any(b in _TASK_DEL.sub("", text) for b in BAD)


def child_setup() -> None:
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # as in a terminal, whatever the test runner inherited


def start_group(logs: Path, ns: str, nodes: tuple[str, ...] = GRAPH_NODES) -> list[tuple[str, subprocess.Popen, Path]]:
    """The graph nodes in one new process group (the first one leads it), namespace ``ns``."""
    env = ros_env()
    ros = ["--ros-args", "-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"]
    for f in PARAMS:
        ros += ["--params-file", f]
    d = PAPER_DESIGNS["paper-ga-active"].as_dict()
    out, pgid = [], 0
    for name in nodes:
        extra = ["-p", "mode:=active", *[x for k, v in d.items() for x in ("-p", f"design.{k}:={float(v)!r}")]] \
            if name == "plant" else []
        log = logs / f"{name}.log"
        fh = open(log, "wb")  # noqa: SIM115 - the child owns it
        p = subprocess.Popen([sys.executable, exe_path(name), *ros, *extra], env=env, stdout=fh,
                             stderr=subprocess.STDOUT, process_group=pgid, preexec_fn=child_setup)
        fh.close()
        pgid = pgid or p.pid
        out.append((name, p, log))
    return out


def wait_ready(node, ns: str, nodes: tuple[str, ...] = GRAPH_NODES, timeout: float = 90.0):
    """The plant's action server in ``ns`` is ready and every graph node is in the graph."""
    import rclpy
    from rclpy.action import ActionClient
    from susp_interfaces.action import RunEpisode

    client = ActionClient(node, RunEpisode, f"{ns}/{EPISODE_ACTION}")

    def ready() -> bool:
        names = {(n, s) for n, s in node.get_node_names_and_namespaces()}
        return ("plant" not in nodes or client.server_is_ready()) and all((n, ns) in names for n in nodes)

    wait_until(ready, timeout, f"graph {ns}", step=lambda: rclpy.spin_once(node, timeout_sec=0.05))
    return client


def run_some(node, client, episode: int) -> None:
    """Start an episode and return once its feedback shows it running."""
    import rclpy
    from susp_interfaces.action import RunEpisode

    seen: list[float] = []
    fut = client.send_goal_async(RunEpisode.Goal(episode_id=episode, duration=30.0),
                                 feedback_callback=lambda m: seen.append(m.feedback.progress))
    poll_until(lambda: seen and seen[-1] >= 0.02, 60, step=lambda: rclpy.spin_once(node, timeout_sec=0.05))
    assert fut.done() and fut.result().accepted and seen and seen[-1] < 1.0, "the episode was not running"
