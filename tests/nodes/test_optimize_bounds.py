"""``susp optimize --bounds``: the optimizer node searches the given box, never outside (issue 10)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES
from susp_ros.optim import read_trial_log
from susp_ros.rosenv import ros_env


@pytest.mark.timeout(600)  # its susp optimize may take 300 s
def test_custom_bounds_reach_the_optimizer_node(tmp_path):
    log = tmp_path / "trials.jsonl"
    p = subprocess.run([sys.executable, "-m", "susp_ros.cli", "optimize", "--method", "ga", "--seed", "4",
                        "--budget", "40", "--pop-size", "20", "--duration", "1", "--bounds", "kf=80000:82000",
                        "--bounds", "cr=1000:1100", "--log", str(log), "--json"],
                       env=ros_env(), capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    best = json.loads(p.stdout)
    assert 80000 <= best["design"]["kf"] <= 82000 and 1000 <= best["design"]["cr"] <= 1100
    _, trials, _ = read_trial_log(log)
    assert len(trials) == 40
    box = {**DESIGN_BOUNDS, "kf": (80000.0, 82000.0), "cr": (1000.0, 1100.0)}
    for t in trials:
        for j, n in enumerate(DESIGN_NAMES):
            assert box[n][0] <= t.x[j] <= box[n][1], (n, t.x[j])
    assert best["out_of_bounds"] == []
