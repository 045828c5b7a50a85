"""The demo report's section "Where the linear car stops being true" (no ROS, the batch evaluator).

:func:`nonlinear_study` runs, through :func:`~susp_ros.core.evaluate.evaluate`:

* the paper's GA designs (passive, and active with the LQR) on ISO 8608 roads (classes x speeds,
  seeded), the linear car against the nonlinear car of :data:`CAR` (tyre lift-off, bump and rebound
  stops; for the LQR also the actuator lag of :data:`ACTUATOR_HZ`);
* the GA passive design on the nonlinear car with the asymmetric damper curve
  ``config/damper_asymmetric.csv`` (rebound 1.5 x bump) against the linear damper;
* the LQR on the nonlinear car with a 20, 10 and 5 Hz actuator against the ideal one;
* a small seeded GA (:func:`susp_ros.optim.run` on :class:`~susp_ros.optim.problem.BatchEvaluator`, the
  code the batch back-end of ``susp optimize`` runs) with the linear and with the nonlinear car on one
  ISO 8608 road, each optimum evaluated on both cars.

:func:`nonlinear_lines` turns the study into the report's Markdown lines.
"""
from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CAR", "ACTUATOR_HZ", "BANDWIDTHS_HZ", "DAMPER_CSV", "CLASSES", "SPEEDS", "nonlinear_study",
           "nonlinear_lines", "damper_curve_path", "road_label"]

#: ISO 8608 classes and speeds (m/s) of the linear-against-nonlinear table
CLASSES: tuple[str, ...] = ("C", "D", "E")
SPEEDS: tuple[float, ...] = (10.0, 20.0, 30.0)
#: the nonlinear car's elements (``vehicle.*``): the tyre lifts off; bump stops 80 mm and rebound stops
#: 100 mm from the static ride height (the defaults of CarOptions), progressive: 1e5 N/m and 1e8 N/m^3
CAR: dict[str, Any] = {
    "tyre_liftoff": True,
    **{f"{end}_stop_{w}_{ax}": v for end in ("bump", "rebound") for ax in ("front", "rear")
       for w, v in (("k", 1e5), ("k3", 1e8))},
}
#: the actuator bandwidth (Hz, first-order lag) of the LQR car in the linear-against-nonlinear table
ACTUATOR_HZ = 10.0
#: the actuator bandwidths compared with the ideal actuator (Hz)
BANDWIDTHS_HZ: tuple[float, ...] = (20.0, 10.0, 5.0)
#: the asymmetric damper curve shipped in config/
DAMPER_CSV = "damper_asymmetric.csv"


def damper_curve_path() -> Path:
    """The asymmetric damper curve: the installed config/ directory's, else the source tree's."""
    from .config import config_dir

    p = config_dir() / DAMPER_CSV
    return p if p.is_file() else Path(__file__).resolve().parent.parent / "config" / DAMPER_CSV


def road_label(cls: str, speed: float) -> str:
    return f"{cls}, {speed:g} m/s"


def _options(**kw: Any) -> Any:
    from .core.nonlinear import CarOptions
    return CarOptions(**kw)


def _cell(r: Mapping[str, Any]) -> dict[str, float]:
    """The compared numbers of one result (max over the corners)."""
    return {"seat_wrms": float(r["seat_wrms"]), "travel_max": max(r["travel_max"]),
            "tyre_load_ratio_max": max(r["tyre_load_ratio_max"]), "time_airborne": max(r["time_airborne"]),
            "force_max": max(r["actuator_force_max"]), "force_rms": max(r["actuator_force_rms"]),
            "objective": float(r["objective"])}


def _flags(validity: Sequence[str]) -> str:
    """The validity lines in a few words."""
    out = []
    for line in validity:
        if "lift off" in line:
            out.append("lift-off")
        elif line.split(": ", 1)[-1].startswith("bump"):
            out.append("bump stop")
        elif line.split(": ", 1)[-1].startswith("rebound"):
            out.append("rebound stop")
        else:
            out.append(line)
    return ", ".join(out) or "valid"


def nonlinear_study(*, classes: Sequence[str] = CLASSES, speeds: Sequence[float] = SPEEDS, seed: int = 1,
                    duration: float = 10.0, budget: int = 100, pop_size: int = 20) -> dict[str, Any]:
    """Every number of the section (see the module docstring).

    The asymmetric damper and the actuator bandwidths run on the roads of ``classes`` at the middle
    speed of ``speeds``; the GA (``budget`` evaluations, population ``pop_size``, ``seed``; the paper's
    objective and constraint limits) on the last class at that speed.  Each result is kept whole
    (``results``: key -> the evaluator's result dict), the table rows refer to them by key.
    """
    from .core.evaluate import EpisodeConfig, evaluate_one
    from .core.params import DESIGN_NAMES, PAPER_DESIGNS, Design, Vehicle
    from .core.road import make_road
    from .optim import run
    from .optim.problem import BatchEvaluator, SearchSpace

    t_all = time.monotonic()
    v = Vehicle()
    gp, ga = PAPER_DESIGNS["paper-ga-passive"], PAPER_DESIGNS["paper-ga-active"]
    nl = _options(**CAR)
    nl_act = replace(nl, actuator_bandwidth_hz=ACTUATOR_HZ)
    asym = replace(nl, damper_curve_front=damper_curve_path(), damper_curve_rear=damper_curve_path())
    roads = {(c, float(s)): make_road({"type": "iso8608", "road_class": c, "speed": float(s), "seed": seed},
                                      a=v.a, b=v.b) for c in classes for s in speeds}
    mid = float(list(speeds)[len(speeds) // 2])
    results: dict[tuple[Any, ...], dict[str, Any]] = {}

    def ev(key: tuple[Any, ...], design: Design, mode: str, road: Any, options: Any) -> None:
        r = evaluate_one(design, EpisodeConfig(mode=mode, road=road, options=options, duration=duration),
                         parallel=False)
        results[key] = dict(r)

    for (c, s), road in roads.items():
        ev(("table", c, s, "passive", "linear"), gp, "passive", road, _options())
        ev(("table", c, s, "passive", "nonlinear"), gp, "passive", road, nl)
        ev(("table", c, s, "lqr", "linear"), ga, "active", road, _options())
        ev(("table", c, s, "lqr", "nonlinear"), ga, "active", road, nl_act)
    for c in classes:
        road = roads[(c, mid)]
        ev(("damper", c, mid, "asymmetric"), gp, "passive", road, asym)
        for bw in (0.0, *BANDWIDTHS_HZ):
            if bw == ACTUATOR_HZ:
                results[("actuator", c, mid, bw)] = results[("table", c, mid, "lqr", "nonlinear")]
            else:
                ev(("actuator", c, mid, bw), ga, "active", road, replace(nl, actuator_bandwidth_hz=bw))
    # the optimum with each car on one road, each evaluated on both
    opt_road = (list(classes)[len(classes) // 2], mid)
    optim: dict[str, Any] = {}
    space = SearchSpace.default()
    for car, opts in (("linear", _options()), ("nonlinear", nl)):
        t0 = time.monotonic()
        cfg = EpisodeConfig(mode="passive", road=roads[opt_road], options=opts, duration=duration)
        res = run("ga", BatchEvaluator("passive", cfg, space), space, seed=seed, budget=budget, pop_size=pop_size)
        best = Design(*np.asarray(res.best_x[:len(DESIGN_NAMES)], dtype=float))
        optim[car] = {"wall_time_s": time.monotonic() - t0, "n_evals": int(res.n_evals),
                      "best_objective": float(res.best_objective), "design": best}
        for on, o in (("linear", _options()), ("nonlinear", nl)):
            ev(("optimum", car, on), best, "passive", roads[opt_road], o)
    return {"results": results, "classes": list(classes), "speeds": [float(s) for s in speeds], "mid": mid,
            "seed": seed, "duration": duration, "budget": budget, "pop_size": pop_size, "optim": optim,
            "opt_road": opt_road, "car": nl.describe(), "damper_csv": DAMPER_CSV,
            "wall_time_s": time.monotonic() - t_all}


def _pair(a: float, b: float, fmt: str) -> str:
    return f"{a:{fmt}} / {b:{fmt}}"


def table_row(lin: Mapping[str, Any], non: Mapping[str, Any], *, forces: bool) -> list[str]:
    """The compared cells of one linear / nonlinear pair (each "linear / nonlinear")."""
    a, b = _cell(lin), _cell(non)
    out = [_pair(a["seat_wrms"], b["seat_wrms"], ".3f"),
           _pair(1000 * a["travel_max"], 1000 * b["travel_max"], ".1f"),
           _pair(a["tyre_load_ratio_max"], b["tyre_load_ratio_max"], ".2f"),
           _pair(a["time_airborne"], b["time_airborne"], ".3f")]
    if forces:
        out += [_pair(a["force_max"] / 1000, b["force_max"] / 1000, ".2f"),
                _pair(a["force_rms"] / 1000, b["force_rms"] / 1000, ".2f")]
    else:
        out += ["-", "-"]
    return out + [_flags(lin.get("validity", []))]


def _one(r: Mapping[str, Any], *, forces: bool = False) -> list[str]:
    c = _cell(r)
    out = [f"{c['seat_wrms']:.3f}", f"{1000 * c['travel_max']:.1f}", f"{c['tyre_load_ratio_max']:.2f}",
           f"{c['time_airborne']:.3f}"]
    if forces:
        out += [f"{c['force_max'] / 1000:.2f}", f"{c['force_rms'] / 1000:.2f}"]
    return out


def _md(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def nonlinear_lines(study: Mapping[str, Any]) -> list[str]:
    """The section's Markdown lines."""
    R = study["results"]
    mid = study["mid"]
    bump = study["car"].get("vehicle.bump_stop_clearance_front", 0.08)
    reb = study["car"].get("vehicle.rebound_stop_clearance_front", 0.1)
    L = ["## Where the linear car stops being true", "",
         "The paper's car is linear: the tyre can pull the wheel down, the suspension has no end, the actuator "
         "delivers any force at once. Here the same episodes run on the nonlinear car of `susp_ros/core/nonlinear` "
         "(batch evaluator, no node graph; `--car-option KEY=VALUE` on `susp eval` and `susp optimize`): "
         f"the tyre lifts off (`vehicle.tyre_liftoff`); bump stops {1000 * bump:g} mm and rebound stops "
         f"{1000 * reb:g} mm from the static ride height, force 1e5 N/m x penetration + 1e8 N/m^3 x penetration^3 "
         f"(`vehicle.{{bump,rebound}}_stop_{{k,k3}}_{{front,rear}}`); for the LQR a first-order actuator lag of "
         f"{ACTUATOR_HZ:g} Hz (`vehicle.actuator_bandwidth_hz`; the LQR is designed on the ideal actuator). "
         f"ISO 8608 roads, seed {study['seed']}, {study['duration']:g} s episodes. Each cell is "
         "**linear / nonlinear**; maxima over the four corners; the tyre load ratio is |N - W| / W of the contact "
         "force N against the static load W (above 1 the linear tyre pulls); 'time airborne' of the linear car is "
         "the time its tyre pulled the wheel down. The last column is what the linear episode's validity lines "
         "say.", "",
         _md(["road (class, speed)", "design", "seat a_w (m/s^2)", "max travel (mm)", "max tyre load ratio",
              "time airborne (s)", "peak force (kN)", "RMS force (kN)", "linear model"]),
         _md(["---"] * 9)]
    for c in study["classes"]:
        for s in study["speeds"]:
            for law, label in (("passive", "GA passive"), ("lqr", "GA active + LQR")):
                L.append(_md([road_label(c, s), label,
                              *table_row(R[("table", c, s, law, "linear")], R[("table", c, s, law, "nonlinear")],
                                         forces=law == "lqr")]))
    L += ["", f"**Asymmetric damper.** The paper's GA passive design on the nonlinear car above with the damper "
          f"curve `config/{study['damper_csv']}` on both axles (force per unit of cf / cr against the extension "
          "rate: slope 0.8 in bump, 1.2 in rebound, so rebound is 1.5 x bump and the mean slope is the linear "
          f"damper's) against the linear damper, at {mid:g} m/s:", "",
          _md(["road", "damper", "seat a_w (m/s^2)", "max travel (mm)", "max tyre load ratio", "time airborne (s)"]),
          _md(["---"] * 6)]
    for c in study["classes"]:
        L.append(_md([road_label(c, mid), "linear", *_one(R[("table", c, mid, "passive", "nonlinear")])]))
        L.append(_md([road_label(c, mid), "asymmetric (rebound 1.5 x bump)",
                      *_one(R[("damper", c, mid, "asymmetric")])]))
    L += ["", f"**Actuator bandwidth.** The paper's GA active design with the LQR (designed on the ideal actuator) "
          f"on the nonlinear car above, the actuator a first-order lag of bandwidth f (tau = 1 / (2 pi f)), at "
          f"{mid:g} m/s; force is the delivered force:", "",
          _md(["road", "actuator", "seat a_w (m/s^2)", "max travel (mm)", "max tyre load ratio", "time airborne (s)",
               "peak force (kN)", "RMS force (kN)"]), _md(["---"] * 8)]
    for c in study["classes"]:
        for bw in (0.0, *BANDWIDTHS_HZ):
            L.append(_md([road_label(c, mid), "ideal" if bw == 0.0 else f"{bw:g} Hz",
                          *_one(R[("actuator", c, mid, bw)], forces=True)]))
    oc, os_ = study["opt_road"]
    L += ["", f"**Optimising the nonlinear car.** GA ({study['budget']} evaluations, population {study['pop_size']}, "
          f"seed {study['seed']}; `susp_ros.optim` on the batch evaluator, the code of `susp optimize --backend "
          f"batch`; the paper's objective and constraint limits) on ISO 8608 class {oc} at {os_:g} m/s, once with "
          "the linear car and once with the nonlinear car (passive, without the actuator); each optimum then runs "
          "on both cars. Cells **linear car / nonlinear car**; the objective is the paper's penalised one (a "
          "violated constraint adds its penalty):", "",
          _md(["optimum found with", "kp, cp, kf, cf, kr, cr", "objective", "seat a_w (m/s^2)", "max travel (mm)",
               "max tyre load ratio", "time airborne (s)", "feasible", "GA wall time (s)"]), _md(["---"] * 9)]
    from .core.params import DESIGN_NAMES
    for car in ("linear", "nonlinear"):
        o = study["optim"][car]
        a, b = R[("optimum", car, "linear")], R[("optimum", car, "nonlinear")]
        ca, cb = _cell(a), _cell(b)
        d = ", ".join(f"{getattr(o['design'], n):.0f}" for n in DESIGN_NAMES)
        L.append(_md([f"the {car} car", d, _pair(ca["objective"], cb["objective"], ".4g"),
                      *table_row(a, b, forces=False)[:4], f"{a['feasible']} / {b['feasible']}",
                      f"{o['wall_time_s']:.1f}"]))
    L += ["", f"The section took {study['wall_time_s']:.1f} s of the demo.", ""]
    return L
