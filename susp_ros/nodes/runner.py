"""``run_node``: the ``main()`` of every susp_ros node: help, start-up checks, spin, a clean and bounded shutdown.

Shutdown, as a terminal and ``ros2 launch`` deliver it: Ctrl-C signals the
whole process group and launch forwards SIGINT to its children again, so a
node gets two SIGINTs a few milliseconds apart.  The first one stops the node
(exit code 0); any later SIGINT or SIGTERM is ignored, up to the process's
exit.  Python's own finalisation resets a signal handled by Python to the
default action (``Py_FinalizeEx`` -> ``_PySignal_Fini``) and then tears the
modules (rclpy, numpy, scipy ...) down: a second SIGINT arriving in that window
killed the node (exit code -2) after a clean shutdown.  So here, after the
node is destroyed and the context shut down, rclpy's signal handlers are
removed and SIGINT / SIGTERM ignored, which finalisation leaves alone.

The shutdown is bounded: from its start (the stop signal, or the end of the
spin) every step must end within ``shutdown_timeout`` wall seconds.  A node
whose middleware hangs (a Fast DDS ``DomainParticipant::set_listener``
spinning in ``rcl_node_fini`` once kept a node at 70 % CPU for minutes, deaf
to SIGINT and SIGTERM) is then ended with the exit code it was going to
return, logged on stderr.  Such a hang holds Python's GIL (rclpy's
``Node.destroy`` does not release it), so besides a watchdog thread a POSIX
timer whose thread is not Python's calls ``_exit`` one second later (glibc;
elsewhere only the thread watches).
"""
from __future__ import annotations

import contextlib
import ctypes
import faulthandler
import io
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from ..errors import SuspError
from ..rosenv import discovery_defaults
from .params import ParamSpec, check_params_files

__all__ = ["run_node", "SHUTDOWN_TIMEOUT", "wants_help", "node_help"]

#: longest wall time from the start of a node's shutdown to its exit [s] (:func:`run_node`)
SHUTDOWN_TIMEOUT = 10.0
#: the line a node whose shutdown overran its bound writes on stderr before it exits
OVERRAN = "shutdown did not finish within"


def run_node(factory: Callable[[], Any], specs: Iterable[ParamSpec], node_name: str,
             args: Sequence[str] | None = None, executor_factory: Callable[[], Any] | None = None,
             spin: Callable[[Any], int] | None = None, prog: str | None = None,
             help_nodes: Mapping[str, Sequence[ParamSpec]] | None = None,
             shutdown_timeout: float = SHUTDOWN_TIMEOUT) -> int:
    """Standard main(): help, validate params files, init, spin, clean shutdown (exit 0 on SIGINT/SIGTERM).

    ``spin(node) -> exit code`` replaces the default ``rclpy.spin`` for nodes that end by themselves.
    A node class with ``drain_on_stop(signum) -> bool`` is asked first at SIGINT / SIGTERM: True, it owes
    an answer (a goal's result) and shuts its context down itself once it is given (rclpy's own signal
    handler, which shuts the context down at once, is then not installed).
    A start-up error is one line ``<prog>: error: ...`` on stderr (``prog`` defaults to ``node_name``)
    and exit code 2.  ``-h`` / ``--help`` anywhere on the command line (also after ``--ros-args``)
    prints :func:`node_help` and returns 0 before anything starts; ``help_nodes`` lists the parameters
    node by node for an executable of several nodes.  The shutdown is bounded by ``shutdown_timeout``
    (module docstring).
    """
    prog = prog or node_name
    argv = list(sys.argv if args is None else args)
    specs = list(specs)
    if wants_help(argv):
        doc = sys.modules[getattr(factory, "__module__", __name__)].__doc__ or ""
        print(node_help(node_name, doc, help_nodes or {node_name: specs}))
        return 0
    try:
        check_params_files(argv, specs, node_name)
    except SuspError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    discovery_defaults(os.environ)
    stop = _StopSignals()
    drains = callable(getattr(factory, "drain_on_stop", None))
    node = None
    code = 0
    try:
        # rclpy's handlers chain to the ones _StopSignals installed (none for a node that drains)
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO if drains else None)
        node = factory()
        stop.attach(node, drains)
        if stop.received or not rclpy.ok():  # a stop signal while the node was being built: to its shutdown
            pass
        elif spin is not None:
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
        code = 2
    except ParameterException as exc:  # an override rclpy rejects that check_params_files let through
        print(f"{prog}: error: bad parameter: {exc}", file=sys.stderr)
        code = 2
    except Exception:
        # SIGINT shuts the context down from the signal handler; an executor that was between its
        # ok() check and building its wait set then fails with RCLError ("failed to initialize wait
        # set: the given context is not valid"), and a KeyboardInterrupt raised inside a callback
        # that rclpy's C++ calls (a /clock time-jump callback) comes out as pybind11's "Unable to
        # convert call argument" error before the context is shut down: that is the shutdown too
        if rclpy.ok() and not stop.received:
            code = 1
            raise
    finally:
        stop.disarm()  # from here on a stop signal raises nothing: the shutdown has begun
        # a context shut down by rclpy's signal thread is a stop signal too, even if its Python handler has not run
        stop.received = stop.received or (node is not None and not rclpy.ok())
        watchdog = _ShutdownWatchdog(shutdown_timeout, code, prog)
        try:
            if node is not None:
                with contextlib.suppress(Exception):  # already shutting down
                    node.destroy_node()
            node = None
            _shutdown_context()
            stop.settle()
        finally:
            watchdog.cancel()
    return code


def _shutdown_context() -> None:
    """Shut the default context down (rclpy.try_shutdown).

    Not destroyed here: destroying the DDS participant now (``Context.destroy`` after a ``gc.collect``)
    cost 0.2-0.5 s per node and took the graph's nodes past 2 s to exit on a loaded machine; at exit it
    costs nothing (Python does not free it) and the ignored stop signals (:meth:`_StopSignals.settle`)
    cover the interpreter's finalisation.
    """
    rclpy.try_shutdown()


class _StopSignals:
    """Remember that SIGINT / SIGTERM arrived; the first one raises KeyboardInterrupt while the node runs.

    Not while the node is being built (before :meth:`attach`): an exception out of its constructor would
    leave its threads (a :class:`~.lane.Lane`'s) running with no node to destroy, and a node aborted at
    exit ('terminate called without an active exception', the plant SIGINTed just before its action
    server was up); the stop then follows as soon as the node exists.

    rclpy's signal handler shuts the context down from a separate thread and then calls the handler
    that was installed before ``rclpy.init``: this one, so the main thread knows a stop was asked for
    even before the context is invalid.  Later signals, and any signal once the shutdown has begun
    (:meth:`disarm`), only count.
    """

    def __init__(self) -> None:
        self.received = False
        self.drain: Callable[[int], bool] | None = None
        self.begin: Callable[[], None] | None = None  # the node logs on the console only from the first signal
        self._armed = True
        self._attached = False
        self._main = threading.current_thread() is threading.main_thread()
        self._old: dict[int, Any] = {}
        if not self._main:
            return  # signal handlers can only be set in the main thread (in-process tests)
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: Any) -> None:
        first = not self.received
        self.received = True
        if self.begin is not None:
            self.begin()
        if self._armed and self.drain is not None and self.drain(signum):
            return  # the node answers what it owes, then shuts its context down
        if first and self._armed and self._attached:
            raise KeyboardInterrupt

    def attach(self, node: Any, drains: bool) -> None:
        """Tell ``node`` of the first signal: a node that drains answers what it owes (``drain_on_stop``);
        any other logs on the console only from then on (``begin_stop``), since rclpy's signal thread shuts
        its context down, and /rosout with it."""
        if drains:
            self.drain = node.drain_on_stop
        else:
            self.begin = getattr(node, "begin_stop", None)
        self._attached = True

    def disarm(self) -> None:
        """No KeyboardInterrupt any more (the shutdown's own steps must not be interrupted)."""
        self._armed = False

    def settle(self) -> None:
        """After the shutdown: rclpy's handlers out of the chain; then, if a stop signal came, ignore further
        ones up to the process's exit (a second Ctrl-C must not turn a clean exit into death by SIGINT),
        else the handlers of before :func:`run_node`.

        rclpy's handlers are removed through rclpy first: overwriting them while still installed
        aborted a node at exit once ('terminate called without an active exception').
        """
        if not self._main:
            return
        from rclpy.signals import uninstall_signal_handlers

        uninstall_signal_handlers()
        for sig, old in self._old.items():
            signal.signal(sig, signal.SIG_IGN if self.received else old)


class _ShutdownWatchdog:
    """End the process with ``code`` if the shutdown has not finished within ``timeout`` wall seconds.

    A daemon thread logs and calls ``os._exit``; in case the hang holds the GIL, faulthandler's C thread
    dumps every thread's stack on stderr half a second later and a POSIX timer (its own native thread)
    calls ``_exit`` one second later.  :meth:`cancel` disarms all three.
    """

    def __init__(self, timeout: float, code: int, prog: str) -> None:
        self._done = threading.Event()
        self._timer = _native_exit_timer(timeout + 1.0, code)
        if self._timer is not None:
            _dump_stacks_later(timeout + 0.5)
        self._thread = threading.Thread(target=self._watch, args=(timeout, code, prog), name="shutdown_watchdog",
                                        daemon=True)
        self._thread.start()

    def _watch(self, timeout: float, code: int, prog: str) -> None:
        if self._done.wait(timeout):
            return
        with contextlib.suppress(Exception):
            sys.stderr.write(f"[{prog}] {OVERRAN} {timeout:g} s (the middleware did not return); "
                             f"exiting with code {code}\n")
            sys.stderr.flush()
            sys.stdout.flush()
        os._exit(code)

    def cancel(self) -> None:
        self._done.set()
        if self._timer is not None:
            self._timer.cancel()
            faulthandler.cancel_dump_traceback_later()
            self._timer = None


def _dump_stacks_later(delay: float) -> None:
    """faulthandler's stack dump after ``delay`` s on the process's stderr, where it has a file descriptor.

    Under a caller that replaced ``sys.stderr`` (pytest's capture, an in-process ``susp bag play``) the
    dump goes to the original stderr, or nowhere: it must never raise, since the exit timer is armed
    by then and would outlive a failed start of the watchdog.
    """
    for f in (sys.stderr, sys.__stderr__):
        if f is None:
            continue
        try:
            faulthandler.dump_traceback_later(delay, exit=False, file=f)
            return
        except (AttributeError, ValueError, OSError, io.UnsupportedOperation):
            continue


class _NativeTimer:
    """A ``timer_create(SIGEV_THREAD)`` timer whose expiry calls libc's ``_exit(code)`` in a native thread."""

    def __init__(self, libc: Any, timer_id: Any) -> None:
        self._libc, self._id = libc, timer_id

    def cancel(self) -> None:
        with contextlib.suppress(Exception):
            self._libc.timer_delete(self._id)


class _SigvalU(ctypes.Union):
    _fields_ = [("sival_int", ctypes.c_int), ("sival_ptr", ctypes.c_void_p)]


class _SigevThread(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("attribute", ctypes.c_void_p)]


class _SigevUn(ctypes.Union):
    _fields_ = [("pad", ctypes.c_int * 12), ("tid", ctypes.c_int), ("thread", _SigevThread)]


class _Sigevent(ctypes.Structure):  # struct sigevent of Linux (64 bytes)
    _fields_ = [("value", _SigvalU), ("signo", ctypes.c_int), ("notify", ctypes.c_int), ("un", _SigevUn)]


class _Timespec(ctypes.Structure):
    _fields_ = [("sec", ctypes.c_long), ("nsec", ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [("interval", _Timespec), ("value", _Timespec)]


_SIGEV_THREAD = 2
_CLOCK_MONOTONIC = 1


def _native_exit_timer(delay: float, code: int) -> _NativeTimer | None:
    """Arm a timer that calls ``_exit(code)`` after ``delay`` s from a thread of its own (Linux, glibc);
    None where that is not available."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        ev = _Sigevent()
        ev.notify = _SIGEV_THREAD
        ev.value.sival_int = code  # the notify function gets the union sigval: _exit(int) reads the int
        ev.un.thread.function = ctypes.cast(libc._exit, ctypes.c_void_p).value
        timer_id = ctypes.c_void_p()
        if libc.timer_create(_CLOCK_MONOTONIC, ctypes.byref(ev), ctypes.byref(timer_id)) != 0:
            return None
        sec = int(delay)
        spec = _Itimerspec(_Timespec(0, 0), _Timespec(sec, int((delay - sec) * 1e9)))
        if libc.timer_settime(timer_id, 0, ctypes.byref(spec), None) != 0:
            libc.timer_delete(timer_id)
            return None
        return _NativeTimer(libc, timer_id)
    except (OSError, AttributeError):
        return None


# -- help ----------------------------------------------------------------------------------------------

def wants_help(argv: Sequence[str]) -> bool:
    """``-h`` or ``--help`` among the arguments (before or after ``--ros-args``, where rcl would refuse it)."""
    return any(a in ("-h", "--help") for a in argv[1:])


def _type_name(default: Any) -> str:
    for t, name in ((bool, "bool"), (int, "integer"), (float, "double"), (str, "string")):
        if isinstance(default, t):
            return name
    return "string array" if isinstance(default, list) else type(default).__name__


def _spec_line(s: ParamSpec) -> str:
    flags = ", read-only" if s.read_only else ""
    text = f"  {s.name} ({_type_name(s.default)}{flags}) = {s.default!r}\n      {s.description}"
    if s.choices:
        text += f"\n      one of: {', '.join(s.choices)}"
    elif isinstance(s.default, int | float) and not isinstance(s.default, bool):
        from ..core.rules import RULES

        rule = RULES.get(s.name) if s.by_core else None
        with contextlib.suppress(Exception):
            text += f"\n      range: {(rule or s.rule()).describe()}"
    return text


def node_help(node_name: str, doc: str, params: Mapping[str, Sequence[ParamSpec]]) -> str:
    """The ``-h`` text of an executable: usage, what it does (``doc``), its topics, its parameters with units."""
    from ..topics import node_interfaces

    lines = [f"usage: ros2 run susp_ros {node_name} [-h] [--ros-args [-r __ns:=/NS] [-p NAME:=VALUE ...] "
             "[--params-file FILE ...]]", "", doc.strip(), ""]
    for name, specs in params.items():
        head = f"node {name}: " if len(params) > 1 else ""
        ifaces = node_interfaces(name)
        if ifaces:
            lines.append(f"{head}topics, services and actions (relative names resolve in the node's namespace):")
            lines += [f"  {kind:<14} {what}" for kind, names in ifaces.items() for what in names]
            lines.append("")
        lines.append(f"{head}parameters ([unit]; ros2 param describe /{name} NAME says the same):")
        lines += [_spec_line(s) for s in specs]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
