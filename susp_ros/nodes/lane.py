"""The executor lane of a node's 1 kHz lockstep subscriptions, and the one ``take_message`` loop."""
from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable
from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile

__all__ = ["Lane", "take_queued"]


def take_queued(sub: Any, callback: Callable[[Any], None], *, limit: int | None = None,
                stop: Callable[[], bool] | None = None, quiet: bool = False) -> int:
    """Take the messages queued on subscription ``sub`` and call ``callback`` on each; how many.

    At most ``limit`` (None: until the queue is empty or ``stop()`` is true).
    rclpy's executor takes one message per wake-up and rebuilds its wait set
    each time; taking the whole queue at once is what lets a Python node keep
    up with 1 kHz topics (:class:`Lane`) and a recorder with 80000+ messages/s.
    rclpy has no public API for it: this uses ``take_message`` on the
    subscription's handle, the call ``rclpy.wait_for_message`` makes, and is
    the one place that does.  With ``quiet`` a failing take (the subscription
    destroyed at shutdown) ends the loop; otherwise it raises.
    """
    n = 0
    while limit is None or n < limit:
        if stop is not None and stop():
            break
        try:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
        except Exception:  # noqa: BLE001 - subscription destroyed at shutdown
            if quiet:
                break
            raise
        if taken is None:
            break
        callback(taken[0])
        n += 1
    return n


class _LaneGroup(CallbackGroup):
    """Callback group of the entities a :class:`Lane` serves: no executor ever runs them."""

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        return None


class Lane:
    """The fast path for a node's 1 kHz lockstep subscriptions, served by its own thread.

    rclpy's executor rebuilds its wait set from every entity of a node on each
    wake-up; with the parameter services, action server and clients of a full
    node, its Python overhead per callback is several times the cost of a plant
    step.  The lockstep subscriptions therefore belong to the node itself (so
    ``ros2 node info`` lists them, and a ``__node`` remap renames them with
    it) but sit in a callback group that executors skip
    (:meth:`CallbackGroup.can_execute` is False, which rclpy's executors
    honour), and this lane waits on them with one fixed ``rcl`` wait set, the
    pattern of rclpy's own ``wait_for_message``, then takes every queued message
    (:func:`take_queued`) and calls the subscription's callback.  rclpy has no
    public wait-set API, so the lane uses ``rclpy_implementation.WaitSet``;
    this class is the one place that does.  Callbacks run in the lane's thread;
    the node guards shared state with :attr:`lock`.  Publishers need nothing
    special: the node's own publishers are thread-safe.
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.group = _LaneGroup()
        self.lock = threading.RLock()
        self._stop = threading.Event()
        self._subs: list[Any] = []
        self._gc: Any = None
        self._thread = threading.Thread(target=self._spin, name=f"{node.get_name()}_lane", daemon=True)

    def subscribe(self, msg_type: Any, topic: str, callback: Callable[[Any], None], qos: QoSProfile,
                  **kw: Any) -> Any:
        """Create a subscription of the node served by this lane (call before :meth:`start`)."""
        sub = self.node.create_subscription(msg_type, topic, callback, qos, callback_group=self.group, **kw)
        self._subs.append(sub)
        return sub

    def start(self) -> None:
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.guard_condition import GuardCondition
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        ctx = self.node.context
        try:  # the context may already be shut down (a stop signal while the node was being built)
            self._gc = GuardCondition(None, None, context=ctx)
            ws = _rclpy.WaitSet(len(self._subs), 1, 0, 0, 0, 0, ctx.handle)
            while not self._stop.is_set() and ctx.ok():
                ws.clear_entities()
                for sub in self._subs:
                    ws.add_subscription(sub.handle)
                ws.add_guard_condition(self._gc.handle)
                ws.wait(100_000_000)  # 0.1 s: re-check stop / shutdown
                ready = ws.get_ready_entities("subscription")
                for sub in self._subs:
                    if sub.handle.pointer in ready:
                        take_queued(sub, sub.callback, stop=self._stop.is_set)
        except (ExternalShutdownException, KeyboardInterrupt, RuntimeError):
            pass
        except Exception as exc:  # noqa: BLE001 - rcl errors at shutdown
            if ctx.ok() and not self._stop.is_set():
                self.node.get_logger().error(f"lockstep lane stopped: {type(exc).__name__}: {exc}")

    def destroy(self) -> None:
        """Stop the thread (before the node's entities are destroyed)."""
        self._stop.set()
        gc = self._gc
        if gc is not None:
            with contextlib.suppress(Exception):  # context already shut down
                gc.trigger()
        if self._thread.is_alive():
            # the wait times out every 0.1 s and the guard condition wakes it at once; the node's
            # subscriptions must outlive the thread's last take, so wait for it (bounded, for a wedged rmw)
            self._thread.join(timeout=5.0)
