"""``susp bag``: record, inspect, replay, re-evaluate and repair MCAP bags of trials.

Sub-commands: ``info``, ``play``, ``metrics``, ``plot``, ``recover``, ``record``.
Every file problem is a :class:`~susp_ros.errors.BagError` naming the
file, printed by the CLI as one line (exit code 2).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["register", "info_dict", "format_info"]


def register(sub: Any) -> None:
    """Add ``susp bag ...`` to the CLI."""
    p = sub.add_parser("bag", help="MCAP bags of trials: info, play, metrics, plot, recover, record",
                       description="Inspect, replay, re-evaluate and repair MCAP bags recorded by the "
                                   "recorder node (or by rosbag2).")
    bag = p.add_subparsers(dest="bag_command", metavar="BAG_COMMAND")
    bag.required = True

    i = bag.add_parser("info", help="topics, types, counts, duration, trial design and metrics")
    i.add_argument("file", help=".mcap file (or rosbag2 bag directory)")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=run_info)

    pl = bag.add_parser("play", help="publish the bag's messages with their original timing",
                        description="Publish a bag's messages onto their topics with their recorded timing "
                                    "(like ros2 bag play); SIGINT stops.")
    pl.add_argument("file")
    from ..parameters import add_flags
    add_flags(pl, "bag play")  # the player's --rate, --loop, --start-offset, --delay, --wait-*, --ack-timeout
    pl.add_argument("--clock", type=float, nargs="?", const=100.0, default=0.0, metavar="HZ",
                    help="publish /clock with the bag time at HZ (default 100 Hz when given)")
    pl.add_argument("--topics", nargs="+", default=(), metavar="TOPIC", help="only these topics")
    pl.set_defaults(func=run_play)

    m = bag.add_parser("metrics", help="recompute the episode's metrics from its recorded states",
                       description="Rebuild x, q, f from /vehicle_state, take design and mode from the bag's "
                                   "trial record, and compute every metric with the core "
                                   "(same keys as susp eval --json).")
    m.add_argument("file")
    m.add_argument("--json", action="store_true", help="print one JSON object (as susp eval --json)")
    m.add_argument("--episode", type=int, default=None, help="episode id (bags holding several)")
    m.add_argument("--design", default=None, help="design preset or YAML (default: the bag's trial record)")
    m.add_argument("--mode", choices=("passive", "active"), default=None, help="default: the bag's trial record")
    m.add_argument("--params-file", action="append", default=[], metavar="YAML",
                   help="vehicle.* / road.* parameters of the episode, if not the defaults (may repeat)")
    m.set_defaults(func=run_metrics)

    pt = bag.add_parser("plot", help="time-history figures of the recorded episode")
    pt.add_argument("file")
    pt.add_argument("--out", type=Path, default=None, metavar="DIR", help="output directory (default: next to FILE)")
    pt.add_argument("--episode", type=int, default=None)
    pt.set_defaults(func=run_plot)

    an = bag.add_parser("animate", help="side and rear views of the car over the road (GIF, or MP4 with ffmpeg)",
                        description="Animate the recorded episode of BAG (and of BAG2 beside it, on the same time "
                                    "axis): side view and rear view of the car over the road, the seat acceleration "
                                    "below. Frame k shows the recorded state nearest to t = k / fps.")
    an.add_argument("file")
    an.add_argument("file2", nargs="?", default=None, metavar="BAG2")
    an.add_argument("-o", "--out", type=Path, required=True, metavar="FILE", help="FILE.gif (Pillow) or FILE.mp4")
    an.add_argument("--fps", type=float, default=10.0, help="frames per second of sim time (default 10)")
    an.add_argument("--dpi", type=int, default=60, help="resolution of the frames (default 60)")
    an.add_argument("--exaggerate", type=float, default=5.0,
                    help="vertical scale of displacements and angles in the drawing (default 5; 1 = true scale)")
    an.add_argument("--end", type=float, default=None, help="last sim time to show (s; default: the episode's end)")
    an.add_argument("--episode", type=int, default=None, help="episode id (bags holding several)")
    an.add_argument("--speed", type=float, default=None,
                    help="forward speed (m/s) for the road under the car (default: the trial's road, else 20)")
    an.set_defaults(func=run_animate)

    r = bag.add_parser("recover", help="recover the complete chunks of a killed recording",
                       description="Write every complete chunk of IN (e.g. left by a recorder killed with "
                                   "SIGKILL) into OUT, a complete bag (default IN.recovered.mcap).")
    r.add_argument("input", metavar="IN")
    r.add_argument("output", metavar="OUT", nargs="?", default=None)
    r.set_defaults(func=run_recover)

    rec = bag.add_parser("record", help="run the recorder node in this process until SIGINT",
                         description="Record the episode topics (or --topics) into per-episode bags "
                                     "(the recorder node; SIGINT/SIGTERM close the bags).")
    rec.add_argument("-o", "--output-dir", default="bags", help="directory of the per-episode bags")
    rec.add_argument("--output", default=None, metavar="FILE", help="one file for everything instead")
    rec.add_argument("--topics", nargs="+", default=None, metavar="TOPIC", help="'name' or 'name:pkg/msg/Type'")
    rec.add_argument("--compression", choices=("zstd", "lz4", "none"), default=None)
    rec.set_defaults(func=run_record)


# -- info ------------------------------------------------------------------
def _qos_summary(qos_yaml: str) -> str:
    import yaml

    try:
        items = yaml.safe_load(qos_yaml) if qos_yaml else []
    except yaml.YAMLError:
        return "?"
    if not items:
        return ""
    parts = sorted({f"{q.get('reliability', '?')}/{q.get('durability', '?')}" for q in items if isinstance(q, dict)})
    return ", ".join(parts)


def info_dict(path: str) -> dict[str, Any]:
    """Everything ``susp bag info`` shows, as a JSON-ready dict.

    Raises:
        BagError: The bag cannot be read.
    """
    from ..bag.reader import BagReader

    with BagReader(path) as r:
        trials = r.trials()
        return {
            "file": str(r.path),
            "bytes": r.path.stat().st_size,
            "profile": r.profile,
            "library": r.library,
            "messages": r.message_count,
            "chunks": r.chunk_count,
            "start_s": r.start_time / 1e9,
            "end_s": r.end_time / 1e9,
            "duration_s": r.duration / 1e9,
            "topics": [{"name": t.name, "type": t.type_name, "count": t.message_count, "encoding": t.encoding,
                        "qos": _qos_summary(t.qos_yaml), "type_hash": t.type_hash}
                       for t in sorted(r.topics.values(), key=lambda t: t.name)],
            "trials": trials,
        }


_TRIAL_ROWS = ("seat_wrms", "body_wrms", "seat_acc_max", "seat_disp_max", "pitch_max_rad", "roll_max_rad",
               "seat_vdv", "natural_freq_hz")


def _format_trial(tr: dict[str, Any]) -> list[str]:
    d = tr.get("design") or {}
    m = tr.get("metrics") or {}
    ok = "ok" if tr.get("success", True) else f"FAILED: {tr.get('message', '')}"
    lines = [f"trial:     episode {tr.get('episode_id')} ({tr.get('mode', '?')}, "
             f"{tr.get('duration', 0):g} s, {tr.get('steps', 0)} steps, {ok})",
             "  design:  " + ", ".join(f"{k}={float(v):g}" for k, v in d.items())]
    obj = tr.get("objective")
    lines.append(f"  objective {float(obj):.6g}, feasible {tr.get('feasible')}" if obj is not None else "")
    rows = [f"{k}={float(m[k]):.4g}" for k in _TRIAL_ROWS if isinstance(m.get(k), int | float)]
    if rows:
        lines.append("  metrics: " + ", ".join(rows))
    return [x for x in lines if x]


def format_info(info: dict[str, Any]) -> str:
    """Human-readable ``susp bag info``."""
    lines = [
        f"bag:       {info['file']} ({info['bytes']} bytes, profile {info['profile'] or '-'}, "
        f"written by {info['library'] or '?'})",
        f"duration:  {info['duration_s']:.3f} s (log time {info['start_s']:.3f} .. {info['end_s']:.3f} s)",
        f"messages:  {info['messages']} in {info['chunks']} chunk(s)",
        "topics:",
    ]
    w = max((len(t["name"]) for t in info["topics"]), default=5)
    tw = max((len(t["type"]) for t in info["topics"]), default=4)
    for t in info["topics"]:
        qos = f"  [{t['qos']}]" if t["qos"] else ""
        lines.append(f"  {t['name']:<{w}}  {t['type']:<{tw}}  {t['count']:>8} msgs{qos}")
    if not info["trials"]:
        lines.append("trial:     none recorded (no episode result in this bag)")
    for tr in info["trials"]:
        lines.extend(_format_trial(tr))
    return "\n".join(lines)


def run_info(args: argparse.Namespace) -> int:
    """``susp bag info FILE``."""
    info = info_dict(args.file)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 0


# -- play --------------------------------------------------------------------
def run_play(args: argparse.Namespace) -> int:
    """``susp bag play FILE``: the player node in this process."""
    import os

    from ..bag.player import PlayOptions
    from ..bag.reader import BagReader
    from ..errors import BagError

    opts = PlayOptions(rate=args.rate, loop=args.loop, start_offset=args.start_offset, clock_hz=args.clock or 0.0,
                       topics=tuple(args.topics), delay=args.delay, wait_for_subscribers=args.wait_for_subscribers,
                       wait_timeout=args.wait_timeout, ack_timeout=args.ack_timeout)
    try:
        opts.check()
    except ValueError as exc:
        raise BagError(f"bag {args.file}: {exc}") from None
    with BagReader(args.file):  # a bad file fails here, before ROS starts
        pass
    from ..rosenv import discovery_defaults

    discovery_defaults(os.environ)
    from ..nodes.player import run_player

    return run_player(bag=args.file, options=opts, args=["susp"], prog="susp bag")


# -- metrics -------------------------------------------------------------------
def run_metrics(args: argparse.Namespace) -> int:
    """``susp bag metrics FILE``."""
    from ..bag.analysis import bag_metrics
    from .eval_cmd import format_table

    r = bag_metrics(args.file, episode=args.episode, design=args.design, mode=args.mode,
                    params_files=args.params_file)
    print(json.dumps(r, indent=2) if args.json else format_table(r))
    return 0


# -- plot ------------------------------------------------------------------------
def run_plot(args: argparse.Namespace) -> int:
    """``susp bag plot FILE [--out DIR]``."""
    from ..bag.analysis import load_states
    from ..bag.reader import BagReader

    with BagReader(args.file) as r:
        st = load_states(r, episode=args.episode)
        path = r.path
    try:
        from ..plots import plot_time_histories
    except ImportError as exc:
        from ..errors import BagError
        raise BagError(f"bag {path}: plotting is not available ({exc})") from None
    out = args.out or path.parent / f"{path.stem}_plots"
    label = f"{path.stem} (episode {st.episode_id})"
    written = plot_time_histories({label: (st.t, st.signals)}, Path(out), prefix=f"{path.stem}_")
    for p in written:
        print(p)
    return 0


# -- animate ---------------------------------------------------------------------
def run_animate(args: argparse.Namespace) -> int:
    """``susp bag animate BAG [BAG2] -o FILE.gif``."""
    from ..animate import track_from_bag, write_animation

    tracks = [track_from_bag(f, episode=args.episode, speed=args.speed) for f in (args.file, args.file2) if f]
    out, n = write_animation(tracks, args.out, fps=args.fps, dpi=args.dpi, exaggerate=args.exaggerate,
                             end=args.end)
    print(f"{out} ({n} frames at {args.fps:g} fps)")
    return 0


# -- recover ---------------------------------------------------------------------
def run_recover(args: argparse.Namespace) -> int:
    """``susp bag recover IN [OUT]``."""
    from ..bag.recover import recover

    print(recover(args.input, args.output).summary())
    return 0


# -- record ----------------------------------------------------------------------
def run_record(args: argparse.Namespace) -> int:
    """``susp bag record``: the recorder node in this process."""
    from ..bag.process import recorder_args
    from ..nodes.recorder import main as recorder_main

    ros_args = recorder_args(args.output_dir, topics=args.topics, per_episode=args.output is None,
                             output=args.output, compression=args.compression)
    return recorder_main([sys.argv[0], *ros_args])
