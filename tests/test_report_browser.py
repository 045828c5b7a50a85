"""The report in a real browser: headless Chromium loads every image and the animation, logs no
error, and every table row has as many cells as its header (issue 20).

The page is a report written here by :func:`susp_ros.report.write_report` from the core's
numbers, with real figures (PNG) and a real animation (GIF); the demo's ``results/report.html`` is
checked too where one exists.  A probe script is put in a copy of the page (same directory, so
relative paths resolve as in the original): it records every error event (a failed image or
script, an uncaught exception) and ``console.error`` / ``console.warn``, and on ``load`` writes
each image's ``naturalWidth`` into the DOM, which ``--dump-dom`` returns.  Chromium's own log of
console messages (``--enable-logging=stderr``) must be empty as well.

Where Chromium is not installed (Debian's ``chromium``; ``make setup`` installs it where apt is
usable) the test is skipped with that reason.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from test_report_html import table_shapes_ok

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed here (Debian package "
                                "'chromium'; make setup installs it where apt-get is usable)")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]

PROBE = """<script>
window.__probe = [];
window.addEventListener('error', e => window.__probe.push('error: ' + (e.message || (e.target && (e.target.src ||
  e.target.href)) || 'unknown')), true);
for (const level of ['error', 'warn']) {
  const orig = console[level];
  console[level] = (...a) => { window.__probe.push(level + ': ' + a.join(' ')); orig.apply(console, a); };
}
window.addEventListener('load', () => {
  const out = document.createElement('pre');
  out.id = 'susp-probe';
  out.textContent = JSON.stringify({
    images: [...document.images].map(i => [i.getAttribute('src'), i.naturalWidth, i.naturalHeight]),
    messages: window.__probe});
  document.body.appendChild(out);
});
</script>
"""


def _chromium(args: list[str], profile: Path, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True,
                          timeout=timeout, check=False)


def _load(page: Path, tmp: Path) -> tuple[dict[str, list], list[str]]:
    """(probe result, console lines Chromium logged) of ``page`` loaded in headless Chromium."""
    html = page.read_text()
    probe = page.with_name(f".probe_{page.name}")
    probe.write_text(html.replace("<head>", "<head>" + PROBE, 1))
    try:
        p = _chromium(["--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000", "--dump-dom",
                       probe.as_uri()], tmp / "profile")
    finally:
        probe.unlink()
    m = re.search(r'<pre id="susp-probe">(.*?)</pre>', p.stdout, re.S)
    assert m, f"the page did not finish loading: {p.stderr[-2000:]}"
    import html as htmllib
    result = json.loads(htmllib.unescape(m.group(1)))
    console = [ln for ln in p.stderr.splitlines() if ":CONSOLE" in ln]
    return result, console


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A report written by write_report with real figures and the animation (about 20 s: studies())."""
    import matplotlib

    matplotlib.use("Agg")
    from susp_ros import plots
    from susp_ros.animate import Track, write_animation
    from susp_ros.core.evaluate import EpisodeConfig, evaluate_one, time_histories
    from susp_ros.core.params import PAPER_DESIGNS
    from susp_ros.report import studies, write_report

    out = tmp_path_factory.mktemp("report")
    (out / "figures").mkdir()
    graph = {n: evaluate_one(d, EpisodeConfig(mode="active" if "active" in n else "passive"))
             for n, d in PAPER_DESIGNS.items()}
    runs = {"passive": time_histories(PAPER_DESIGNS["paper-ga-passive"], EpisodeConfig(mode="passive", duration=3.0))}
    figs = [plots.plot_overview(runs, out / "figures" / "overview.png", dpi=50)]
    t, sig = runs["passive"]
    x = np.zeros((t.size, 16))
    x[:, 0], x[:, 2], x[:, 4], x[:, 6] = sig["seat_disp"], sig["body_disp"], sig["roll"], sig["pitch"]
    for i in range(4):
        x[:, 8 + 2 * i] = sig[f"wheel_disp_{i + 1}"]
    q = np.stack([sig[f"road_{i + 1}"] for i in range(4)], axis=1)
    track = Track("paper GA passive", t, x, q, np.zeros((t.size, 4)), sig["seat_acc"])
    figs.append(write_animation([track], out / "figures" / "animation.gif", fps=4.0, dpi=40)[0])
    write_report(out, graph=graph, optima={}, study=studies(), figures=[Path("figures") / f.name for f in figs],
                 timings={"this test": 1.0})
    return out / "report.html"


def _check(page: Path, tmp: Path) -> None:
    result, console = _load(page, tmp)
    images = result["images"]
    assert images, "no image in the report"
    broken = [src for src, w, h in images if not (w > 0 and h > 0)]
    assert not broken, f"images that did not load: {broken}"
    assert any(src.endswith(".gif") for src, _, _ in images), "no animation in the report"
    assert result["messages"] == [], result["messages"]
    assert console == [], console
    table_shapes_ok(page.read_text())


def test_report_loads_in_chromium_with_every_image_and_no_error(report: Path, tmp_path: Path) -> None:
    _check(report, tmp_path)
    # and a screenshot of it, to look at (kept next to the report of this run)
    shot = report.with_name("screenshot.png")
    p = _chromium(["--hide-scrollbars", "--window-size=1100,2400", f"--screenshot={shot}", report.as_uri()],
                  tmp_path / "profile2")
    assert shot.is_file() and shot.stat().st_size > 10000, p.stderr[-2000:]


def test_a_broken_image_is_seen(report: Path, tmp_path: Path) -> None:
    """The probe is not blind: a report whose figure is missing fails it."""
    page = report.with_name("broken.html")
    page.write_text(report.read_text().replace("figures/overview.png", "figures/missing.png"))
    result, _ = _load(page, tmp_path)
    assert ["figures/missing.png", 0, 0] in result["images"]
    assert any("missing.png" in m for m in result["messages"])


def test_the_demos_report_in_chromium(tmp_path: Path) -> None:
    page = ROOT / "results" / "report.html"
    if not page.is_file():
        pytest.skip("no results/report.html here (make demo writes it)")
    _check(page, tmp_path)
