"""Tests of susp_ros.plots: the paper's Figures 3-24, overview, convergence and Pareto plots.

Real data: 3 s episodes of the paper's GA designs (passive and LQR active) from
``time_histories``.  Every PNG is read back and checked to be an image of the
expected size that is not blank.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from susp_ros import plots
from susp_ros.core.evaluate import EpisodeConfig, time_histories
from susp_ros.core.model import OUTPUT_NAMES
from susp_ros.core.params import PAPER_DESIGNS

ALL = list(range(3, 25))
FORCE_FIGS = [21, 22, 23, 24]


@pytest.fixture(scope="module")
def runs() -> dict:
    return {
        "passive": time_histories(PAPER_DESIGNS["paper-ga-passive"], EpisodeConfig(mode="passive", duration=3.0)),
        "active": time_histories(PAPER_DESIGNS["paper-ga-active"], EpisodeConfig(mode="active", duration=3.0)),
    }


def _check_png(path: Path, size: tuple[int, int] | None = None) -> np.ndarray:
    import matplotlib.image as mpimg

    assert path.is_file(), path
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    if size is not None:
        w, h = size
        assert abs(img.shape[1] - w) <= 2 and abs(img.shape[0] - h) <= 2, (path, img.shape)
    assert float(np.var(img[..., :3])) > 1e-4, f"{path} is blank"
    return img


def test_figures_table_matches_paper() -> None:
    nums = [s.number for s in plots.FIGURES]
    assert nums == ALL
    assert len({s.stem for s in plots.FIGURES}) == 22
    for spec in plots.FIGURES:
        number, stem, title, signals, ylabel, scale = spec  # unpacks as the documented 6-tuple
        assert stem.startswith(f"fig{number:02d}_")
        assert signals and all(s in OUTPUT_NAMES for s in signals)
        assert "(" in ylabel and ylabel.endswith(")"), ylabel  # unit in brackets
        assert scale == 1.0  # SI throughout
    by = {s.number: s for s in plots.FIGURES}
    assert by[3].signals == ("seat_disp",) and by[3].ylabel == "displacement (m)"
    assert by[5].signals == ("pitch",) and "rad" in by[5].ylabel
    assert by[6].signals == ("roll",) and "rad" in by[6].ylabel
    # corner order of the paper's figures: FL, RL, FR, RR = model corners 1..4
    for base, sig in ((11, "travel"), (15, "tyre_defl"), (21, "force")):
        assert [by[base + i].signals for i in range(4)] == [(f"{sig}_{i}",) for i in range(1, 5)]
    assert by[11].title.startswith("Front left") and by[12].title.startswith("Rear left")
    assert by[13].title.startswith("Front right") and by[14].title.startswith("Rear right")
    assert "tyre deflection Z_1 - Q_1" in by[15].title
    assert by[19].signals == ("seat_jerk",) and by[20].signals == ("body_jerk",)


def test_passive_and_active_write_all_22(runs: dict, tmp_path: Path) -> None:
    paths = plots.plot_time_histories(runs, tmp_path)
    assert len(paths) == 22
    assert [p.name for p in paths] == [f"{s.stem}.png" for s in plots.FIGURES]
    for p in paths:
        _check_png(p, (880, 495))  # 8 x 4.5 in at 110 dpi
    assert sorted(tmp_path.glob("*.png")) == sorted(paths)


def test_passive_only_skips_the_force_figures(runs: dict, tmp_path: Path) -> None:
    paths = plots.plot_time_histories({"passive": runs["passive"]}, tmp_path, prefix="p_")
    assert len(paths) == 18
    names = {p.name for p in paths}
    assert not any("actuator_force" in n for n in names)
    assert all(n.startswith("p_fig") for n in names)


def test_force_figures_written_when_any_run_has_forces(runs: dict, tmp_path: Path) -> None:
    paths = plots.plot_time_histories(runs, tmp_path, figures=FORCE_FIGS + [3], dpi=60)
    assert [p.name[:5] for p in paths] == ["fig03", "fig21", "fig22", "fig23", "fig24"]  # figure order
    for p in paths:
        _check_png(p, (480, 270))


def test_missing_signal_is_skipped_per_run(runs: dict, tmp_path: Path) -> None:
    t, y = runs["active"]
    partial = {k: v for k, v in y.items() if k != "seat_disp"}
    paths = plots.plot_time_histories({"active": (t, partial)}, tmp_path, figures=[3, 4])
    assert [p.name for p in paths] == ["fig04_sprung_mass_displacement.png"]
    both = plots.plot_time_histories({"active": (t, partial), "passive": runs["passive"]}, tmp_path / "b",
                                     figures=[3])
    assert len(both) == 1


def test_output_is_deterministic(runs: dict, tmp_path: Path) -> None:
    a = plots.plot_time_histories(runs, tmp_path / "a", figures=[7])
    b = plots.plot_time_histories(runs, tmp_path / "b", figures=[7])
    assert a[0].read_bytes() == b[0].read_bytes()


def test_bad_input_raises(runs: dict, tmp_path: Path) -> None:
    t, y = runs["passive"]
    with pytest.raises(ValueError, match="unknown paper figure"):
        plots.plot_time_histories(runs, tmp_path, figures=[2])
    with pytest.raises(ValueError, match="empty"):
        plots.plot_time_histories({}, tmp_path)
    with pytest.raises(ValueError, match="shape"):
        plots.plot_time_histories({"bad": (t, {"seat_disp": y["seat_disp"][:-1]})}, tmp_path, figures=[3])
    assert list(tmp_path.iterdir()) == []


def test_overview(runs: dict, tmp_path: Path) -> None:
    p = plots.plot_overview(runs, tmp_path / "sub" / "overview.png")
    img = _check_png(p)
    assert img.shape[1] > 1200 and img.shape[0] > 1200  # 4 x 3 panels
    # passive only: the force panel says "no data" but the file is still written
    _check_png(plots.plot_overview({"passive": runs["passive"]}, tmp_path / "overview_passive.png"))


def test_convergence_plot(tmp_path: Path) -> None:
    ev = np.arange(1, 401, dtype=float)
    ga = np.minimum.accumulate(np.r_[1e9, 0.3 + 3.0 * np.exp(-ev[1:] / 50.0)])
    sa = np.minimum.accumulate(0.31 + 1.0 * np.exp(-ev / 100.0))
    p = plots.plot_convergence({"GA passive": (ev, ga), "SA passive": (ev, sa)}, tmp_path / "conv.png",
                               "Convergence, passive")
    _check_png(p, (880, 495))
    # log axis only when the values span more than two decades
    assert plots._use_log_y([ga, sa])
    assert not plots._use_log_y([sa])
    assert not plots._use_log_y([np.array([0.0, 1e3])])
    with pytest.raises(ValueError):
        plots.plot_convergence({"x": (ev, ga[:-1])}, tmp_path / "bad.png", "bad")


def test_pareto_plot(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    th = np.linspace(0.0, np.pi / 2, 60)
    F = np.c_[0.2 + 0.1 * np.cos(th), 0.002 + 0.003 * np.sin(th), 0.01 + 0.02 * rng.random(60)]
    hl = {"GA optimum": np.array([0.25, 0.004, 0.02]),
          "paper designs": np.array([[0.3032, 0.005, 0.03], [0.31, 0.0045, 0.028]])}
    p = plots.plot_pareto(F, tmp_path / "pareto.png", highlight=hl)
    img = _check_png(p)
    assert img.shape[1] > 2 * img.shape[0]  # 1 x 3 panels
    _check_png(plots.plot_pareto(F, tmp_path / "pareto_plain.png"))
    with pytest.raises(ValueError):
        plots.plot_pareto(F[:, :2], tmp_path / "bad.png")
    with pytest.raises(ValueError):
        plots.plot_pareto(F, tmp_path / "bad.png", highlight={"x": np.zeros(2)})


def test_import_is_light() -> None:
    """No ROS, and matplotlib only once a plot is drawn."""
    root = Path(__file__).resolve().parent.parent
    code = ("import sys; import susp_ros.plots; "
            "bad = [m for m in ('matplotlib', 'rclpy') if m in sys.modules]; print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root,
                         env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}, check=True)
    assert out.stdout.strip() == ""


def test_seat_acceleration_of_every_law_on_one_plot(runs, tmp_path):
    both = dict(runs)
    both["skyhook"] = time_histories(PAPER_DESIGNS["paper-ga-passive"],
                                     EpisodeConfig(mode="active", controller="skyhook", duration=3.0))
    p = plots.plot_seat_acceleration(both, tmp_path / "laws.png")
    img = _check_png(p)
    assert img[..., :3].std() > 0.01


def test_comparison_section_of_the_report_marks_parameters_at_a_bound():
    from susp_ros.report import _comparison_lines

    r = {"seat_wrms": 0.1, "seat_vdv": 0.3, "travel_max": [0.01] * 4, "tyre_load_ratio_max": [0.2] * 4,
         "actuator_force_rms": [10.0, 20.0, 30.0, 40.0], "actuator_force_max": [50.0] * 4,
         "actuator_power_mean": [1.0, 2.0, 3.0, 4.0]}
    comp = {"budget": 800, "seed": 1, "rows": [{"label": "skyhook (optimised)", "controller": "skyhook",
                                                "params": {"c_sky": 9995.0}, "road": "paper road", "result": r}],
            "optim": {"skyhook": {"n_evals": 800, "wall_time_s": 1.0, "best_objective": 0.07,
                                  "params": {"c_sky": 9995.0}},
                      "hybrid": {"n_evals": 800, "wall_time_s": 1.0, "best_objective": 0.07,
                                 "params": {"c_sky": 5000.0, "c_gnd": 2500.0, "alpha": 0.5}}}}
    text = "\n".join(_comparison_lines(comp))
    assert ("| skyhook (optimised) | c_sky 9995 | paper road | 0.1000 | 0.3000 | 0.0100 | 0.200 | 40 | 50 | 10.0 |"
            in text)
    assert "| skyhook | 800 | 1.0 | 0.07 | c_sky |" in text and "| hybrid | 800 | 1.0 | 0.07 | - |" in text
