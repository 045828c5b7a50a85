"""The ``susp`` command: one entry point, one module per sub-command family.

Each module listed in :data:`SUBCOMMANDS` has ``register(subparsers)`` that
adds its sub-commands; each sub-command sets ``func(args) -> int``.
Errors of the project (:class:`~susp_ros.errors.SuspError`) are printed
as one line, never as a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

from .errors import SuspError

__all__ = ["main", "SUBCOMMANDS"]

#: modules that register sub-commands, in help order
SUBCOMMANDS: tuple[str, ...] = (
    "susp_ros.commands.eval_cmd",    # susp eval
    "susp_ros.commands.freq_cmd",    # susp freq
    "susp_ros.commands.sim_cmd",     # susp sim
    "susp_ros.commands.optimize_cmd",  # susp optimize
    "susp_ros.commands.sweep_cmd",   # susp sweep
    "susp_ros.commands.bag_cmd",     # susp bag info|play|metrics|plot|recover
    "susp_ros.commands.demo_cmd",    # susp demo
)


class _OneLineParser(argparse.ArgumentParser):
    """A bad command line is one line on stderr and exit code 2, as every other refused input."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _OneLineParser(prog="susp", description="susp_ros: 8-DOF full-car suspension simulation "
                       "and design optimisation (ROS 2 Jazzy)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_OneLineParser)
    sub.required = True
    for mod in SUBCOMMANDS:
        try:
            m = importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name == mod:  # sub-command family not built yet
                continue
            raise
        m.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SuspError as exc:
        print(f"susp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print(f"susp {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        # rclpy turns SIGINT/SIGTERM into ExternalShutdownException once it is initialised
        if type(exc).__name__ == "ExternalShutdownException":
            print(f"susp {args.command}: interrupted", file=sys.stderr)
            return 130
        raise


if __name__ == "__main__":
    sys.exit(main())
