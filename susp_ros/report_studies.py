"""The demo report's section "Which parameter matters" (no ROS; the design-study code of :mod:`susp_ros.studies`).

:func:`studies_study` runs, through :func:`~susp_ros.studies.evaluate.run_samples` on the car model
(:class:`~susp_ros.studies.evaluate.CarModel`, the code of ``susp sweep``):

* Sobol indices (:func:`~susp_ros.studies.sensitivity.sobol_design` / ``sobol_indices``, SALib; first and
  total order with 95 % bootstrap intervals) of the six design variables, each uniform over its Table 2
  range, for seat a_w, the largest suspension travel and the largest tyre load ratio: on the paper's road
  (time domain, simulated episodes; maxima) and on ISO 8608 class C at 20 m/s (spectral; 3 sigma values);
* the paper's GA passive design under a payload and a speed drawn at random
  (:func:`~susp_ros.studies.robustness.mc_design` / ``mc_summary``: Monte Carlo, seeded): the distribution
  of the three outputs and the probability of each constraint being violated, on the same two roads.

:func:`studies_lines` turns the study into the report's Markdown lines.  The sample sizes are modest
(defaults below) so that the section costs a few seconds of the demo; the intervals say what they buy.
"""
from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["ROADS", "OUTPUTS", "PAYLOAD", "SPEED", "studies_study", "studies_lines"]

#: the two roads: label -> (method, base flat mapping of the parameter table's names)
ROADS: dict[str, tuple[str, dict[str, Any]]] = {
    "paper's road": ("time", {"mode": "passive", "duration": 10.0, "road.type": "paper"}),
    "ISO 8608 class C, 20 m/s": ("spectral", {"mode": "passive", "road.type": "iso8608",
                                               "road.iso8608.road_class": "C", "road.iso8608.speed": 20.0}),
}
#: the outputs of the Sobol table: key of the car model -> label
OUTPUTS: dict[str, str] = {"seat_wrms": "seat a_w", "travel_max": "travel", "tyre_load_ratio_max": "tyre load"}
#: the payload drawn for the robustness table: mass (kg) uniform, position forward of the CG (m) uniform
PAYLOAD: dict[str, tuple[float, float]] = {"payload.mass": (0.0, 400.0), "payload.x": (-1.0, 0.5)}
#: the speed drawn for the robustness table (m/s), uniform
SPEED: tuple[float, float] = (10.0, 35.0)


def _design_space() -> Any:
    from .core.params import DESIGN_BOUNDS, DESIGN_NAMES
    from .studies.space import Factor, FactorSpace

    return FactorSpace(tuple(Factor(f"design.{n}", "uniform", tuple(map(float, DESIGN_BOUNDS[n])))
                             for n in DESIGN_NAMES))


def _robust_space(base: Mapping[str, Any]) -> Any:
    from .studies.space import Factor, FactorSpace

    speed = f"road.{base['road.type']}.speed"
    return FactorSpace((*(Factor(k, "uniform", v) for k, v in PAYLOAD.items()), Factor(speed, "uniform", SPEED)))


def studies_study(*, sobol_time: int = 64, sobol_spectral: int = 256, mc_samples: int = 100, seed: int = 1,
                  roads: Mapping[str, tuple[str, Mapping[str, Any]]] | None = None) -> dict[str, Any]:
    """Every number of the section (see the module docstring).

    ``sobol_time`` and ``sobol_spectral`` are the base sample counts N of the Sobol designs (powers of 2;
    N (6 + 2) episodes each), ``mc_samples`` the Monte Carlo draws per road, ``seed`` seeds every sample and
    bootstrap.  ``roads`` (default :data:`ROADS`) maps a label to (method, base flat mapping).
    """
    from .core.params import PAPER_DESIGNS
    from .studies.evaluate import CAR_OUTPUTS, CarModel, run_samples
    from .studies.robustness import mc_design, mc_summary
    from .studies.sensitivity import sobol_design, sobol_indices

    t_all = time.monotonic()
    design = PAPER_DESIGNS["paper-ga-passive"]
    out: dict[str, Any] = {"seed": seed, "roads": {}, "sobol_n": {"time": sobol_time, "spectral": sobol_spectral},
                           "mc_samples": mc_samples, "payload": dict(PAYLOAD), "speed": SPEED}
    dspace = _design_space()
    keys = tuple(OUTPUTS)
    cols = [CAR_OUTPUTS.index(k) for k in keys]
    for label, (method, base) in (roads or ROADS).items():
        t0 = time.monotonic()
        sd = sobol_design(dspace, sobol_time if method == "time" else sobol_spectral, seed)
        Y, errors = run_samples(CarModel(dspace, base, design, method), sd.X)
        indices = sobol_indices(dspace, Y[:, cols], keys, seed=seed)
        t1 = time.monotonic()
        rspace = _robust_space(base)
        _, X = mc_design(rspace, mc_samples, seed)
        Ym, em = run_samples(CarModel(rspace, base, design, method), X)
        nominal, _ = run_samples(CarModel(rspace, base, design, method), np.array([[0.0, 0.0, _speed(base)]]))
        out["roads"][label] = {
            "method": method, "base": dict(base), "names": [n.split(".", 1)[1] for n in dspace.names],
            "sobol": indices, "sobol_runs": int(sd.X.shape[0]), "sobol_failed": sum(e is not None for e in errors),
            "sobol_wall_s": t1 - t0, "mc": mc_summary(Ym, em, CAR_OUTPUTS), "mc_factors": list(rspace.names),
            "nominal": {k: float(nominal[0, CAR_OUTPUTS.index(k)]) for k in (*keys, "objective")},
            "mc_wall_s": time.monotonic() - t1}
    out["wall_time_s"] = time.monotonic() - t_all
    return out


def _speed(base: Mapping[str, Any]) -> float:
    """The base episode's speed (the road's default when the base does not set it)."""
    from .core.road import road_from_flat

    k = f"road.{base['road.type']}.speed"
    return float(base[k]) if k in base else float(road_from_flat(dict(base), 1.0, 1.0).speed)


def _md(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _st(idx: Mapping[str, Sequence[float]], j: int) -> str:
    return f"{idx['ST'][j]:.2f} ± {idx['ST_conf'][j]:.2f}"


def _ranking(idx: Mapping[str, Sequence[float]], names: Sequence[str]) -> str:
    order = np.argsort(-np.nan_to_num(np.asarray(idx["ST"], dtype=float), nan=-1.0))
    return ", ".join(names[j] for j in order[:2])


def studies_lines(study: Mapping[str, Any]) -> list[str]:
    """The section's Markdown lines: one Sobol table (design variables x road and output), one robustness
    table (roads x outputs), one table of the constraints' violation probabilities."""
    roads = study["roads"]
    labels = list(roads)
    first = roads[labels[0]]
    n_t, n_s = study["sobol_n"]["time"], study["sobol_n"]["spectral"]
    L = ["## Which parameter matters", "",
         "Sobol total-order indices S_T (SALib, Saltelli's scheme; ± the half width of the 95 % bootstrap interval) "
         "of the six design variables, each uniform over its Table 2 range, for the seat's ISO 2631-1 a_w, the "
         "largest suspension travel and the largest tyre load ratio |N - W| / W of the four corners "
         "(`susp_ros/studies`, the code of `susp sweep --analysis sobol`). The paper's road runs simulated "
         f"10 s episodes (N = {n_t} base samples, {n_t * 8} episodes; maxima); ISO 8608 class C at 20 m/s the "
         f"frequency domain (N = {n_s}, {n_s * 8} evaluations; 3 sigma values). S_T is the share of the output's "
         "variance that goes away when the variable is known, its interactions included; a small N gives wide "
         "intervals and indices can stray a little below 0 or above 1.", "",
         _md(["variable", *(f"{OUTPUTS[k]}, {lab}" for lab in labels for k in OUTPUTS)]),
         _md(["---"] * (1 + len(labels) * len(OUTPUTS)))]
    for j, name in enumerate(first["names"]):
        L.append(_md([name, *(_st(roads[lab]["sobol"][k], j) for lab in labels for k in OUTPUTS)]))
    L.append("")
    for lab in labels:
        r = roads[lab]
        L.append(f"- {lab}: most influential " + "; ".join(
            f"{OUTPUTS[k]}: {_ranking(r['sobol'][k], r['names'])}" for k in OUTPUTS) + ".")
    pm, px = study["payload"]["payload.mass"], study["payload"]["payload.x"]
    sp = study["speed"]
    L += ["", f"**Robustness of the paper's GA passive design** to a payload and the speed: "
          f"{study['mc_samples']} seeded Monte Carlo draws per road (seed {study['seed']}) of a payload mass "
          f"U({pm[0]:g}, {pm[1]:g}) kg at U({px[0]:g}, {px[1]:g}) m forward of the body's centre of gravity (a point "
          "mass at its height: the mass, the centre of gravity and the pitch inertia change) and a speed "
          f"U({sp[0]:g}, {sp[1]:g}) m/s. 'nominal' is the unloaded car at the road's speed; quantiles over the "
          "draws:", "",
          _md(["road", "output", "nominal", "mean", "std", "5 %", "median", "95 %", "max"]), _md(["---"] * 9)]
    for lab in labels:
        r = roads[lab]
        for k in OUTPUTS:
            s = r["mc"]["outputs"][k]
            L.append(_md([lab, OUTPUTS[k], f"{r['nominal'][k]:.3f}",
                          *(f"{s[q]:.3f}" for q in ("mean", "std", "q05", "median", "q95", "max"))]))
    L += ["", "Probability that each constraint of the paper is violated over those draws (exact 95 % binomial "
          "interval; the spectral method does not apply g11..g14 and g16; constraints never violated on either "
          "road are left out):", ""]
    gs = [g for g in (f"g{i}" for i in range(1, 18))
          if any(roads[lab]["mc"]["violation"][g]["violated"] for lab in labels)]
    if gs:
        L += [_md(["constraint", *labels]), _md(["---"] * (1 + len(labels)))]
        for g in gs:
            cells = []
            for lab in labels:
                v = roads[lab]["mc"]["violation"][g]
                cells.append(f"{v['p']:.2f} [{v['lo']:.2f}, {v['hi']:.2f}]" if v["applied"] else "not applied")
            L.append(_md([g, *cells]))
    else:
        L.append("No constraint was violated in any draw.")
    cost = "; ".join(f"{lab}: Sobol {roads[lab]['sobol_runs']} runs in {roads[lab]['sobol_wall_s']:.1f} s, "
                     f"Monte Carlo {roads[lab]['mc']['samples']} in {roads[lab]['mc_wall_s']:.1f} s" for lab in labels)
    L += ["", f"The section took {study['wall_time_s']:.1f} s of the demo ({cost}).", ""]
    return L
