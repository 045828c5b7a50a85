"""``susp bag metrics`` on a synthetic episode recorded over DDS equals the core's metrics.

The publisher helper simulates a passive 3 s episode of the paper's GA
design with ``time_histories`` and publishes its VehicleState messages and
an EpisodeResult; the recorder records them.  The metrics recomputed from
the bag must equal ``metrics_from_states`` on the simulated arrays to
1e-9 relative (the bag carries the float64 values bit for bit), and the
batch evaluator ``evaluate_one`` on the same episode to 1e-9 as well.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bagtest_util import child_env, recorder, run_helper, susp

from susp_ros.bag.analysis import bag_metrics, load_states
from susp_ros.bag.process import wait_for_bag
from susp_ros.bag.reader import BagReader
from susp_ros.core.evaluate import EPISODE_KEYS, EpisodeConfig, evaluate_one, metrics_from_states, time_histories
from susp_ros.core.params import load_design

DURATION = 3.0
FS = 1000.0
EPISODE = 11


@pytest.fixture(scope="module")
def episode_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    env = child_env()
    d = tmp_path_factory.mktemp("metrics")
    rec = recorder(env, d / "bags", d / "recorder.log", topics=["/vehicle_state", "/episode_result"],
                   close_delay=0.2)
    try:
        run_helper(env, "episode", str(d / "episode.json"), "--duration", str(DURATION), "--fs", str(FS),
                   "--design", "paper-ga-passive", "--episode-id", str(EPISODE), timeout=90)
        return wait_for_bag(d / "bags" / f"episode_{EPISODE}.mcap", timeout=30)
    finally:
        assert rec.stop() == 0, (d / "recorder.log").read_text()


def _close(a: Any, b: Any, rel: float = 1e-9, path: str = "") -> None:
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _close(a[k], b[k], rel, f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, rel, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            assert math.isnan(a) and math.isnan(b), path
        else:
            assert a == pytest.approx(b, rel=rel, abs=1e-300), path
    else:
        assert a == b, path


def _reference() -> tuple[dict[str, Any], dict[str, Any]]:
    design, _ = load_design("paper-ga-passive")
    cfg = EpisodeConfig(mode="passive", fs=FS, duration=DURATION)
    _, y = time_histories(design, cfg)
    q = np.stack([y[f"road_{i}"] for i in range(1, 5)], axis=1)
    f = np.stack([y[f"force_{i}"] for i in range(1, 5)], axis=1)
    return metrics_from_states(design, cfg, y["x"], q, f), evaluate_one(design, cfg)


def test_states_come_back_bit_for_bit(episode_bag: Path) -> None:
    design, _ = load_design("paper-ga-passive")
    t, y = time_histories(design, EpisodeConfig(mode="passive", fs=FS, duration=DURATION))
    with BagReader(episode_bag) as r:
        st = load_states(r)
    assert st.episode_id == EPISODE and st.fs == FS
    assert np.array_equal(st.x, y["x"])  # float64 through CDR, bit for bit
    assert np.allclose(st.t, t, rtol=0, atol=1e-9)  # stamps are rounded to the nanosecond
    assert np.array_equal(st.q[:, 2], y["road_3"])


def test_bag_metrics_equal_core(episode_bag: Path) -> None:
    from_states, batch = _reference()
    got = bag_metrics(episode_bag)
    assert got.pop("design_name") == episode_bag.name
    _close(got, from_states)
    for k in ("error", "design_name"):  # contact and validity compared too (issue 19: one rule, in the core)
        batch.pop(k, None)
    assert set(EPISODE_KEYS) <= set(got)
    _close({k: got[k] for k in batch if k != "error"}, {k: batch[k] for k in batch if k != "error"})


def test_susp_bag_metrics_json_and_table(episode_bag: Path) -> None:
    env = child_env()
    p = susp(env, "bag", "metrics", str(episode_bag), "--json")
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)
    from_states, _ = _reference()
    got.pop("design_name")
    _close(got, from_states)
    from susp_ros.cli import main

    assert main(["bag", "metrics", str(episode_bag)]) == 0
    assert main(["bag", "info", str(episode_bag)]) == 0


def test_susp_bag_plot(episode_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("susp_ros.plots")
    from susp_ros.cli import main

    assert main(["bag", "plot", str(episode_bag), "--out", str(tmp_path / "figs")]) == 0
    written = [Path(x) for x in capsys.readouterr().out.split()]
    assert written and all(p.exists() and p.stat().st_size > 0 for p in written)
