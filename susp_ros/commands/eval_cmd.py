"""``susp eval``: evaluate one design with the batch evaluator and print its metrics."""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..config import add_episode_arguments, episode_config_from_args
from .tables import feasible_line, row_lines

__all__ = ["register", "format_table"]


def register(sub: Any) -> None:
    p = sub.add_parser("eval", help="evaluate one design (batch evaluator, no ROS)",
                       description="Simulate one episode of a design with the core's batch evaluator "
                                   "and print the paper's Table 3 metrics, g1..g17 and the objective.")
    p.add_argument("--design", default="paper-ga-passive",
                   help="preset name (paper-ga-passive, paper-ga-active, paper-sa-passive, paper-sa-active) "
                        "or a ROS parameter YAML file with design.kp .. design.cr")
    add_episode_arguments(p, "eval")
    p.add_argument("--method", choices=("time", "spectral"), default="time",
                   help="time: simulate the episode (default); spectral: RMS values on an ISO 8608 random road "
                        "from the frequency responses (susp_ros.core.frequency)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..core.evaluate import evaluate_one
    from ..core.params import load_design

    if getattr(args, "method", "time") == "spectral":
        from .freq_cmd import run_spectral_eval
        return run_spectral_eval(args)
    design, label = load_design(args.design)
    cfg = episode_config_from_args(args)
    r: dict[str, Any] = dict(evaluate_one(design, cfg))
    r["design_name"] = label
    warn_episode(cfg, design.as_array(), "eval")
    if r.get("error"):
        r = failed_result(r)
    if args.json:  # the table holds them otherwise
        for line in r.get("validity") or []:
            print(f"susp eval: warning: {line}", file=sys.stderr)
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(format_table(r))
    if r.get("error"):
        print(f"susp eval: error: the episode failed: {r['error']}", file=sys.stderr)
        return 1
    return 0


def failed_result(r: dict[str, Any]) -> dict[str, Any]:
    """A failed episode's result: every metric, g and the objective ``None`` (no number stands for it)."""
    from ..core.evaluate import EPISODE_KEYS, RESULT_KEYS

    out = dict(r)
    for k in (*RESULT_KEYS, *EPISODE_KEYS):
        if k in out and k not in ("feasible", "validity"):
            out[k] = None
    out["feasible"] = False
    return out


def warn_episode(cfg: Any, x: Any, command: str) -> list[str]:
    """Print (stderr) and return the episode's warnings and the designs outside Table 2."""
    import sys

    from ..core.params import bounds_warning

    lines = cfg.warnings() + (bounds_warning(x) if x is not None else [])
    for w in lines:
        print(f"susp {command}: warning: {w}", file=sys.stderr)
    return lines


_ROWS = (
    ("seat_wrms", "Wk-weighted RMS seat acceleration", "m/s^2"),
    ("body_wrms", "Wk-weighted RMS sprung-mass acceleration", "m/s^2"),
    ("seat_acc_max", "max seat acceleration", "m/s^2"),
    ("body_acc_max", "max sprung-mass acceleration", "m/s^2"),
    ("seat_disp_max", "max seat displacement", "m"),
    ("body_disp_max", "max sprung-mass displacement", "m"),
    ("pitch_max_rad", "max pitch", "rad"),
    ("pitch_acc_max", "max pitch acceleration", "rad/s^2"),
    ("roll_max_rad", "max roll", "rad"),
    ("roll_acc_max", "max roll acceleration", "rad/s^2"),
    ("travel_max", "max suspension travel FL RL FR RR", "m"),
    ("wheel_disp_max", "max road holding |Zi| FL RL FR RR", "m"),
    ("tyre_defl_max", "max tyre deflection FL RL FR RR", "m"),
    ("seat_jerk_max", "max seat jerk", "m/s^3"),
    ("body_jerk_max", "max sprung-mass jerk", "m/s^3"),
    ("natural_freq_hz", "natural frequency (lowest body mode)", "Hz"),
    ("actuator_force_max", "max actuator force FL RL FR RR", "N"),
    ("actuator_force_rms", "RMS actuator force FL RL FR RR", "N"),
    ("actuator_power_mean", "mean actuator power FL RL FR RR", "W"),
    ("seat_mtvv", "ISO 2631-1 MTVV seat", "m/s^2"),
    ("seat_vdv", "ISO 2631-1 VDV seat", "m/s^1.75"),
    ("objective", "penalised objective Y", "m/s^2"),
)


def format_table(r: dict[str, Any]) -> str:
    """Readable table of one result dict."""
    from ..core.iso2631 import comfort_label

    d = r["design"]
    lines = [f"design {r.get('design_name', '')} ({r['mode']}): " + ", ".join(f"{k}={v:g}" for k, v in d.items())]
    if r.get("controller"):
        c = r["controller"]
        lines.append(f"  controller {c['name']}" + "".join(f", {k}={v:g}" for k, v in c["params"].items()))
    if r.get("error"):  # a failed episode: no metric, no verdict
        lines.append(f"  FAILED: {r['error']}")
        lines.append("  no metric is reported (the episode has none) and no comfort verdict")
        return "\n".join(lines)
    lines += row_lines(r, _ROWS)
    lines.append(f"  comfort (ISO 2631-1): {comfort_label(r['seat_wrms'])}")
    lines.append(feasible_line(r))
    for line in r.get("validity") or []:
        lines.append(f"  {line}")
    if r.get("out_of_bounds"):
        lines.append(f"  outside the paper's Table 2 bounds: {', '.join(r['out_of_bounds'])}")
    return "\n".join(lines)
