"""Two network namespaces joined by a veth pair: two "hosts" on one machine, for tests and benchmarks.

Needs root and ``ip netns`` (iproute2).  Everything lives inside the two namespaces it
creates (addresses 10.213.N.1/30 and .2/30, a multicast route for DDS discovery on the veth)
and is removed on exit, also after an error: deleting a namespace deletes its veth end and with it
the pair.  No ROS import here.
"""
from __future__ import annotations

import contextlib
import os
import subprocess
from collections.abc import Iterator, Sequence

from .errors import NetnsError

__all__ = ["two_hosts", "in_netns"]


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True, timeout=30)


@contextlib.contextmanager
def two_hosts(tag: str | None = None) -> Iterator[tuple[str, str]]:
    """Create namespaces ``susp_a<tag>`` and ``susp_b<tag>`` joined by a veth pair; yield their names.

    Raises
    ------
    NetnsError
        If not root or ``ip netns add`` is refused (nothing is left behind).
    """
    if os.geteuid() != 0:
        raise NetnsError("network namespaces need root (ip netns)")
    tag = tag or str(os.getpid() % 100000)
    a, b = f"susp_a{tag}", f"susp_b{tag}"
    net = 10 + os.getpid() % 240
    made: list[str] = []
    try:
        try:
            _ip("netns", "add", a)
        except FileNotFoundError as exc:
            raise NetnsError(f"no ip command: {exc}") from None
        except subprocess.CalledProcessError as exc:
            raise NetnsError(f"ip netns add refused: {exc.stderr.strip()}") from None
        made.append(a)
        _ip("netns", "add", b)
        made.append(b)
        _ip("link", "add", "va", "netns", a, "type", "veth", "peer", "name", "vb", "netns", b)
        for ns, dev, addr in ((a, "va", f"10.213.{net}.1/30"), (b, "vb", f"10.213.{net}.2/30")):
            _ip("-n", ns, "addr", "add", addr, "dev", dev)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", dev, "up")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)  # DDS discovery multicast
        yield a, b
    finally:
        for ns in made:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)


def in_netns(ns: str, argv: Sequence[str]) -> list[str]:
    """``argv`` run inside network namespace ``ns`` (``ip netns exec`` replaces itself with it)."""
    return ["ip", "netns", "exec", ns, *argv]
