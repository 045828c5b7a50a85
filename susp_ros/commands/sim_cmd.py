"""``susp sim``: one episode through the real node graph (separate processes over DDS)."""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["register"]


def register(sub: Any) -> None:
    p = sub.add_parser("sim", help="run one episode through the ROS 2 node graph",
                       description="Start road_profile, plant, controller and iso_metrics as separate "
                                   "processes (as launch/sim.launch.py does), run one episode through the "
                                   "plant's /run_episode action, print the result and stop every process. "
                                   "While it runs, other terminals can subscribe to every topic.")
    p.add_argument("--design", default="paper-ga-passive", help="preset name or YAML file with design.*")
    from ..parameters import add_flags
    add_flags(p, "sim")  # --mode, --duration, --realtime, --rate-factor, the law's, the road's, --car-option
    p.add_argument("--params-file", action="append", default=[], metavar="YAML",
                   help="extra ROS parameter files for the nodes (may repeat)")
    p.add_argument("--record", metavar="DIR", default=None, help="also record the episode as an MCAP bag in DIR")
    p.add_argument("--view", action="store_true",
                   help="also start the car_view node: the car as visualization_msgs/MarkerArray on car_markers "
                        "for RViz or Foxglove (recorded too with --record)")
    p.add_argument("--episode-id", type=int, default=1)
    p.add_argument("--log-dir", default=None, help="keep each node's log here")
    p.add_argument("--namespace", default="", help="ROS namespace of the graph (e.g. /g0: /g0/plant, "
                                                   "/g0/run_episode, clock /g0/clock)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--controller-node", default=None, metavar="CMD",
                   help="command line of your own controller node, started in place of the controller "
                        "(docs/controller_contract.md), e.g. \"python examples/pd_controller/pd_controller.py\"")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..config import controller_from_args
    from ..core.control import law_params, plant_designs
    from ..core.params import Design, load_design
    from ..graph import Graph, design_params_file
    from .eval_cmd import format_table

    design, label = load_design(args.design)
    law, given = controller_from_args(args)
    mode = args.mode or ("active" if law or "active" in label else "passive")
    controller = None
    extra: dict[str, dict[str, Any]] = {"plant": {"realtime": bool(args.realtime),
                                                  "rate_factor": float(args.rate_factor)}}
    extra["plant"].update(_car_params(args))
    road = _road_params(args)
    if road:
        extra["road_profile"] = road
    if mode == "active" and not args.controller_node:
        name = law or "lqr"
        params = law_params(name, given)
        controller = {"name": name, "params": params}
        # a semi-active law replaces the plant's dampers (core.control: cf = cr = c_min)
        design = Design(*plant_designs(name, design.as_array()[None], params)[0])
        extra["controller"] = {"law": name, **{f"{name}.{k}": v for k, v in params.items()}}
    with tempfile.TemporaryDirectory(prefix="susp_sim_") as tmp:
        dfile = design_params_file(design, mode, Path(tmp) / "design.yaml", extra)
        t0 = time.monotonic()
        import shlex
        ctl_cmd = shlex.split(args.controller_node) if args.controller_node else None
        if ctl_cmd and law:
            from ..errors import ConfigError
            raise ConfigError("--controller picks a law of the controller node; your --controller-node has its own")
        with Graph(params_files=[*args.params_file, dfile], log_dir=args.log_dir, record_dir=args.record,
                   controller_cmd=ctl_cmd, namespace=args.namespace, view=args.view) as g:
            if not args.json:
                print(f"susp sim: graph up (ROS_DOMAIN_ID={g.env['ROS_DOMAIN_ID']}"
                      f"{', namespace ' + g.namespace if g.namespace else ''}); running {label} ({mode}), "
                      f"{args.duration:g} s", file=sys.stderr)
            r = g.run_episode(args.episode_id, args.duration, feedback=_progress(args.json))
        wall = time.monotonic() - t0
    if not args.json:
        print(file=sys.stderr)
    r["design_name"] = label
    if controller is not None:
        r["controller"] = controller
    r["wall_time_s"] = wall
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(format_table(r))
        print(f"  wall time {wall:.1f} s")
    return 0 if r.get("error") is None else 1


def _car_params(args: argparse.Namespace) -> dict[str, Any]:
    """The plant's ``vehicle.<option>`` parameters of the ``--car-option`` flags (checked here, together; curve
    files by their absolute path, which every node process reads alike)."""
    from ..config import car_option_flags
    from ..core.nonlinear import car_options_from_mapping

    car = car_option_flags(args)
    car_options_from_mapping(car)  # a bad value or combination fails here, before any process starts
    for k, v in car.items():
        if k.endswith(("_curve_front", "_curve_rear")) and isinstance(v, str) and v:
            car[k] = str(Path(v).resolve())
        elif isinstance(v, int) and not isinstance(v, bool):
            car[k] = float(v)  # a double parameter (a YAML 50000 is an integer)
    return car


def _road_params(args: argparse.Namespace) -> dict[str, Any]:
    """The road_profile's ``road.*`` parameters the road flags set over the parameter files (checked here)."""
    from ..config import road_flags_given, road_flat, road_from_flat
    from ..core.params import load_params_file, vehicle_from_mapping

    if not road_flags_given(args):
        return {}
    files: dict[str, Any] = {}
    for f in args.params_file:
        files.update(load_params_file(f))
    flat = road_flat(args, {k: v for k, v in files.items() if k.startswith("road.")})
    vehicle = vehicle_from_mapping({k: v for k, v in files.items() if k.startswith("vehicle.")})
    road_from_flat(flat, vehicle.a, vehicle.b)  # a bad key or value fails here, before any process starts
    return flat


def _progress(quiet: bool) -> Any:
    def cb(fb: Any) -> None:
        if quiet:
            return
        n = int(fb.progress * 30)
        print(f"\r  [{'#' * n}{'.' * (30 - n)}] {fb.progress * 100:5.1f} %  t = {fb.sim_time:6.2f} s",
              end="", file=sys.stderr, flush=True)
    return cb
