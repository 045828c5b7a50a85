"""``susp sweep`` end to end in this process and as a process: files, figures, one-line errors, and a sweep
killed with SIGKILL and resumed that gives the uninterrupted result."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from susp_ros.cli import main
from susp_ros.studies.functions import Ishigami

pytestmark = pytest.mark.core


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_sobol_of_ishigami_through_the_command(tmp_path, capsys):
    out = tmp_path / "is"
    assert main(["sweep", "--model", "ishigami", "--samples", "1024", "--seed", "2", "--quiet", "--json",
                 "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    r = summary["indices"]["y"]
    S1, ST = Ishigami().indices()
    assert np.all(np.abs(np.array(r["S1"]) - S1) <= np.array(r["S1_conf"]))
    assert np.all(np.abs(np.array(r["ST"]) - ST) <= np.array(r["ST_conf"]))
    assert summary == json.loads((out / "summary.json").read_text())
    assert summary["figures"] == ["indices.png", "scatter.png"]
    rows = _rows(out / "results.csv")
    assert [int(x["index"]) for x in rows] == list(range(1024 * 5))  # every sample once
    samples = _rows(out / "samples.csv")
    assert list(samples[0]) == ["index", "x1", "x2", "x3"]
    for f in ("indices.png", "scatter.png"):
        assert (out / f).stat().st_size > 1000


def test_mc_of_the_car_through_the_command(tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(["sweep", "--analysis", "mc", "--samples", "24", "--method", "spectral", "--quiet", "--batch", "5",
                 "--factor", "payload.mass=lognormal:150:0.3", "--factor", "road.iso8608.road_class=choice:B,C,D",
                 "--factor", "road.iso8608.speed=10:35", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "P(g1 > 0) =" in text and "P(g11 > 0): not applied" in text
    s = json.loads((out / "summary.json").read_text())["robustness"]
    assert s["samples"] == 24 and s["failed"] == 0
    assert set(s["violation"]) == {f"g{i}" for i in range(1, 18)}
    classes = {r["road.iso8608.road_class"] for r in _rows(out / "samples.csv")}
    assert classes <= {"B", "C", "D"} and len(classes) > 1
    assert (out / "histograms.png").exists() and (out / "scatter.png").exists()
    assert "NaN" not in (out / "summary.json").read_text()  # standard JSON: a constraint not applied is null
    assert s["violation"]["g11"]["p"] is None and not s["violation"]["g11"]["applied"]


def test_morris_of_the_car_through_the_command(tmp_path, capsys):
    assert main(["sweep", "--analysis", "morris", "--samples", "4", "--method", "spectral", "--quiet", "--json",
                 "--factor", "design.kf=75000:100000", "--factor", "design.cf=875:3000", "--no-plots"]) == 0
    r = json.loads(capsys.readouterr().out)["indices"]["seat_wrms"]
    assert len(r["mu_star"]) == 2 and all(v > 0 for v in r["mu_star"])


@pytest.mark.parametrize(("argv", "words"), [
    (["--factor", "design.kff=1:2"], "unknown factor 'design.kff' (did you mean design.kf?)"),
    (["--factor", "design.kf=9:2"], "LO 9 >= HI 2"),
    (["--factor", "payload.y=0.2"], "cannot take a lateral CG offset"),
    (["--factor", "skyhook.c_sky=1000:2000"], "skyhook.c_sky is a parameter of the skyhook law"),
    (["--factor", "road.iso8608.speed=10:30"], "a key of the iso8608 road; the study's road is paper"),
    (["--factor", "lqr.r=0.5:2"], "lqr.r acts on the LQR of an active episode; the study's episode is passive"),
    (["--factor", "lqr.r=0.5:2", "--controller", "skyhook"], "under the skyhook law"),
    (["--factor", "design.kf=1:2", "--method", "spectral", "--road", "paper"], "needs an ISO 8608 road"),
    (["--factor", "design.kf=1:2", "--samples", "100"], "a power of 2"),
    (["--factor", "design.kf=1:2", "--resume"], "--resume needs --out DIR"),
    (["--model", "ishigami", "--factor", "design.kf=1:2"], "has its own factors"),
    ([], "at least one factor"),
])
def test_bad_input_is_one_line(capsys, argv, words):
    assert main(["sweep", "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1, err


def test_resume_refuses_another_study(tmp_path, capsys):
    out = tmp_path / "s"
    base = ["sweep", "--model", "ishigami", "--samples", "8", "--quiet", "--no-plots", "--out", str(out)]
    assert main(base) == 0
    assert main([*base, "--resume"]) == 0  # every item done: nothing runs again, the same result
    assert main([*base[:4], "16", *base[5:], "--resume"]) == 2
    assert "the checkpoint is of another study" in capsys.readouterr().err


@pytest.mark.timeout(120)
def test_a_killed_sweep_resumed_gives_the_uninterrupted_result(tmp_path, capsys):
    flags = ["--analysis", "mc", "--samples", "150", "--batch", "3", "--method", "spectral", "--seed", "4",
             "--factor", "payload.mass=0:300", "--factor", "payload.x=-0.5:1.0", "--no-plots", "--quiet"]
    ref = tmp_path / "ref"
    assert main(["sweep", *flags, "--out", str(ref)]) == 0
    out = tmp_path / "killed"
    ck = out / "checkpoint.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "susp_ros.cli", "sweep", *flags, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=dict(os.environ))
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            if ck.exists() and ck.read_text().count("\n") >= 6:  # header + 5 items
                break
            time.sleep(0.02)
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    done = ck.read_text().count("\n") - 1
    assert 5 <= done < 50 and not (out / "results.csv").exists()  # killed mid-sweep
    assert main(["sweep", *flags, "--out", str(out), "--resume"]) == 0
    assert (out / "results.csv").read_text() == (ref / "results.csv").read_text()
    assert (out / "samples.csv").read_text() == (ref / "samples.csv").read_text()
    got, want = (json.loads((d / "summary.json").read_text()) for d in (out, ref))
    assert got["robustness"] == want["robustness"]
    items = [json.loads(x)["item"] for x in ck.read_text().splitlines()[1:]]
    assert sorted(items) == list(range(50))  # each item once: none evaluated twice
