"""``player`` node: publishes a bag's messages back onto their topics, like ``ros2 bag play``.

Run it with ``ros2 run susp_ros player --ros-args -p bag:=bags/episode_1.mcap``
(or ``.venv/lib/susp_ros/player FILE``, or ``susp bag play FILE``).  It
plays the bag once (or forever with ``loop``) and exits with code 0; SIGINT
and SIGTERM stop it cleanly (code 0).  A bag that cannot be read gives one
error line naming the file and exit code 2.

Its parameters (all read-only), with units and ranges: ``player -h``.
"""
from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Sequence
from typing import Any

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.utilities import remove_ros_args

from ..bag.player import Player, PlayOptions, PlayReport
from ..errors import ConfigError
from .base import SuspNode
from .params import ParamSpec, node_specs
from .runner import run_node, wants_help

__all__ = ["PlayerNode", "main", "run_player", "SPECS"]

NODE_NAME = "player"

SPECS: list[ParamSpec] = node_specs("player")
#: the ``topics`` parameter ([""], the default, plays every topic of the bag)
TOPICS_SPEC = next(s for s in SPECS if s.name == "topics")


class PlayerNode(SuspNode):
    """Owns the publishers of one bag; :meth:`run` plays it in the calling thread.

    Args:
        bag: Bag path overriding the ``bag`` parameter (e.g. from the command line).
        options: Options overriding the parameters (``susp bag play``).
    """

    def __init__(self, bag: str | None = None, options: PlayOptions | None = None, **kw: Any) -> None:
        super().__init__(NODE_NAME, SPECS, **kw)
        p = self.snapshot()
        path = bag or p["bag"]
        if not path:
            raise ConfigError("no bag given (parameter 'bag' or first argument)")
        self.options = options or PlayOptions(
            rate=float(p["rate"]), loop=bool(p["loop"]), start_offset=float(p["start_offset"]),
            clock_hz=float(p["clock"]), topics=self._topics_parameter(),
            delay=float(p["delay"]), wait_for_subscribers=int(p["wait_for_subscribers"]),
            wait_timeout=float(p["wait_timeout"]), match_timeout=float(p["match_timeout"]),
            ack_timeout=float(p["ack_timeout"]))
        try:
            self.player = Player(self, path, self.options)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        for t, why in self.player.report.skipped.items():
            self.get_logger().warning(f"not playing {t}: {why}")
        self.get_logger().info(f"playing {self.player.reader.path}: {len(self.player.topics)} topic(s), "
                               f"{self.player.reader.duration / 1e9:.3f} s at rate {self.options.rate:g}")

    def _topics_parameter(self) -> tuple[str, ...]:
        # a declared value (a parameter dump holds it): [""] plays every topic
        return tuple(t for t in self.get_parameter("topics").value or () if t)

    def run(self) -> PlayReport:
        """Play until done or until the context shuts down (SIGINT / SIGTERM)."""
        ctx = self.context
        report = self.player.play(lambda: not ctx.ok())
        self.get_logger().info(f"published {report.published} message(s) in {report.wall_s:.3f} s "
                               f"(max lateness {report.max_late_s * 1e3:.2f} ms)"
                               + (", stopped" if report.stopped else ""))
        return report

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        try:
            self.player.close()
        finally:
            super().destroy_node()


class _BackgroundSpin:
    """Serve parameter and graph requests in a thread while the main thread plays."""

    def __init__(self, node: PlayerNode) -> None:
        self._ex = SingleThreadedExecutor(context=node.context)
        self._ex.add_node(node)
        self._thread = threading.Thread(target=self._spin, name="player-spin", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        with contextlib.suppress(ExternalShutdownException, KeyboardInterrupt):
            self._ex.spin()

    def stop(self) -> None:
        """Stop spinning and wait for the thread."""
        self._ex.shutdown(timeout_sec=1.0)
        self._thread.join(timeout=1.0)


def run_player(bag: str | None = None, options: PlayOptions | None = None,
               args: Sequence[str] | None = None, prog: str = NODE_NAME) -> int:
    """Init rclpy, play ``bag`` (or the ``bag`` parameter), shut down; the exit code (:func:`run_node`).

    Returns 0 when the bag was played or playback was interrupted by
    SIGINT / SIGTERM; 2 (with one line ``<prog>: error: ...`` on stderr) for a
    bad bag or parameter.
    """
    # the bag is read in a thread: hand the GIL over every 0.5 ms (default 5 ms), so that
    # parsing the next chunk delays a due message by well under a millisecond
    sys.setswitchinterval(0.0005)
    return run_node(lambda: PlayerNode(bag=bag, options=options), SPECS, NODE_NAME, args,
                    spin=_play, prog=prog)


def _play(node: PlayerNode) -> int:
    """Play in this thread while parameter and graph requests are served in another."""
    spin = _BackgroundSpin(node)
    try:
        node.run()
    finally:
        spin.stop()
    return 0


def main(args: Sequence[str] | None = None) -> int:
    """Console script: ``player [FILE] [--ros-args -p bag:=FILE -p rate:=2.0 ...]``."""
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):  # run_node prints it (remove_ros_args refuses --ros-args --help)
        return run_player(args=argv)
    rest = remove_ros_args(argv)[1:]
    return run_player(bag=rest[0] if rest else None, args=argv)
