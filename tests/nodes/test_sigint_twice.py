"""Ctrl-C in a terminal under ``ros2 launch``: two SIGINTs to the whole process group, every node exits 0.

The terminal signals the foreground process group and launch forwards SIGINT to
its children again a few milliseconds later.  Before the fix a node died of the
second one in most trials of 10 (exit code -2): Python's finalisation resets the
handler to the default action and then tears rclpy, numpy and scipy down.
Here the four graph nodes run in one process group of their own with SIGINT's
default disposition restored (a process started in the background by a script
inherits SIGINT ignored); the group gets SIGINT twice, the second one after a
delay spread over the nodes' shutdown, idle and mid-episode, ten times.
"""
from __future__ import annotations

import os
import random
import signal
import subprocess
import time

from group_util import BAD, run_some, start_group, unclean, wait_ready

from susp_ros.topics import GRAPH_NODES

TRIALS = 10


def test_two_sigints_to_the_group_exit_zero(tmp_path):
    import rclpy

    rng = random.Random(18)
    owned = not rclpy.ok()
    if owned:
        rclpy.init()
    node = rclpy.create_node("sigint_twice_client")
    failures = []
    try:
        for i in range(TRIALS):
            logs = tmp_path / f"trial{i}"
            logs.mkdir()
            ns = f"/st{os.getpid() % 1000}_{i}"
            procs = start_group(logs, ns)
            try:
                client = wait_ready(node, ns)
                if i % 2:
                    run_some(node, client, i + 1)
                gap = rng.uniform(0.0, 0.6)
                os.killpg(procs[0][1].pid, signal.SIGINT)
                time.sleep(gap)
                os.killpg(procs[0][1].pid, signal.SIGINT)
                codes = {}
                for name, p, _log in procs:
                    try:
                        codes[name] = p.wait(30.0)
                    except subprocess.TimeoutExpired:
                        codes[name] = "hung"
                client.destroy()
            finally:
                for _name, p, _log in procs:
                    if p.poll() is None:
                        p.kill()
                        p.wait()
            state = "mid-episode" if i % 2 else "idle"
            for name, _p, log in procs:
                text = log.read_text(errors="replace")
                if codes[name] != 0 or unclean(text):
                    failures.append(f"trial {i} ({state}, second SIGINT after {gap:.3f} s): {name} exit "
                                    f"{codes[name]}\n{text[-1500:]}")
    finally:
        node.destroy_node()
        if owned:
            rclpy.try_shutdown()
    assert not failures, f"{len(failures)} node exits of {TRIALS * len(GRAPH_NODES)} not clean:\n" + \
        "\n".join(failures)


def test_sigint_while_the_node_still_imports_exits_zero(tmp_path):
    """Ctrl-C right after ``ros2 launch``: a node still importing scipy ended in a KeyboardInterrupt traceback and
    exit code -2 (seen with the real launch: iso_metrics in 4 trials of 4).  The launcher ends it with code 0.
    Not covered: the first ~0.1 s, while the interpreter itself starts (and rclpy's wheel bootstrapper
    re-executes it), before any line of the launcher runs."""
    import signal as sig

    delays = [0.4, 0.7, 1.0, 1.5, 2.0]
    bad = []
    for i, delay in enumerate(delays):
        (tmp_path / f"early{i}").mkdir()
        procs = start_group(tmp_path / f"early{i}", f"/se{os.getpid() % 1000}_{i}", ("iso_metrics", "controller"))
        time.sleep(delay)
        os.killpg(procs[0][1].pid, sig.SIGINT)
        for name, p, log in procs:
            try:
                code = p.wait(30.0)
            except subprocess.TimeoutExpired:
                p.kill()
                code = p.wait()
            text = log.read_text(errors="replace")
            if code != 0 or any(b in text for b in BAD) or "Fatal Python error" in text:
                bad.append(f"{name} after {delay} s: exit {code}\n{text[-1500:]}")
    assert not bad, "\n".join(bad)
