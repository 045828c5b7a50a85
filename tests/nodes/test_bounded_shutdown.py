"""A node's shutdown is bounded: whatever the middleware does, the node ends, with the code it was going to return.

A road_profile once stayed at ~70 % CPU for minutes after SIGINT, deaf to SIGINT and SIGTERM, its main thread
inside ``rcl_node_fini`` (a Fast DDS ``set_listener`` spinning; 1 shutdown in 12).  Two parts:

* the watchdog itself, in real processes: :func:`run_node` with a node whose ``destroy_node`` never returns,
  once waiting with Python's GIL released (the watchdog thread ends it) and once spinning in C with the GIL
  held, as rclpy's ``Node.destroy`` does (only the native timer can end it); SIGINT, exit 0 within the bound,
  and stderr says why;
* the real nodes, many times: 12 idle nodes and 3 graphs (12 nodes) in the middle of an episode get SIGINT;
  every one exits 0 within the bound.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from group_util import BAD, run_some, start_group, wait_ready
from waiting import poll_until

from susp_ros.nodes.runner import OVERRAN, SHUTDOWN_TIMEOUT
from susp_ros.rosenv import ros_env
from susp_ros.topics import GRAPH_NODES

#: wall time allowed beyond the bound for the process to be reaped on a loaded machine [s]
SLACK = 5.0

HUNG_NODE = """
import re, sys, threading
import rclpy.node
from susp_ros.nodes.runner import run_node

class Hung(rclpy.node.Node):
    def __init__(self):
        super().__init__("hung_{i}")
        print("hung node ready", flush=True)

    def destroy_node(self):
        if sys.argv[1] == "gil-free":
            threading.Event().wait()  # a wait that releases the GIL, forever
        re.match(r"(a+)+$", "a" * 64 + "b")  # C code that holds the GIL for ages (exponential backtracking)

sys.exit(run_node(Hung, [], "hung_{i}", ["hung"], shutdown_timeout=1.0))
"""


def _wait_line(p: subprocess.Popen, text: str, timeout: float = 60.0) -> str:
    assert p.stdout is not None
    os.set_blocking(p.stdout.fileno(), False)
    out = [b""]

    def printed() -> bool:
        assert p.stdout is not None
        out[0] += p.stdout.read() or b""
        return text.encode() in out[0]

    if not poll_until(printed, timeout, poll=0.02):
        raise AssertionError(f"{text!r} not printed within {timeout} s: {out[0].decode(errors='replace')}")
    return out[0].decode(errors="replace")


@pytest.mark.parametrize("hang", ["gil-free", "gil-held"])
def test_hung_destroy_ends_within_the_bound(hang):
    for i in range(2):
        p = subprocess.Popen([sys.executable, "-c", HUNG_NODE.format(i=i), hang], env=ros_env(),
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        try:
            _wait_line(p, "hung node ready")
            t0 = time.monotonic()
            p.send_signal(signal.SIGINT)
            code = p.wait(1.0 + 1.0 + SLACK)
            took = time.monotonic() - t0
            assert p.stdout is not None
            out = p.stdout.read().decode(errors="replace")
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
        assert code == 0, out
        assert took >= 1.0, f"exited after {took:.2f} s: the hang did not happen"
        if hang == "gil-free":
            assert OVERRAN in out, out
        else:  # the thread cannot run; faulthandler's C thread dumps where the main thread is stuck
            assert "destroy_node" in out and "most recent call first" in out, out


def _stop_all(groups, bound: float) -> list[str]:
    """SIGINT every group at once; the failures (exit code, time, output) of any node."""
    t0 = time.monotonic()
    for procs in groups:
        os.killpg(procs[0][1].pid, signal.SIGINT)
    bad = []
    for procs in groups:
        for name, p, log in procs:
            try:
                code = p.wait(max(0.1, bound - (time.monotonic() - t0)))
            except subprocess.TimeoutExpired:
                code = None
                p.kill()
                p.wait()
            text = log.read_text(errors="replace")
            if code != 0 or any(b in text for b in BAD):
                bad.append(f"{log.parent.name}/{name}: exit {code}\n{text[-1500:]}")
    return bad


def test_real_nodes_end_within_the_bound(tmp_path):
    import rclpy

    owned = not rclpy.ok()
    if owned:
        rclpy.init()
    node = rclpy.create_node("bounded_shutdown_client")
    bound = SHUTDOWN_TIMEOUT + 1.0 + SLACK
    try:
        idle, names = [], ("road_profile", "iso_metrics", "controller")
        for i in range(12):  # idle: 12 single-node groups, stopped together
            (tmp_path / f"idle{i}").mkdir()
            idle.append(start_group(tmp_path / f"idle{i}", f"/bi{os.getpid() % 1000}_{i}", (names[i % 3],)))
        for i, procs in enumerate(idle):
            wait_ready(node, f"/bi{os.getpid() % 1000}_{i}", (procs[0][0],))
        failures = _stop_all(idle, bound)
        busy = []
        for i in range(3):  # mid-episode: 3 graphs of 4 nodes, each running an episode
            (tmp_path / f"busy{i}").mkdir()
            busy.append(start_group(tmp_path / f"busy{i}", f"/bb{os.getpid() % 1000}_{i}"))
        clients = [wait_ready(node, f"/bb{os.getpid() % 1000}_{i}") for i in range(3)]
        for i, c in enumerate(clients):
            run_some(node, c, i + 1)
        failures += _stop_all(busy, bound)
        for c in clients:
            c.destroy()
    finally:
        node.destroy_node()
        if owned:
            rclpy.try_shutdown()
    assert not failures, f"{len(failures)} of {12 + 3 * len(GRAPH_NODES)} shutdowns not clean within " \
        f"{bound:g} s:\n" + "\n".join(failures)
