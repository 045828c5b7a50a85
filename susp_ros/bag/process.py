"""Start a ``recorder`` node as a child process and wait until it records (for ``susp sim`` & co.).

Typical use in a command that runs an episode graph::

    from susp_ros.bag.process import start_recorder, wait_for_recorder, wait_for_bag

    rec = start_recorder("results/bags", env=env, log="results/recorder.log")
    wait_for_recorder(node)            # its subscriptions are matched in the ROS graph
    ... run episode 1 ...
    wait_for_bag("results/bags/episode_1.mcap")   # closed: the result arrived
    rec.stop()                         # SIGINT: closes every open bag, exit code 0

Only :func:`wait_for_recorder` needs rclpy (a node of the caller).
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import BagError
from ..rosenv import NodeProcess
from ..topics import RECORDED_TOPICS

__all__ = ["recorder_args", "start_recorder", "wait_for_recorder", "wait_for_bag", "RECORDER_NODE"]

RECORDER_NODE = "recorder"


def _list(values: Iterable[str]) -> str:
    return "[" + ",".join(f"'{v}'" for v in values) + "]"


def recorder_args(output_dir: str | os.PathLike[str] | None = None, *, topics: Sequence[str] | None = None,
                  per_episode: bool = True, output: str | os.PathLike[str] | None = None,
                  chunk_size: int | None = None, compression: str | None = None, close_delay: float | None = None,
                  trial_params: Mapping[str, Any] | None = None, node_name: str | None = None) -> list[str]:
    """``--ros-args`` of the recorder for these settings (None: the node's default)."""
    p: list[tuple[str, str]] = []
    if output_dir is not None:
        p.append(("output_dir", str(output_dir)))
    if topics is not None:
        p.append(("topics", _list(topics)))
    if not per_episode:
        p.append(("per_episode", "false"))
    if output is not None:
        p.append(("output", str(output)))
    if chunk_size is not None:
        p.append(("chunk_size", str(int(chunk_size))))
    if compression is not None:
        p.append(("compression", compression))
    if close_delay is not None:
        p.append(("close_delay", repr(float(close_delay))))
    if trial_params:
        text = json.dumps(dict(trial_params)).replace("'", "''")
        p.append(("trial_params", f"'{text}'"))  # a YAML-quoted string, not a YAML mapping
    args = ["--ros-args"]
    if node_name:
        args += ["-r", f"__node:={node_name}"]
    for k, v in p:
        args += ["-p", f"{k}:={v}"]
    return args


def start_recorder(output_dir: str | os.PathLike[str] | None = "bags", *, env: Mapping[str, str] | None = None,
                   log: str | os.PathLike[str] | None = None, **settings: Any) -> NodeProcess:
    """Run the ``recorder`` executable as a child process (stop it with ``.stop()``: SIGINT, exit 0).

    Args:
        output_dir: Directory of the per-episode bags.
        env: Environment (default ``susp_ros.rosenv.ros_env()``).
        log: File for its output (its directory is created).
        **settings: See :func:`recorder_args`.
    """
    log_path = Path(log) if log is not None else None
    if log_path is not None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
    return NodeProcess(RECORDER_NODE, recorder_args(output_dir, **settings), env=env, log=log_path)


def wait_for_recorder(node: Any, topics: Sequence[str] | None = None, *, name: str = RECORDER_NODE,
                      timeout: float = 10.0) -> bool:
    """Wait until node ``name`` subscribes to every topic in ``topics`` (default: the episode topics).

    This shows the recorder's subscriptions in the graph; it does not prove
    that every *publisher* has matched them yet (DDS discovery is per pair of
    endpoints, and a reliable volatile writer never resends what it published
    before a reader matched).  Publishers that must not lose the recorder's
    first samples should, before the episode starts, also wait until
    ``publisher.get_subscription_count() >= node.count_subscribers(topic)``.

    Args:
        node: An rclpy node of the caller (used to query the graph).

    Returns:
        True when subscribed, False on timeout.
    """
    wanted = list(topics or RECORDED_TOPICS)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if all(any(i.node_name == name for i in node.get_subscriptions_info_by_topic(t)) for t in wanted):
            return True
        time.sleep(0.05)
    return False


def wait_for_bag(path: str | os.PathLike[str], timeout: float = 30.0) -> Path:
    """Wait until ``path`` is a complete bag (its recorder closed it); return the path.

    Raises:
        BagError: Not complete within ``timeout`` seconds (the message says why).
    """
    from .reader import BagReader

    p = Path(path)
    end = time.monotonic() + timeout
    last = "it does not exist"
    while True:
        if p.exists():
            try:
                with BagReader(p):
                    return p
            except BagError as exc:
                last = str(exc)
        if time.monotonic() > end:
            raise BagError(f"bag {p} was not completed within {timeout:g} s: {last}")
        time.sleep(0.05)
