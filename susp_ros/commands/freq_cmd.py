"""``susp freq``: frequency response functions of a design; spectral evaluation on ISO 8608 roads.

``susp freq`` prints the FRFs (passive, or closed loop with the linear law of
the configuration: the LQR by default).  The spectral evaluation behind ``susp eval --method spectral``
and the spectral branch of ``susp optimize --objective spectral`` live here too, so
that ``eval_cmd`` and ``optimize_cmd`` only add flags and a branch.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = ["register", "spectral_road", "run_spectral_eval", "run_spectral_optimize",
           "format_spectral"]


def register(sub: Any) -> None:
    from ..config import add_episode_arguments

    p = sub.add_parser("freq", help="frequency response functions of a design (no ROS)",
                       description="FRFs from the road displacement under each wheel (FL RL FR RR, m) to seat, "
                                   "body, pitch and roll acceleration, suspension travel, tyre deflection and "
                                   "dynamic tyre load, passive or with the closed loop of a linear law (default "
                                   "LQR); SI units per metre.")
    p.add_argument("--design", default="paper-ga-passive", help="preset name or a ROS parameter YAML file")
    p.add_argument("--freqs", default=None, help="comma-separated frequencies in Hz (default: a log grid)")
    p.add_argument("--fmin", type=float, default=0.1, help="log grid start (Hz), default 0.1")
    p.add_argument("--fmax", type=float, default=100.0, help="log grid end (Hz), default 100")
    p.add_argument("--points", type=int, default=61, help="log grid points, default 61")
    p.add_argument("--outputs", default=None, help="comma-separated outputs (default: all of FRF_OUTPUTS)")
    add_episode_arguments(p, "freq")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _plan(args: argparse.Namespace) -> tuple[Any, Any, str, Any]:
    """(plan, cfg, label, design) of the command line: the design's plan under the episode's law."""
    from ..config import episode_config_from_args
    from ..core.params import load_design
    from ..core.plan import EpisodePlan

    design, label = load_design(args.design)
    cfg = episode_config_from_args(args)
    plan = EpisodePlan.from_config(cfg, [design])
    plan.require_gains()
    return plan, cfg, label, design


def run(args: argparse.Namespace) -> int:
    from ..core.frequency import FRF_OUTPUTS, frequency_response, log_grid
    from ..errors import ParameterError

    plan, cfg, label, _ = _plan(args)
    f: Any
    if args.freqs:
        try:
            f = [float(x) for x in args.freqs.split(",") if x.strip()]
        except ValueError:
            raise ParameterError(f"--freqs must be comma-separated numbers (Hz), got {args.freqs!r}") from None
    else:
        f = log_grid(args.fmin, args.fmax, args.points)
    outs = tuple(o.strip() for o in args.outputs.split(",")) if args.outputs else FRF_OUTPUTS
    frf = frequency_response(plan, f, outputs=outs)
    if args.json:
        d = frf.to_json(0)
        d.update(design_name=label, mode=cfg.mode, units="SI per m of road displacement")
        print(json.dumps(d))
        return 0
    print(f"FRF of {label} ({cfg.mode}), per m of road displacement; |H| and phase (deg) for inputs "
          + " ".join(frf.inputs))
    for a, o in enumerate(frf.outputs):
        print(f"\n{o}")
        print("  f (Hz)  " + "".join(f"{i + ' |H|':>12}{'deg':>7}" for i in frf.inputs))
        for k, fk in enumerate(frf.freq_hz):
            print(f"{fk:9.3f} " + "".join(f"{frf.mag[0, a, b, k]:12.4g}{frf.phase_deg[0, a, b, k]:7.0f}"
                                        for b in range(len(frf.inputs))))
    return 0


# ------------------------------------------------------------------ spectral evaluation
def spectral_road(args: argparse.Namespace, cfg: Any) -> Any:
    """The ISO 8608 road: the params file's and the road flags' (``road.type: iso8608``), else C at 20 m/s."""
    from ..config import road_flags_given, road_flat, road_from_flat
    from ..core.params import Vehicle
    from ..core.road import ISO8608Road
    from ..errors import ConfigError

    files = getattr(args, "params_file", None) or []
    given = road_flags_given(args) or any(k.startswith("road.") for f in files for k in _flat(f))
    v = cfg.vehicle if cfg is not None else Vehicle()
    if not given:
        return ISO8608Road("C", 20.0, a=v.a, b=v.b)
    # cfg holds the files' road with the flags applied (config.episode_config_from_args); without a cfg
    # (susp optimize) the flags alone, on the paper's vehicle
    road = cfg.road if cfg is not None else road_from_flat(road_flat(args, {}, "iso8608"), v.a, v.b)
    if not isinstance(road, ISO8608Road):
        raise ConfigError(f"the spectral method needs an ISO 8608 road (road.type: iso8608); the parameter "
                          f"file(s) and flags give {type(road).__name__}")
    return road


def _flat(path: str) -> dict[str, Any]:
    from ..core.params import load_params_file
    return load_params_file(path)


def run_spectral_eval(args: argparse.Namespace) -> int:
    """``susp eval --method spectral``: print the spectral metrics of one design."""
    from ..core.spectral_comfort import spectral_metrics

    plan, cfg, label, _ = _plan(args)
    road = spectral_road(args, cfg)
    r = spectral_metrics(plan, road).one(0)
    r["design_name"] = label
    if not cfg.options.linear:
        r["linearised"] = linearisation_note(cfg.options)
        print(f"susp eval: warning: {r['linearised']}", file=sys.stderr)
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(format_spectral(r))
    return 0


_ROWS = (
    ("seat_wrms", "Wk-weighted RMS seat acceleration", "m/s^2"),
    ("body_wrms", "Wk-weighted RMS sprung-mass acceleration", "m/s^2"),
    ("seat_acc_rms", "RMS seat acceleration", "m/s^2"),
    ("body_acc_rms", "RMS sprung-mass acceleration", "m/s^2"),
    ("pitch_acc_rms", "RMS pitch acceleration", "rad/s^2"),
    ("roll_acc_rms", "RMS roll acceleration", "rad/s^2"),
    ("seat_jerk_rms", "RMS seat jerk", "m/s^3"),
    ("travel_rms", "RMS suspension travel FL RL FR RR", "m"),
    ("tyre_defl_rms", "RMS tyre deflection FL RL FR RR", "m"),
    ("tyre_load_rms", "RMS dynamic tyre load FL RL FR RR", "N"),
    ("tyre_load_ratio_rms", "RMS dynamic / static tyre load", "-"),
    ("force_rms", "RMS actuator force FL RL FR RR", "N"),
    ("natural_freq_hz", "natural frequency (lowest body mode)", "Hz"),
    ("objective", "penalised objective Y (random road)", "m/s^2"),
)


def format_spectral(r: dict[str, Any]) -> str:
    """Readable table of one spectral result dict."""
    from .tables import feasible_line, row_lines

    rd = r["road"]
    lines = [f"design {r.get('design_name', '')} ({r['mode']}), spectral on ISO 8608 class {rd['road_class']} "
             f"at {rd['speed']:g} m/s (independent tracks, rear delayed {rd['tau']:.3f} s): "
             + ", ".join(f"{k}={v:g}" for k, v in r["design"].items())]
    lines += row_lines(r, _ROWS)
    lines.append(f"  comfort (ISO 2631-1): {r['comfort']}")
    lines.append(f"  constraints applied: {' '.join(r['g_applied'])} (max values as {r['peak_factor']:g} sigma)")
    lines.append(feasible_line(r))
    if r.get("error"):
        lines.append(f"  error: {r['error']}")
    return "\n".join(lines)


def linearisation_note(options: Any) -> str:
    """What the frequency domain makes of the nonlinear car's elements that are on (one line)."""
    on = ", ".join(sorted(options.describe()))
    return ("--method spectral uses the linearisation: the frequency domain is linear, so of the elements on ("
            f"{on}) the stops and tyre lift-off do not act (inactive at the static ride height), the damper and "
            "spring curves are replaced by the design's coefficients and the actuator is ideal; --method time "
            "simulates them")


def run_spectral_optimize(args: argparse.Namespace) -> int:
    """``susp optimize --objective spectral``: GA / SA in this process on the spectral evaluator."""
    from ..config import car_option_flags
    from ..core.nonlinear import car_options_from_mapping
    from ..optim.spectral import optimize_spectral

    options = car_options_from_mapping(car_option_flags(args))
    if not options.linear:
        print(f"susp optimize: warning: {linearisation_note(options).replace('--method', '--objective')}",
              file=sys.stderr)

    road = spectral_road(args, None)  # the paper's vehicle, default LQR weights
    from ..optim.engine import engine_from_spec
    engine = engine_from_spec(args.dask) if getattr(args, "dask", None) else None  # each population on Dask
    try:
        s = optimize_spectral(args.method, args.mode, args.seed, args.budget, road, with_lqr=args.with_lqr,
                              pop_size=args.pop_size or None, log=args.log, resume=args.resume, engine=engine)
    finally:
        if engine is not None:
            engine.close()
    if engine is not None:
        s["engine"] = engine.name
    if args.out:
        from pathlib import Path
        Path(args.out).write_text(json.dumps(s, indent=1))
    best = dict(s["best"])
    best["optimization"] = {k: s[k] for k in ("method", "seed", "budget", "pop_size", "n_evals", "wall_time_s",
                                              "feasible_any", "trial_log", "objective_kind", "engine") if k in s}
    if args.json:
        print(json.dumps(best, indent=2))
    else:
        print(format_spectral(best))
        o = best["optimization"]
        print(f"  {o['method']} seed {o['seed']}: {o['n_evals']} spectral evaluations in {o['wall_time_s']:.2f} s",
              file=sys.stdout)
    return 0
