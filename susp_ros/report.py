"""The paper-reproduction report: studies that explain the differences, and the Markdown/HTML writer.

Everything here is measured with the core (no ROS); the demo feeds in the
graph episodes and the optimiser runs.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .core import iso2631
from .core.evaluate import EpisodeConfig, evaluate_one, time_histories
from .core.params import PAPER_DESIGNS, PAPER_TABLE3, Vehicle

__all__ = ["ROWS", "studies", "write_report", "compare_controllers", "COMPARE_LAWS", "md_cell"]

#: laws optimised for the controller comparison (LQR comes from the demo's active GA run)
COMPARE_LAWS: tuple[str, ...] = ("skyhook", "groundhook", "hybrid", "semi_skyhook")

#: Table 3 rows: (label, our key, paper key, index for corner rows, unit)
ROWS: list[tuple[str, str, str, int | None, str]] = [
    ("RMS vertical acceleration of seat (Wk)", "seat_wrms", "seat_wrms", None, "m/s^2"),
    ("RMS vertical acceleration of sprung mass (Wk)", "body_wrms", "body_wrms", None, "m/s^2"),
    ("Max seat acceleration", "seat_acc_max", "seat_acc_max", None, "m/s^2"),
    ("Max sprung mass acceleration", "body_acc_max", "body_acc_max", None, "m/s^2"),
    ("Max seat displacement", "seat_disp_max", "seat_disp_max", None, "m"),
    ("Max sprung mass displacement", "body_disp_max", "body_disp_max", None, "m"),
    ("Max pitch (paper: 'degrees'; ours: rad)", "pitch_max_rad", "pitch_max_printed", None, "rad"),
    ("Max pitch acceleration", "pitch_acc_max", "pitch_acc_max", None, "rad/s^2"),
    ("Max roll (paper: 'degrees'; ours: rad)", "roll_max_rad", "roll_max_printed", None, "rad"),
    ("Max roll acceleration", "roll_acc_max", "roll_acc_max", None, "rad/s^2"),
    ("Max suspension travel FL", "travel_max", "travel_max", 0, "m"),
    ("Max suspension travel FR", "travel_max", "travel_max", 2, "m"),
    ("Max suspension travel RL", "travel_max", "travel_max", 1, "m"),
    ("Max suspension travel RR", "travel_max", "travel_max", 3, "m"),
    ("Max road holding |Zi| FL", "wheel_disp_max", "wheel_disp_max", 0, "m"),
    ("Max road holding |Zi| FR", "wheel_disp_max", "wheel_disp_max", 2, "m"),
    ("Max road holding |Zi| RL", "wheel_disp_max", "wheel_disp_max", 1, "m"),
    ("Max road holding |Zi| RR", "wheel_disp_max", "wheel_disp_max", 3, "m"),
    ("Max seat jerk", "seat_jerk_max", "seat_jerk_max", None, "m/s^3"),
    ("Max sprung mass jerk", "body_jerk_max", "body_jerk_max", None, "m/s^3"),
    ("Natural frequency seat (lowest body mode)", "natural_freq_hz", "natural_freq_hz", None, "Hz"),
]


def _val(r: Mapping[str, Any], key: str, idx: int | None) -> float:
    v = r[key]
    return float(v[idx] if idx is not None else v)


def md_cell(text: str) -> str:
    """``text`` as one Markdown table cell: a ``|`` in it (``|Zi|``) escaped, else it would split the cell."""
    return str(text).replace("|", "\\|")


def _pct(ours: float, paper: float) -> str:
    if paper == 0 or not math.isfinite(ours):
        return "-"
    return f"{(ours - paper) / abs(paper) * 100:+.0f}%"


def compare_controllers(passive_opt: Sequence[float], lqr_opt: Sequence[float], *, seed: int = 1,
                        budget: int = 800, laws: Sequence[str] = COMPARE_LAWS) -> dict[str, Any]:
    """The controller comparison: every law with its parameters optimised, on two roads.

    Each law of ``laws`` is optimised with the six design variables by the GA (``budget``
    evaluations, ``seed``, in-process batch evaluator, the paper's road and objective).
    Then the paper's GA passive design, the passive optimum ``passive_opt`` (6,), the
    LQR optimum ``lqr_opt`` (6,) and each law's optimum are evaluated on the paper's road
    and on an ISO 8608 class C road at 20 m/s (10 s, seeded).

    Returns
    -------
    dict with ``rows`` (label, controller, params, road -> result dict), ``runs`` (time
    histories on the paper's road, label -> (t, signals)) and ``optim`` (law -> wall
    time, evaluations, best objective).
    """
    import time as _time

    from .core.control import law_params
    from .core.params import Design
    from .core.road import make_road
    from .optim import run
    from .optim.problem import BatchEvaluator, SearchSpace

    v = Vehicle()
    roads = {"paper road": None,
             "ISO 8608 C, 20 m/s": make_road({"type": "iso8608", "road_class": "C", "speed": 20.0, "seed": seed},
                                             a=v.a, b=v.b)}
    cands: list[tuple[str, str, Design, dict[str, float]]] = [
        ("paper GA passive design", "passive", PAPER_DESIGNS["paper-ga-passive"], {}),
        ("optimum passive (our GA)", "passive", Design(*np.asarray(passive_opt, dtype=float)), {}),
        ("LQR (our GA active optimum)", "lqr", Design(*np.asarray(lqr_opt, dtype=float)), {}),
    ]
    optim: dict[str, Any] = {}
    for law in laws:
        t0 = _time.monotonic()
        cfg = EpisodeConfig(mode="active", controller=law)
        space = SearchSpace.default(controller=law)
        res = run("ga", BatchEvaluator("active", cfg, space), space, seed=seed, budget=budget)
        vals = {k: float(x[0]) for k, x in space.law_values(res.best_x).items()}
        optim[law] = {"wall_time_s": _time.monotonic() - t0, "n_evals": res.n_evals,
                      "best_objective": float(res.best_objective), "params": vals}
        cands.append((f"{law} (optimised)", law, Design(*res.best_x[:6]), law_params(law, vals)))
    rows: list[dict[str, Any]] = []
    runs: dict[str, Any] = {}
    for label, law, design, params in cands:
        for rname, road in roads.items():
            mode = "passive" if law == "passive" else "active"
            cfg = EpisodeConfig(mode=mode, road=road, controller="lqr" if mode == "passive" else law,
                                controller_params=tuple(params.items()))
            rows.append({"label": label, "controller": law, "params": params, "road": rname,
                         "result": evaluate_one(design, cfg)})
            if road is None:
                runs[label] = time_histories(design, cfg)
    return {"rows": rows, "runs": runs, "optim": optim, "budget": budget, "seed": seed}


def _comparison_lines(comp: Mapping[str, Any]) -> list[str]:
    L = ["## Controllers compared: passive, LQR, skyhook, groundhook, hybrid, semi-active skyhook", "",
         f"Each law's parameters were optimised jointly with the six design variables (GA, {comp['budget']} "
         f"evaluations, seed {comp['seed']}, the paper's road and objective; bounds in docs/core.md), then every "
         "design ran on the paper's road and on an ISO 8608 class C road at 20 m/s. semi_skyhook replaces the "
         "passive dampers (cf = cr = c_min); its force and power are those of the controllable part. Forces and "
         "powers: largest corner for RMS and peak force, sum of the four corners for the mean power.", "",
         "| design / law | parameters | road | seat a_w (m/s^2) | seat VDV (m/s^1.75) | max travel (m) | "
         "max tyre load ratio (-) | RMS force (N) | peak force (N) | mean power (W) |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for row in comp["rows"]:
        r = row["result"]
        par = ", ".join(f"{k} {v:.4g}" for k, v in row["params"].items()) or "-"
        L.append(f"| {row['label']} | {par} | {row['road']} | {r['seat_wrms']:.4f} | {r['seat_vdv']:.4f} | "
                 f"{max(r['travel_max']):.4f} | {max(r['tyre_load_ratio_max']):.3f} | "
                 f"{max(r['actuator_force_rms']):.0f} | {max(r['actuator_force_max']):.0f} | "
                 f"{sum(r['actuator_power_mean']):.1f} |")
    from .core.control import OPT_BOUNDS
    L += ["", "| law optimisation | evaluations | wall time (s) | best objective | parameters at a search bound |",
          "|---|---|---|---|---|"]
    for law, o in comp["optim"].items():
        edge = [k for k, v in o["params"].items()
                if min(abs(v - b) for b in OPT_BOUNDS[law][k])
                <= 0.01 * (OPT_BOUNDS[law][k][1] - OPT_BOUNDS[law][k][0])]
        L.append(f"| {law} | {o['n_evals']} | {o['wall_time_s']:.1f} | {o['best_objective']:.4g} | "
                 f"{', '.join(edge) or '-'} |")
    L += ["", "A parameter at its search bound means the law would do better beyond it (the bounds are in "
          "docs/core.md); the comparison is at the bounds chosen there.", "",
          "Seat acceleration on the paper's road, every law: `controllers_seat_acc.png`.", ""]
    return L


def studies(vehicle: Vehicle | None = None) -> dict[str, Any]:
    """Measurements behind the "why the numbers differ" section."""
    v = vehicle or Vehicle()
    gp, ga = PAPER_DESIGNS["paper-ga-passive"], PAPER_DESIGNS["paper-ga-active"]
    out: dict[str, Any] = {}
    # 1. RMS averaging window and weighting
    cfg = EpisodeConfig(vehicle=v, mode="passive")
    t, y = time_histories(gp, cfg)
    fs = cfg.fs
    aw = iso2631.apply_weighting("Wk", y["seat_acc"], fs)
    road_end = 2 * 20.0 / 20.0 + v.wheelbase / 20.0 + 0.2
    windows = {}
    for label, T in ((f"excitation only (0-{road_end:.2f} s)", road_end), ("3 s", 3.0), ("5 s", 5.0),
                     ("10 s (ours)", 10.0), ("20 s", 20.0)):
        if T <= t[-1] + 1e-9:
            n = int(round(T * fs)) + 1
            windows[label] = float(iso2631.weighted_rms(aw[:n]))
        else:
            c2 = EpisodeConfig(vehicle=v, mode="passive", duration=T)
            windows[label] = evaluate_one(gp, c2)["seat_wrms"]
    out["wrms_windows"] = windows
    out["rms_unweighted_10s"] = float(np.sqrt(np.mean(y["seat_acc"] ** 2)))
    # 2. force limit
    act = evaluate_one(ga, EpisodeConfig(vehicle=v, mode="active"))
    lim = evaluate_one(ga, EpisodeConfig(vehicle=v, mode="active", force_limit=25.0))
    pas = evaluate_one(ga, EpisodeConfig(vehicle=v, mode="passive"))
    out["force_limit"] = {"unlimited": act, "limit_25N": lim, "passive_same_design": pas}
    # 3. the printed tyre term K_i (Z_i - Q_i) instead of Kt (Z_i - Q_i)
    typo = {}
    for label, kt in (("Kt = 200000 N/m (Table 1)", v.kt), ("Kt = K_front (printed typo)", gp.kf),
                      ("Kt = K_rear (printed typo)", gp.kr)):
        vv = Vehicle(**{**v.as_dict(), "kt": kt})
        typo[label] = evaluate_one(gp, EpisodeConfig(vehicle=vv, mode="passive"))
    out["tyre_typo"] = typo
    # 4. natural frequency definitions
    from .core.plan import EpisodePlan
    m = EpisodePlan.build(v, [gp, ga]).model
    lam = np.linalg.eigvals(m.A)
    out["frequencies"] = {
        "damped, lowest body mode (ours)": [float(evaluate_one(d, EpisodeConfig(vehicle=v))["natural_freq_hz"])
                                            for d in (gp, ga)],
        "undamped, lowest mode of M^-1 K": [float(np.sqrt(np.min(np.linalg.eigvals(np.linalg.solve(m.M, m.K[i])).real))
                                                  / (2 * np.pi)) for i in range(2)],
        "lowest damped frequency of any mode": [float(np.min(np.abs(lam[i].imag[lam[i].imag > 0])) / (2 * np.pi))
                                                for i in range(2)],
        "front / rear ride frequency": [[evaluate_one(d, EpisodeConfig(vehicle=v))[k] for k in
                                         ("front_ride_freq_hz", "rear_ride_freq_hz")] for d in (gp, ga)],
    }
    return out


def _table3(graph: Mapping[str, Mapping[str, Any]], optima: Mapping[str, Mapping[str, Any]]) -> list[str]:
    cols = [("GA passive", "paper-ga-passive", "ga-passive"), ("GA active", "paper-ga-active", "ga-active"),
            ("SA passive", "paper-sa-passive", "sa-passive"), ("SA active", "paper-sa-active", "sa-active")]
    lines = []
    for title, paper_name, opt_name in cols:
        lines += [f"### {title}", "",
                  "| quantity | unit | paper | ours, paper's design (graph) | diff | our optimum | diff |",
                  "|---|---|---|---|---|---|---|"]
        pt = PAPER_TABLE3[paper_name]
        g = graph.get(paper_name)
        o = optima.get(opt_name, {}).get("best")
        d = PAPER_DESIGNS[paper_name]
        for name in ("kp", "cp", "kf", "cf", "kr", "cr"):
            ov = o["design"][name] if o else float("nan")
            lines.append(f"| design {name} | {'N/m' if name[0] == 'k' else 'N s/m'} | {getattr(d, name):g} | "
                         f"{getattr(d, name):g} | | {ov:.0f} | {_pct(ov, getattr(d, name))} |")
        for label, key, pkey, idx, unit in ROWS:
            pv = float(pt[pkey][idx] if idx is not None else pt[pkey])
            gv = _val(g, key, idx) if g else float("nan")
            ov = _val(o, key, idx) if o else float("nan")
            lines.append(f"| {md_cell(label)} | {unit} | {pv:.4g} | {gv:.4g} | {_pct(gv, pv)} | {ov:.4g} | "
                         f"{_pct(ov, pv)} |")
        if o:
            gy = f"{g['objective']:.4g} / {g['feasible']}" if g else ""
            lines.append(f"| objective Y / feasible | | | {gy} | | {o['objective']:.4g} / {o['feasible']} | |")
        lines.append("")
    return lines


def write_report(out_dir: Path, *, graph: Mapping[str, Mapping[str, Any]], optima: Mapping[str, Mapping[str, Any]],
                 study: Mapping[str, Any], figures: Sequence[Path], timings: Mapping[str, float],
                 bags: Sequence[Path] = (), pareto: Mapping[str, Any] | None = None,
                 notes: Sequence[str] = (), sections: Sequence[str] = (),
                 comparison: Mapping[str, Any] | None = None) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into ``out_dir``; return their paths."""
    L: list[str] = ["# susp_ros: reproduction of "
                    "'Optimal Design of Passenger Car Suspension for Ride and Road Holding'",
                    "",
                    "Generated by `make demo` (`susp demo`). Every number below was measured in this run.",
                    "Episodes of the paper's designs ran through the ROS 2 node graph (separate processes over DDS);",
                    "optimisations ran through the optimizer node with the batch back-end (evaluator nodes).", ""]
    L += ["## Table 3: paper vs our simulation of the paper's design vs our GA / SA optimum", "",
          "Corner rows are given in the paper's order (FL, FR, RL, RR). 'diff' is relative to the paper's value.", ""]
    L += _table3(graph, optima)
    L += ["## Optimisation runs", "",
          "| run | method | evaluations | wall time (s) | best objective | feasible found | paper's time (s) |",
          "|---|---|---|---|---|---|---|"]
    paper_t = {"ga-passive": 1790, "ga-active": 1650, "sa-passive": 2050, "sa-active": 1890}
    for k, s in optima.items():
        L.append(f"| {k} | {s['method']} (pop {s.get('pop_size')}) seed {s['seed']} | {s['n_evals']} | "
                 f"{s['wall_time_s']:.1f} | {s['best_objective']:.4g} | {s['feasible_any']} | {paper_t.get(k, '-')} |")
    L.append("")
    if pareto:
        L += [f"NSGA-II ({pareto['n_evals']} evaluations, {pareto['wall_time_s']:.1f} s) found "
              f"{len(pareto['pareto']['F'])} non-dominated feasible designs (seat weighted RMS vs max tyre "
              "deflection vs max suspension travel): `pareto.png`.", ""]
    if comparison:
        L += _comparison_lines(comparison)
    s = study
    L += ["## Why our numbers differ from the paper's (measured)", ""]
    w = s["wrms_windows"]
    L += ["**1. The averaging time of the weighted RMS is not stated.** The paper's road lasts about "
          f"{list(w)[0].split('(')[1].rstrip(')')}; the weighted RMS of the same seat signal (GA passive design) "
          "depends strongly "
          "on the window it is averaged over:", "",
          "| window | seat a_w (m/s^2) |", "|---|---|"] + [f"| {k} | {v:.4f} |" for k, v in w.items()] + [
          f"| 10 s, unweighted | {s['rms_unweighted_10s']:.4f} |", "",
          "The paper's 0.3032 m/s^2 lies inside this range; our default (the whole 10 s episode, ISO 2631-1 Wk, "
          "digital realisation within 0.03 % of the analog weighting up to 80 Hz) is documented in the core.", ""]
    fl = s["force_limit"]
    L += ["**2. The 25 N force limit cannot produce the paper's active results.** GA active design:", "",
          "| case | seat a_w (m/s^2) | max seat acc (m/s^2) | max actuator force (N) |", "|---|---|---|---|"]
    for k, r in fl.items():
        L.append(f"| {k} | {r['seat_wrms']:.4f} | {r['seat_acc_max']:.4f} | {max(r['actuator_force_max']):.0f} |")
    L += ["", "With 25 N the active car is practically the passive car; the LQR that gives the paper's active "
          "column needs forces of a few kN. Our default is no limit (configurable).", ""]
    L += ["**3. The paper's angles labelled 'degrees' are radians.** Our max pitch of the GA passive design is "
          f"{graph['paper-ga-passive']['pitch_max_rad']:.4f} rad = "
          f"{graph['paper-ga-passive']['pitch_max_deg']:.3f} deg; "
          f"the paper prints {PAPER_TABLE3['paper-ga-passive']['pitch_max_printed']} 'degrees'. Its pitch acceleration "
          "(rad/s^2) is consistent with an angle of this size in radians, not in degrees.", ""
          ] if "paper-ga-passive" in graph else []
    L += ["**4. The printed equations contain typos.** Taken literally the tyre term is K_i (Z_i - Q_i) instead of "
          "Kt (Z_i - Q_i); the roll and pitch rows have sign errors and shifted entries. We derived the model from "
          "Newton's laws (tested against an independent free-body force balance). The effect of the tyre typo alone "
          "(GA passive design):", "", "| tyre stiffness | seat a_w | max seat acc | max tyre defl FL |",
          "|---|---|---|---|"]
    for k, r in s["tyre_typo"].items():
        L.append(f"| {k} | {r['seat_wrms']:.4f} | {r['seat_acc_max']:.4f} | {r['tyre_defl_max'][0]:.4f} |")
    L += ["", "**5. 'Natural frequency of the seat' is not defined in the paper.** Candidates (GA passive, GA active) "
          "against the paper's 1.2015 / 1.0902 Hz:", "", "| definition | GA passive | GA active |", "|---|---|---|"]
    for k, v in s["frequencies"].items():
        if k.startswith("front"):
            L.append(f"| {k} | {v[0][0]:.3f} / {v[0][1]:.3f} | {v[1][0]:.3f} / {v[1][1]:.3f} |")
        else:
            L.append(f"| {k} | {v[0]:.4f} | {v[1]:.4f} |")
    L += ["", "**6. Other unstated choices** that move the numbers: the seat position (we put it 0.375 m to the right, "
          "as the text says), the road's sign (bumps as printed vs depressions: the maxima are the same, a linear "
          "model), jerk (backward difference of the sampled acceleration), the LQR weights (ours are fitted; the "
          "paper gives none), and the roll excitation by the 0.2 s left/right delay.", ""]
    L += [f"- {n}" for n in notes]
    L += ["", *sections] if sections else []
    L += ["", "## Run times", "", "| step | wall time (s) |", "|---|---|"]
    L += [f"| {k} | {v:.1f} |" for k, v in timings.items()]
    L += ["", "The paper reports 1790 s (GA) and 2050 s (SA) per passive optimisation in MATLAB.", ""]
    if bags:
        L += ["## Recorded episodes (MCAP)", ""]
        L += [f"- `bags/{b.name}` (`susp bag info bags/{b.name}`, `susp bag play bags/{b.name}`)" for b in bags]
        L += [""]
    L += ["## Figures", ""] + [f"![{Path(p).stem}]({Path(p).as_posix()})" for p in figures] + [""]
    md = out_dir / "report.md"
    md.write_text("\n".join(L))
    htm = out_dir / "report.html"
    htm.write_text(_html("\n".join(L)))
    return md, htm


#: the page around the report's HTML body: a title and a style for the tables and figures
_HTML_PAGE = ("<!doctype html>\n<html><head><meta charset='utf-8'><title>susp_ros report</title>\n"
              "<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}table{{border-collapse:collapse}}"
              "td,th{{border:1px solid #ccc;padding:2px 6px;font-size:90%}}img{{max-width:100%}}</style>"
              "</head><body>\n{body}\n</body></html>\n")


def _html(md: str) -> str:
    """The report's Markdown as an HTML page (Python-Markdown with its ``tables`` extension)."""
    import markdown

    return _HTML_PAGE.format(body=markdown.markdown(md, extensions=["tables"], output_format="html"))
