"""Report figures: the paper's Figures 3-24, an overview panel, GA/SA convergence and Pareto fronts.

Pure Python + matplotlib, no ROS.  matplotlib is imported lazily inside the
functions (``import susp_ros.plots`` stays cheap) and always with the
non-interactive Agg backend, so the plots work headless (CI, ROS nodes).

Time histories come from :func:`susp_ros.core.evaluate.time_histories`::

    runs = {"passive": time_histories(PAPER_DESIGNS["paper-ga-passive"], EpisodeConfig(mode="passive")),
            "active": time_histories(PAPER_DESIGNS["paper-ga-active"], EpisodeConfig(mode="active"))}
    plot_time_histories(runs, Path("results/figures"))

Every signal is plotted in the model's SI units (m, m/s^2, m/s^3, rad,
rad/s^2, N); :data:`FIGURES` records unit and scale of each paper figure.
Corner numbering is the model's: 1 front left, 2 rear left, 3 front right,
4 rear right (the paper's Figures 11-14, 15-18 and 21-24 use the same order).
The paper's "tyre displacement" figures (15-18) are drawn as the tyre
deflection Z_i - Q_i (wheel minus road elevation) and titled so.

Output is deterministic: no timestamps or random state; the same data give
byte-identical PNG files.
"""
from __future__ import annotations

import re
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "FigureSpec",
    "FIGURES",
    "FIGURE_NUMBERS",
    "OVERVIEW_FIGURES",
    "Run",
    "plot_time_histories",
    "plot_overview",
    "plot_convergence",
    "plot_pareto",
]

#: One run: ``(t, y)`` with t (N+1,) sample times (s) and y mapping signal name -> (N+1,) array.
Run = tuple[np.ndarray, Mapping[str, np.ndarray]]


class FigureSpec(NamedTuple):
    """One of the paper's Figures 3-24 (a plain tuple, so it unpacks as the 6 fields).

    Attributes
    ----------
    number : paper figure number (3..24)
    stem : PNG file stem, e.g. ``"fig03_seat_displacement"``
    title : figure title without the "Figure N:" prefix and the "vs time" suffix
    signals : output names plotted (see :data:`susp_ros.core.model.OUTPUT_NAMES`)
    ylabel : y axis label with unit of the *scaled* values, e.g. ``"displacement (m)"``
    scale : factor applied to the model's SI signal before plotting (1.0: SI as is)
    """

    number: int
    stem: str
    title: str
    signals: tuple[str, ...]
    ylabel: str
    scale: float = 1.0


_CORNERS = ((1, "Front left"), (2, "Rear left"), (3, "Front right"), (4, "Rear right"))
# Paper figure numbers of the per-corner figures, corner i -> number.
_TRAVEL_FIG = {1: 11, 2: 12, 3: 13, 4: 14}
_TYRE_FIG = {1: 15, 2: 16, 3: 17, 4: 18}
_FORCE_FIG = {1: 21, 2: 22, 3: 23, 4: 24}


def _build_figures() -> list[FigureSpec]:
    f: list[FigureSpec] = [
        FigureSpec(3, "fig03_seat_displacement", "Seat displacement", ("seat_disp",), "displacement (m)"),
        FigureSpec(4, "fig04_sprung_mass_displacement", "Sprung mass vertical displacement", ("body_disp",),
                   "displacement (m)"),
        FigureSpec(5, "fig05_pitch", "Sprung mass pitch displacement", ("pitch",), "pitch angle (rad)"),
        FigureSpec(6, "fig06_roll", "Sprung mass roll displacement", ("roll",), "roll angle (rad)"),
        FigureSpec(7, "fig07_seat_acceleration", "Seat acceleration", ("seat_acc",), "acceleration (m/s^2)"),
        FigureSpec(8, "fig08_sprung_mass_acceleration", "Sprung mass vertical acceleration", ("body_acc",),
                   "acceleration (m/s^2)"),
        FigureSpec(9, "fig09_roll_acceleration", "Sprung mass roll acceleration", ("roll_acc",),
                   "roll acceleration (rad/s^2)"),
        FigureSpec(10, "fig10_pitch_acceleration", "Sprung mass pitch acceleration", ("pitch_acc",),
                   "pitch acceleration (rad/s^2)"),
    ]
    for i, name in _CORNERS:
        stem = name.lower().replace(" ", "_")
        f.append(FigureSpec(_TRAVEL_FIG[i], f"fig{_TRAVEL_FIG[i]:02d}_suspension_travel_{stem}",
                            f"{name} suspension travel", (f"travel_{i}",), "suspension travel (m)"))
    for i, name in _CORNERS:
        stem = name.lower().replace(" ", "_")
        f.append(FigureSpec(_TYRE_FIG[i], f"fig{_TYRE_FIG[i]:02d}_tyre_deflection_{stem}",
                            f"{name} tyre displacement (tyre deflection Z_{i} - Q_{i})", (f"tyre_defl_{i}",),
                            "tyre deflection (m)"))
    f += [
        FigureSpec(19, "fig19_seat_jerk", "Seat jerk", ("seat_jerk",), "jerk (m/s^3)"),
        FigureSpec(20, "fig20_sprung_mass_jerk", "Sprung mass jerk", ("body_jerk",), "jerk (m/s^3)"),
    ]
    for i, name in _CORNERS:
        stem = name.lower().replace(" ", "_")
        f.append(FigureSpec(_FORCE_FIG[i], f"fig{_FORCE_FIG[i]:02d}_actuator_force_{stem}",
                            f"{name} actuator force", (f"force_{i}",), "actuator force (N)"))
    f.sort(key=lambda s: s.number)
    return f


#: The paper's Figures 3-24 in figure order (22 entries), each "passive vs active" against time.
FIGURES: list[FigureSpec] = _build_figures()
FIGURE_NUMBERS: tuple[int, ...] = tuple(s.number for s in FIGURES)
_BY_NUMBER: dict[int, FigureSpec] = {s.number: s for s in FIGURES}

#: Paper figures of the 4x3 overview panel (row by row).
#: Columns: displacement, acceleration, seat jerk / front-left corner signals.
OVERVIEW_FIGURES: tuple[int, ...] = (3, 7, 19, 4, 8, 11, 5, 10, 15, 6, 9, 21)

# ---------------------------------------------------------------------------- style

FIGSIZE = (8.0, 4.5)  # inches, every single-panel figure
_RC: dict[str, Any] = {
    "font.size": 11,
    "axes.titlesize": 12,
    "axes.labelsize": 11,
    "xtick.labelsize": 10,
    "ytick.labelsize": 10,
    "legend.fontsize": 10,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linestyle": "-",
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.4,
    "axes.formatter.useoffset": False,
    # plain decimals (0.002, 3000) instead of a "1e-3" offset text that can hit the title
    "axes.formatter.limits": (-5, 6),
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
    "svg.hashsalt": "susp_ros",
}
# Run i gets colour/line style i (cycled): passive blue solid, active orange dashed, ...
_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
_STYLES = ("-", "--", "-.", ":")
_MARKERS = ("*", "D", "s", "^", "v", "P", "X", "o")


def _pyplot() -> Any:
    """matplotlib.pyplot with the Agg backend forced (headless, deterministic)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


@contextmanager
def _figure(figsize: tuple[float, float], nrows: int = 1, ncols: int = 1,
            **kw: Any) -> Iterator[tuple[Figure, Any]]:
    """A pyplot figure under the module's rc style, always closed afterwards."""
    plt = _pyplot()
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(nrows, ncols, figsize=figsize, **kw)
        try:
            yield fig, axes
        finally:
            plt.close(fig)


def _save(fig: Figure, path: Path, dpi: int) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Only a fixed Software key: no creation time, so the bytes are reproducible.
    fig.savefig(path, dpi=dpi, format="png", metadata={"Software": "susp_ros.plots (matplotlib)"})
    return path


_SUP = {"2": "\u00b2", "3": "\u00b3"}


def _pretty(text: str) -> str:
    """Render plain-ASCII labels nicely: ``m/s^2`` -> m/s², ``Z_1 - Q_1`` -> math text."""
    text = re.sub(r"\^([23])", lambda m: _SUP[m.group(1)], text)
    return re.sub(r"\bZ_(\w) - Q_(\w)\b", r"$Z_\1 - Q_\2$", text)


def _style(k: int) -> dict[str, Any]:
    return {"color": _COLORS[k % len(_COLORS)], "linestyle": _STYLES[k % len(_STYLES)]}


# ---------------------------------------------------------------------------- time histories

def _check_runs(runs: Mapping[str, Run]) -> dict[str, tuple[np.ndarray, Mapping[str, np.ndarray]]]:
    if not runs:
        raise ValueError("runs is empty: give at least one {label: (t, y)}")
    out = {}
    for label, run in runs.items():
        try:
            t, y = run
        except (TypeError, ValueError):
            raise ValueError(f"run {label!r} must be a (t, y) pair") from None
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"run {label!r}: t must be 1-D with >= 2 samples, got shape {t.shape}")
        if not isinstance(y, Mapping):
            raise ValueError(f"run {label!r}: y must be a mapping signal name -> array")
        out[str(label)] = (t, y)
    return out


def _series(run: tuple[np.ndarray, Mapping[str, np.ndarray]], signal: str, label: str,
            scale: float) -> np.ndarray | None:
    """Scaled samples of one signal, or None if missing or identically zero (nothing to show)."""
    t, y = run
    if signal not in y:
        return None
    v = np.asarray(y[signal], dtype=float)
    if v.shape != t.shape:
        raise ValueError(f"run {label!r}: signal {signal!r} has shape {v.shape}, t has {t.shape}")
    if not np.any(v[np.isfinite(v)] != 0.0):
        return None
    return v * scale


def _draw_spec(ax: Axes, spec: FigureSpec, runs: Mapping[str, tuple[np.ndarray, Mapping[str, np.ndarray]]],
               legend: bool = True) -> int:
    """Draw every run's signals of one figure spec on ax; return the number of lines drawn."""
    n = 0
    multi = len(spec.signals) > 1
    for k, (label, run) in enumerate(runs.items()):
        for j, sig in enumerate(spec.signals):
            v = _series(run, sig, label, spec.scale)
            if v is None:
                continue
            st = _style(k * len(spec.signals) + j if multi else k)
            ax.plot(run[0], v, label=f"{label} {sig}" if multi else label, **st)
            n += 1
    ax.set_xlabel("time (s)")
    ax.set_ylabel(_pretty(spec.ylabel))
    ax.grid(True)
    if n:
        t_all = [run[0] for run in runs.values()]
        ax.set_xlim(min(float(t[0]) for t in t_all), max(float(t[-1]) for t in t_all))
        if legend:
            ax.legend(loc="best", frameon=True, framealpha=0.9)
    return n


def _select(figures: Sequence[int] | None) -> list[FigureSpec]:
    if figures is None:
        return list(FIGURES)
    wanted = set()
    for n in figures:
        if int(n) not in _BY_NUMBER:
            raise ValueError(f"unknown paper figure {n!r}; valid: {FIGURE_NUMBERS[0]}..{FIGURE_NUMBERS[-1]}")
        wanted.add(int(n))
    return [s for s in FIGURES if s.number in wanted]


def plot_time_histories(runs: Mapping[str, Run], out_dir: Path, prefix: str = "",
                        figures: Sequence[int] | None = None, dpi: int = 110) -> list[Path]:
    """Write the paper's Figures 3-24, one PNG each, every run overlaid against time.

    Parameters
    ----------
    runs : label -> ``(t, y)``: t (N+1,) times (s), y signal name -> (N+1,) array in SI units
        (m, m/s^2, m/s^3, rad, rad/s^2, N), e.g. the output of ``time_histories``.  The
        label (e.g. ``"passive"``, ``"active"``) is the legend entry; run i keeps colour and
        line style i in every figure.
    out_dir : directory of the PNGs (created if needed); file ``{prefix}{stem}.png``
    prefix : file name prefix, e.g. ``"ga_"``
    figures : paper figure numbers to write (default all of 3..24); unknown numbers raise
    dpi : resolution (dots per inch) of the 8 x 4.5 inch figures (110 -> 880 x 495 px)

    Returns
    -------
    Paths written, in figure order.  A figure whose signals are missing or identically zero
    in every run (e.g. the actuator forces, 21-24, of passive-only runs) is skipped; within
    a written figure such a run is simply left out (the passive run has no force line).

    Raises
    ------
    ValueError : empty runs, malformed run, signal length != len(t), unknown figure number
    """
    checked = _check_runs(runs)
    specs = _select(figures)
    out_dir = Path(out_dir)
    written: list[Path] = []
    for spec in specs:
        if not any(_series(r, s, lab, spec.scale) is not None for lab, r in checked.items() for s in spec.signals):
            continue
        with _figure(FIGSIZE) as (fig, ax):
            _draw_spec(ax, spec, checked)
            ax.set_title(_pretty(f"Figure {spec.number}: {spec.title} vs time"))
            fig.tight_layout()
            written.append(_save(fig, out_dir / f"{prefix}{spec.stem}.png", dpi))
    return written


def plot_overview(runs: Mapping[str, Run], path: Path, figures: Sequence[int] = OVERVIEW_FIGURES,
                  ncols: int = 3, dpi: int = 110) -> Path:
    """One multi-panel summary PNG of the most important signals (default 4 x 3 panels).

    Parameters
    ----------
    runs : as :func:`plot_time_histories` (label -> ``(t, y)``, SI units)
    path : PNG file written (parent directories created)
    figures : paper figure numbers of the panels, row by row (default :data:`OVERVIEW_FIGURES`:
        seat / body displacement and acceleration, pitch, roll, their accelerations, front-left
        travel, tyre deflection, seat jerk and actuator force)
    ncols : panels per row
    dpi : resolution; the figure is 4.2 inches wide per column and 2.9 inches high per row

    A panel whose signals are missing or zero in every run shows "no data" instead of axes.
    One legend for all panels is drawn above them.

    Returns
    -------
    path
    """
    checked = _check_runs(runs)
    specs = [_BY_NUMBER[s.number] for s in _select(figures)]
    order = {int(n): i for i, n in enumerate(figures)}
    specs.sort(key=lambda s: order[s.number])
    nrows = max(1, -(-len(specs) // ncols))
    with _figure((4.2 * ncols, 2.9 * nrows + 0.5), nrows, ncols, squeeze=False,
                 layout="constrained") as (fig, axes):
        for ax, spec in zip(axes.flat, specs, strict=False):  # the grid may have more axes than specs
            n = _draw_spec(ax, spec, checked, legend=False)
            ax.set_title(_pretty(f"Fig. {spec.number}: {_short(spec.title)}"), fontsize=10.5)
            ax.xaxis.label.set_size(9.5)
            ax.yaxis.label.set_size(9.5)
            ax.tick_params(labelsize=9)
            if not n:
                ax.set_axis_off()
                ax.text(0.5, 0.5, "no data (zero in every run)", ha="center", va="center",
                        transform=ax.transAxes, color="0.4")
        for ax in list(axes.flat)[len(specs):]:
            ax.set_axis_off()
        handles = [_line(k) for k in range(len(checked))]
        fig.legend(handles, list(checked), loc="outside upper center", ncol=min(len(checked), 6),
                   frameon=False)
        return _save(fig, path, dpi)


def _short(title: str) -> str:
    """Compact panel title: drops the paper's long wording of the tyre figures."""
    return re.sub(r"tyre displacement \(tyre deflection (.*)\)", r"tyre deflection \1", title)


def _line(k: int) -> Any:
    from matplotlib.lines import Line2D
    return Line2D([], [], linewidth=1.6, **_style(k))


# ---------------------------------------------------------------------------- optimisation plots

def _use_log_y(values: Sequence[np.ndarray]) -> bool:
    """True when the finite values are all positive and span more than 2 decades."""
    finite = [np.asarray(v, dtype=float)[np.isfinite(v)] for v in values]
    allv = np.concatenate(finite) if finite else np.empty(0)
    if allv.size == 0 or np.any(allv <= 0.0):
        return False
    return bool(allv.max() / allv.min() > 100.0)


def plot_convergence(histories: Mapping[str, tuple[Any, Any]], path: Path, title: str,
                     dpi: int = 110) -> Path:
    """Best penalised objective against the number of evaluations, one line per optimiser run.

    Parameters
    ----------
    histories : label (e.g. ``"GA passive"``, ``"SA passive"``) -> ``(evals, best)``: evals (n,)
        cumulative objective evaluations (-), best (n,) best-so-far penalised objective Y (m/s^2).
        Drawn as given (steps after each point); non-finite values are left out.
    path : PNG file written (parent directories created)
    title : figure title
    dpi : resolution of the 8 x 4.5 inch figure

    The y axis is logarithmic when every finite value is positive and they span more than
    two decades (e.g. a failed first candidate at 1e9 followed by feasible values ~ 0.3).

    Returns
    -------
    path

    Raises
    ------
    ValueError : empty histories, evals and best of different lengths
    """
    if not histories:
        raise ValueError("histories is empty")
    data = {}
    for label, (ev, best) in histories.items():
        ev = np.asarray(ev, dtype=float).ravel()
        best = np.asarray(best, dtype=float).ravel()
        if ev.shape != best.shape:
            raise ValueError(f"history {label!r}: evals {ev.shape} and best {best.shape} differ")
        ok = np.isfinite(ev) & np.isfinite(best)
        data[str(label)] = (ev[ok], best[ok])
    with _figure(FIGSIZE) as (fig, ax):
        for k, (label, (ev, best)) in enumerate(data.items()):
            if ev.size:
                final = f"{label} (final {best[-1]:.4g})"
                ax.plot(ev, best, drawstyle="steps-post", label=final, **_style(k))
        if _use_log_y([b for _, b in data.values()]):
            ax.set_yscale("log")
        ax.set_xlabel("evaluations (-)")
        ax.set_ylabel(_pretty("best penalised objective Y (m/s^2)"))
        ax.set_title(_pretty(title))
        ax.grid(True, which="both")
        if any(ev.size for ev, _ in data.values()):
            ax.legend(loc="best")
        fig.tight_layout()
        return _save(fig, path, dpi)


def plot_seat_acceleration(runs: Mapping[str, Run], path: Path, title: str = "seat acceleration, paper road",
                           dpi: int = 110) -> Path:
    """Seat vertical acceleration (m/s^2) against time, every run on one plot (the controller comparison).

    Parameters
    ----------
    runs : label -> (t (N+1,) s, signals with ``seat_acc``), e.g. from
        :func:`susp_ros.core.evaluate.time_histories`
    path : PNG written;  title : figure title;  dpi : resolution
    """
    data = _check_runs(runs)
    with _figure(FIGSIZE) as (fig, ax):
        for k, (label, (t, y)) in enumerate(data.items()):
            ax.plot(t, y["seat_acc"], label=label, lw=1.0, **_style(k))
        ax.set_xlabel("time (s)")
        ax.set_ylabel(_pretty("seat acceleration (m/s^2)"))
        ax.set_title(_pretty(title))
        ax.grid(True)
        ax.legend(loc="best", fontsize="small")
        fig.tight_layout()
        return _save(fig, path, dpi)


_PAIRS = ((0, 1), (0, 2), (1, 2))


def plot_pareto(F: np.ndarray, path: Path,
                labels: Sequence[str] = ("seat weighted RMS (m/s^2)", "max tyre deflection (m)",
                                         "max suspension travel (m)"),
                highlight: Mapping[str, np.ndarray] | None = None, title: str | None = None,
                dpi: int = 110) -> Path:
    """The three pairwise 2-D projections of a 3-objective Pareto front (1 x 3 panels).

    Parameters
    ----------
    F : (n, 3) objective values of the front (units of ``labels``); non-finite rows are left out
    path : PNG file written (parent directories created)
    labels : the three objective names with units, in the column order of F
    highlight : optional label -> (3,) or (k, 3) points drawn as large labelled markers in every
        panel (e.g. the paper's designs and the GA optimum), listed in one legend below the panels
    title : optional overall title (default "Pareto front (n points)")
    dpi : resolution; the figure is 13 x 4.5 inches

    Returns
    -------
    path

    Raises
    ------
    ValueError : F not (n, 3), labels not 3, highlight point not 3 values
    """
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F must have shape (n, 3), got {F.shape}")
    if len(labels) != 3:
        raise ValueError(f"labels must have 3 entries, got {len(labels)}")
    F = F[np.all(np.isfinite(F), axis=1)]
    hl: dict[str, np.ndarray] = {}
    for name, pts in (highlight or {}).items():
        p = np.atleast_2d(np.asarray(pts, dtype=float))
        if p.shape[1] != 3:
            raise ValueError(f"highlight {name!r} must be (3,) or (k, 3), got {np.shape(pts)}")
        hl[str(name)] = p
    with _figure((13.0, 4.5), 1, 3, layout="constrained") as (fig, axes):
        for ax, (i, j) in zip(axes, _PAIRS, strict=True):
            if F.size:
                ax.scatter(F[:, i], F[:, j], s=14, color="0.45", alpha=0.7, linewidths=0,
                           label="Pareto front", zorder=2)
            for k, (name, p) in enumerate(hl.items()):
                ax.scatter(p[:, i], p[:, j], s=110 if _MARKERS[k % len(_MARKERS)] == "*" else 60,
                           marker=_MARKERS[k % len(_MARKERS)], color=_COLORS[(k + 1) % len(_COLORS)],
                           edgecolors="black", linewidths=0.6, label=name, zorder=3, clip_on=False)
            ax.set_xlabel(_pretty(labels[i]))
            ax.set_ylabel(_pretty(labels[j]))
            ax.margins(0.06)
            ax.grid(True)
        handles, names = axes[0].get_legend_handles_labels()
        fig.suptitle(_pretty(title if title is not None else f"Pareto front ({F.shape[0]} points)"))
        if handles:
            # below the panels: an "outside upper" legend would overlap the suptitle
            fig.legend(handles, names, loc="outside lower center", ncol=min(len(handles), 5), frameon=False)
        return _save(fig, path, dpi)


# ---------------------------------------------------------------------------- frequency domain

def plot_transmissibility(curves: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]], path: Path,
                          weighting: tuple[np.ndarray, np.ndarray] | None = None,
                          title: str = "Transmissibility, road under all four wheels in phase",
                          dpi: int = 110) -> Path:
    """|FRF| of seat acceleration and dynamic tyre load per metre of road, log-log, one line per design.

    Parameters
    ----------
    curves : label -> ``(f, seat, load)``: f (n,) Hz, seat (n,) |seat acceleration / road| (m/s^2 per m),
        load (n,) |dynamic tyre load / road| (N per m)
    path : PNG file written
    weighting : optional ``(f, |W|)`` drawn dashed on a second axis of the seat panel (e.g. ISO 2631-1 Wk)
    """
    if not curves:
        raise ValueError("curves is empty")
    with _figure((12.0, 4.6), 1, 2, layout="constrained") as (fig, axes):
        for k, (name, (f, seat, load)) in enumerate(curves.items()):
            axes[0].loglog(f, seat, label=name, **_style(k))
            axes[1].loglog(f, load, label=name, **_style(k))
        axes[0].set_ylabel(_pretty("|seat acceleration / road| (m/s^2 per m)"))
        axes[1].set_ylabel("|dynamic tyre load FL / road| (N per m)")
        for ax in axes:
            ax.set_xlabel("frequency (Hz)")
            ax.grid(True, which="both", alpha=0.4)
        if weighting is not None:
            ax2 = axes[0].twinx()
            ax2.semilogx(weighting[0], weighting[1], color="0.35", linestyle=(0, (4, 2)), linewidth=1.2,
                         label="ISO 2631-1 Wk")
            ax2.set_ylabel("|Wk| (-)")
            ax2.set_ylim(0.0, 1.2)
            ax2.legend(loc="lower center", frameon=False)
        axes[0].legend(loc="upper left", fontsize=9)
        fig.suptitle(title)
        return _save(fig, path, dpi)


def plot_spectral_comfort(speeds: np.ndarray, values: Mapping[str, Mapping[str, np.ndarray]], path: Path,
                          bands: Sequence[tuple[str, float | None, float | None]] | None = None,
                          title: str = "Spectral ride comfort on ISO 8608 roads", dpi: int = 110) -> Path:
    """Wk-weighted RMS seat acceleration against speed, one panel per design, one line per road class.

    Parameters
    ----------
    speeds : (n,) m/s
    values : design label -> {road class: (n,) seat a_w (m/s^2)}
    bands : comfort reactions ``(label, lower, upper)`` shaded behind the lines
        (default ISO 2631-1 Annex C, :data:`susp_ros.core.iso2631.COMFORT_BANDS`)
    """
    if not values:
        raise ValueError("values is empty")
    if bands is None:
        from .core.iso2631 import COMFORT_BANDS
        bands = COMFORT_BANDS
    speeds = np.asarray(speeds, dtype=float)
    n = len(values)
    with _figure((4.6 * n, 4.6), 1, n, layout="constrained", sharey=True) as (fig, axes):
        axes = np.atleast_1d(axes)
        allv = np.concatenate([np.asarray(v, dtype=float).ravel() for d in values.values() for v in d.values()])
        lo, hi = max(np.nanmin(allv) / 1.5, 1e-3), np.nanmax(allv) * 1.5
        grey = ("#ffffff", "#eeeeee", "#dddddd", "#cccccc", "#bbbbbb", "#aaaaaa")
        for ax, (name, by_class) in zip(axes, values.items(), strict=True):
            for j, (label, b0, b1) in enumerate(bands):
                ax.axhspan(b0 if b0 is not None else lo, b1 if b1 is not None else hi,
                           color=grey[j % len(grey)], alpha=0.6, zorder=0, linewidth=0)
                if b0 is not None:
                    ax.axhline(b0, color="0.5", linewidth=0.6, zorder=1)
                    ax.text(speeds[0], b0 * 1.03, label, fontsize=7, color="0.3", va="bottom", zorder=1)
            for k, (cls, y) in enumerate(by_class.items()):
                ax.semilogy(speeds, y, marker=_MARKERS[(k + 2) % len(_MARKERS)], markersize=4,
                            label=f"class {cls}", zorder=3, **_style(k))
            ax.set_ylim(lo, hi)
            ax.set_title(name, fontsize=10)
            ax.set_xlabel("speed (m/s)")
            ax.grid(True, which="both", alpha=0.3)
        axes[0].set_ylabel(_pretty("seat a_w, Wk-weighted RMS (m/s^2)"))
        axes[-1].legend(loc="lower right", fontsize=8)
        fig.suptitle(title)
        return _save(fig, path, dpi)


__all__ += ["plot_transmissibility", "plot_spectral_comfort"]
