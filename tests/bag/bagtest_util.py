"""Shared helpers of the bag tests: child processes (recorder, publisher helper, player) and comparisons."""
from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from waiting import wait_until

from susp_ros.bag.process import start_recorder
from susp_ros.rosenv import NodeProcess

HELPER = Path(__file__).with_name("bag_helper.py")
ROOT = Path(__file__).resolve().parents[2]


def child_env() -> dict[str, str]:
    """Environment of the child processes: localhost discovery, this run's domain id, the project's
    Fast DDS profile (config/fastdds_discovery.xml: heartbeats every 0.1 s, so that
    ``wait_for_all_acked`` in the publisher helpers and at the player's end is quick)."""
    from susp_ros.rosenv import ros_env

    return ros_env()


__all__ = ["HELPER", "by_topic", "child_env", "player", "published", "recorder", "run_helper", "spawn_helper", "susp",
           "wait_until", "wire"]


def wire(data: bytes) -> bytes:
    """The bytes a subscriber receives for ``serialize_message`` output.

    Fast DDS pads a serialized payload with zeros to a multiple of 4 bytes on
    the wire; the recorder stores what it receives, so published CDR bytes
    come back with that padding.
    """
    return data + bytes(-len(data) % 4)


def run_helper(env: Mapping[str, str], *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """Run ``bag_helper.py`` to completion (raises on failure, with its output)."""
    p = subprocess.run([sys.executable, str(HELPER), *args], env=dict(env), capture_output=True, text=True,
                       timeout=timeout)
    assert p.returncode == 0, f"bag_helper {args[0]} failed ({p.returncode}):\n{p.stdout}\n{p.stderr}"
    return p


def spawn_helper(env: Mapping[str, str], *args: str, log: Path) -> subprocess.Popen[bytes]:
    """Start ``bag_helper.py`` in the background."""
    return subprocess.Popen([sys.executable, str(HELPER), *args], env=dict(env), stdout=open(log, "wb"),
                            stderr=subprocess.STDOUT, start_new_session=True)


def recorder(env: Mapping[str, str], out_dir: Path, log: Path, **settings: Any) -> NodeProcess:
    """Start the installed recorder executable (as ``ros2 run susp_ros recorder`` would)."""
    return start_recorder(out_dir, env=env, log=log, **settings)


def player(env: Mapping[str, str], args: Sequence[str], log: Path) -> NodeProcess:
    """Start the installed player executable."""
    return NodeProcess("player", list(args), env=env, log=log)


def susp(env: Mapping[str, str], *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """Run the installed ``susp`` command."""
    exe = Path(sys.executable).with_name("susp")
    return subprocess.run([str(exe), *args], env=dict(env), capture_output=True, text=True, timeout=timeout)


def by_topic(pairs: Sequence[tuple[str, bytes]]) -> dict[str, list[bytes]]:
    """Group (topic, bytes) pairs by topic, keeping order."""
    out: dict[str, list[bytes]] = {}
    for t, d in pairs:
        out.setdefault(t, []).append(d)
    return out


def published(path: Path) -> list[tuple[str, str, bytes]]:
    """What bag_helper published: (topic, type, bytes) in publish order."""
    return [(t, ty, bytes.fromhex(h)) for t, ty, h in json.loads(path.read_text())["messages"]]
