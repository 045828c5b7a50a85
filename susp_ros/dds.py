"""DDS matching and acknowledgement waits shared by the nodes and the bag player: the one place.

A reliable, volatile publisher never resends what it published before a
subscriber matched, and repairs lost samples only while it lives.  So a
publisher waits until it has matched every subscriber the ROS graph already
shows before its first message (:func:`wait_matched`, :class:`MatchWait` for an
``async`` caller), and until its readers acknowledged everything before it is
done (:func:`flush`).  No ROS import at module level: the arguments are
rclpy nodes and publishers.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from .topics import GRAPH_NODES

__all__ = ["unmatched", "MatchWait", "wait_matched", "wait_subscribers", "flush", "GRAPH_READERS", "POLL",
           "NODE_NAME_UNKNOWN"]

#: seconds between two looks at the graph while waiting (matching runs in DDS threads)
POLL = 0.01

#: nodes of the episode graph: by the time an episode ends they have consumed every message of it
#: that they need (the plant cannot finish without its inputs, iso_metrics not without every state)
GRAPH_READERS = frozenset(GRAPH_NODES)

#: the node name the ROS graph gives an endpoint DDS has announced before its participant told which
#: node it belongs to (rmw_dds_common's placeholder; the real name follows a moment later)
NODE_NAME_UNKNOWN = "_NODE_NAME_UNKNOWN_"


def unmatched(node: Any, pubs: Sequence[tuple[Any, str]]) -> list[str]:
    """Topics whose publisher has not yet matched every subscriber the graph already shows.

    ``pubs`` holds ``(publisher, topic)`` pairs; the topic is what is reported.
    A context shut down meanwhile leaves nothing to wait for (an empty list).
    """
    try:
        # the publisher's own (expanded and remapped) name: count_subscribers() does not remap
        return [t for pub, t in pubs if pub.get_subscription_count() < node.count_subscribers(pub.topic_name)]
    except RuntimeError:  # rclpy's RCLError / InvalidHandle: the context shut down meanwhile
        return []


class MatchWait:
    """One wait until :func:`unmatched` is empty, asked step by step (:meth:`pending`), so that a
    coroutine can ``await`` between the steps while a thread sleeps (:func:`wait_matched`).

    Parameters
    ----------
    node, pubs : as :func:`unmatched`
    timeout : longest wait [s]; <= 0: do not wait
    settle : the graph must have shown every subscriber matched for this long [s] (at most ``timeout``),
        so that subscribers still being discovered count; 0: done as soon as all are matched
    """

    def __init__(self, node: Any, pubs: Sequence[tuple[Any, str]], timeout: float, settle: float = 0.0) -> None:
        self._node = node
        self._pubs = list(pubs)
        self._timeout = timeout
        self._settle = min(settle, timeout)
        self._end = time.monotonic() + timeout
        self._clear_since: float | None = None
        #: the topics unmatched at the last look (those left at the timeout once :meth:`pending` is False)
        self.late: list[str] = []

    def pending(self) -> bool:
        """Look at the graph once; True while the caller should wait :data:`POLL` s and ask again."""
        if self._timeout <= 0:
            return False
        now = time.monotonic()
        self.late = unmatched(self._node, self._pubs)
        if self.late:
            self._clear_since = None
        elif self._clear_since is None:
            self._clear_since = now
        if self._clear_since is not None and now - self._clear_since >= self._settle:
            return False
        return now < self._end


def wait_matched(node: Any, pubs: Sequence[tuple[Any, str]], timeout: float = 3.0, *, settle: float = 0.0,
                 stop: Callable[[], bool] | None = None) -> list[str]:
    """Block (at most ``timeout`` s) until :func:`unmatched` is empty (see :class:`MatchWait`).

    Returns
    -------
    The topics still unmatched at the timeout (empty when all matched, or when ``stop()`` became true).
    """
    wait = MatchWait(node, pubs, timeout, settle)
    while wait.pending():
        if stop is not None and stop():
            return []
        time.sleep(POLL)
    return wait.late


def wait_subscribers(pubs: Sequence[Any], count: int, timeout: float,
                     stop: Callable[[], bool] | None = None) -> bool:
    """Wait (at most ``timeout`` s) until every publisher in ``pubs`` has ``count`` matched subscribers.

    Returns
    -------
    True when they have (or ``count`` is 0), False on timeout or when ``stop()`` became true.
    """
    end = time.monotonic() + timeout
    while count and any(p.get_subscription_count() < count for p in pubs):
        if (stop is not None and stop()) or time.monotonic() > end:
            return False
        time.sleep(POLL)
    return True


def flush(node: Any, pubs: Sequence[tuple[Any, str]], timeout: float, what: str = "") -> list[str]:
    """Wait (at most ``timeout`` wall seconds in all) until every matched reader acknowledged ``pubs``' messages.

    A node calls this when its part of an episode is over, before the episode
    is reported done, so that a recorder or ``ros2 topic echo`` has every
    message even if the node is stopped right afterwards (a reliable writer
    repairs lost samples only while it lives).  Topics read only by
    :data:`GRAPH_READERS` are skipped (acknowledgements come with the writer's
    next heartbeat, up to 0.1 s with config/fastdds_discovery.xml).  Returns
    the topics not acknowledged in time (a stalled subscriber) and warns about them.
    """
    from rclpy.duration import Duration

    if timeout <= 0:
        return []
    end = time.monotonic() + timeout
    late: list[str] = []
    for pub, topic in pubs:
        try:
            readers = node.get_subscriptions_info_by_topic(pub.topic_name)
        except Exception:  # noqa: BLE001 - shutting down
            return late
        if all(r.node_name in GRAPH_READERS for r in readers):
            continue
        left = end - time.monotonic()
        try:
            ok = left > 0 and pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        except Exception:  # noqa: BLE001 - shutting down
            return late
        if not ok:
            late.append(topic)
    if late:
        node.get_logger().warning(f"{what}{', '.join(late)}: not acknowledged by every matched subscriber within "
                                  f"{timeout:g} s (a stalled subscriber?); going on")
    return late
