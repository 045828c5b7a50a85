"""``run_node``: the ``main()`` of every susp_ros node: start-up checks, spin, clean shutdown."""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ..errors import SuspError
from ..rosenv import discovery_defaults
from .params import ParamSpec, check_params_files

__all__ = ["run_node"]


def run_node(factory: Callable[[], Node], specs: Iterable[ParamSpec], node_name: str,
             args: Sequence[str] | None = None, executor_factory: Callable[[], Any] | None = None,
             spin: Callable[[Any], int] | None = None, prog: str | None = None) -> int:
    """Standard main(): validate params files, init, spin, clean shutdown (exit 0 on SIGINT/SIGTERM).

    ``spin(node) -> exit code`` replaces the default ``rclpy.spin`` for nodes that end by themselves.
    A node class with ``drain_on_stop(signum) -> bool`` is asked first at SIGINT / SIGTERM: True, it owes
    an answer (a goal's result) and shuts its context down itself once it is given (rclpy's own signal
    handler, which shuts the context down at once, is then not installed).
    A start-up error is one line ``<prog>: error: ...`` on stderr (``prog`` defaults to ``node_name``)
    and exit code 2.
    """
    prog = prog or node_name
    argv = list(sys.argv if args is None else args)
    try:
        check_params_files(argv, list(specs), node_name)
    except SuspError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    discovery_defaults(os.environ)
    stop = _StopSignals()
    drains = callable(getattr(factory, "drain_on_stop", None))
    # rclpy's handlers chain to the ones _StopSignals installed
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO if drains else None)
    node = None
    code = 0
    try:
        node = factory()
        if drains:
            stop.drain = node.drain_on_stop  # type: ignore[attr-defined]
        if spin is not None:
            code = spin(node)
        elif executor_factory is None:
            rclpy.spin(node)
        else:
            ex = executor_factory()
            ex.add_node(node)
            ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SuspError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except ParameterException as exc:  # an override rclpy rejects that check_params_files let through
        print(f"{prog}: error: bad parameter: {exc}", file=sys.stderr)
        return 2
    except Exception:
        # SIGINT shuts the context down from the signal handler; an executor that was between its
        # ok() check and building its wait set then fails with RCLError ("failed to initialize wait
        # set: the given context is not valid"), and a KeyboardInterrupt raised inside a callback
        # that rclpy's C++ calls (a /clock time-jump callback) comes out as pybind11's "Unable to
        # convert call argument" error before the context is shut down: that is the shutdown too
        if rclpy.ok() and not stop.received:
            raise
    finally:
        if node is not None:
            with contextlib.suppress(Exception):  # already shutting down
                node.destroy_node()
        rclpy.try_shutdown()
        # the handlers stay: rclpy's own, chained to ours, may still be installed (a context shut down by
        # the signal is not uninstalled by try_shutdown), and overwriting them under it aborted the
        # optimizer at exit once ('terminate called without an active exception')
    return code


class _StopSignals:
    """Remember that SIGINT / SIGTERM arrived (then raise KeyboardInterrupt, as Python's default does).

    rclpy's signal handler shuts the context down from a separate thread and then calls the handler
    that was installed before ``rclpy.init``: this one, so the main thread knows a stop was asked for
    even before the context is invalid.
    """

    def __init__(self) -> None:
        self.received = False
        self.drain: Callable[[int], bool] | None = None
        if threading.current_thread() is not threading.main_thread():
            return  # signal handlers can only be set in the main thread (in-process tests)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: Any) -> None:
        first = not self.received
        self.received = True
        if self.drain is not None and self.drain(signum):
            return  # the node answers what it owes, then shuts its context down
        if first:
            raise KeyboardInterrupt

