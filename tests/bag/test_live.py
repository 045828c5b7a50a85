"""``susp bag metrics`` on a live episode (``susp sim``) equals that episode's result.

The recorder is started first; ``susp sim`` then starts the episode graph
(road_profile, plant, controller, iso_metrics), runs one 1 s episode and
prints its result.  When the bag holds every ``/vehicle_state`` sample, the
metrics recomputed from it must equal the live result to 1e-9 relative.

The graph's publishers wait until they have matched every subscriber they
have discovered before an episode starts (a reliable, volatile writer never
resends what it published before a reader matched), so the bag is complete.
"""
from __future__ import annotations

import json
import math
import signal
from pathlib import Path
from typing import Any

from bagtest_util import recorder, susp

from susp_ros.bag import BagReader
from susp_ros.bag.analysis import bag_metrics
from susp_ros.bag.process import wait_for_bag
from susp_ros.core.evaluate import EPISODE_KEYS

EPISODE = 31


def _compare(live: Any, bag: Any, path: str = "") -> list[str]:
    bad: list[str] = []
    if isinstance(live, dict):
        for k, v in live.items():
            # the contact and validity keys (issue 19) come from iso_metrics' watch of the episode, which knows the
            # car's elements; the metrics recomputed from recorded states have none (as metrics_from_states)
            if k in ("episode_id", "wall_time_s", "design_name", *EPISODE_KEYS):
                continue
            if k not in bag:
                bad.append(f"{path}.{k} missing")
            else:
                bad += _compare(v, bag[k], f"{path}.{k}")
    elif isinstance(live, list):
        for i, (a, b) in enumerate(zip(live, bag, strict=True)):
            bad += _compare(a, b, f"{path}[{i}]")
    elif isinstance(live, float) and isinstance(bag, int | float):
        if not (math.isnan(live) and math.isnan(bag)) and not math.isclose(live, bag, rel_tol=1e-9, abs_tol=1e-300):
            bad.append(f"{path}: live {live!r} bag {bag!r}")
    elif live != bag:
        bad.append(f"{path}: live {live!r} bag {bag!r}")
    return bad


def test_bag_metrics_equal_live_episode_result(tmp_path: Path, env: dict[str, str]) -> None:
    rec = recorder(env, tmp_path / "bags", tmp_path / "recorder.log", close_delay=0.5)
    try:
        p = susp(env, "sim", "--duration", "1", "--json", "--episode-id", str(EPISODE), "--log-dir",
                 str(tmp_path / "logs"), timeout=120)
        assert p.returncode == 0, p.stderr[-2000:]
        live = json.loads(p.stdout)
        bag = wait_for_bag(tmp_path / "bags" / f"episode_{EPISODE}.mcap", timeout=15)
    finally:
        assert rec.stop(sig=signal.SIGINT) == 0, (tmp_path / "recorder.log").read_text()
    with BagReader(bag) as r:
        counts = {t: i.message_count for t, i in r.topics.items()}
        trials = r.trials()
    assert trials and trials[-1]["episode_id"] == EPISODE
    assert counts.get("/vehicle_state") == counts.get("/road_input") == 1001, counts
    assert counts.get("/actuator_command", 0) == 0, counts  # passive: the controller commands nothing
    got = bag_metrics(bag)  # raises BagError if the recording missed samples: publishers wait to match
    assert _compare(live, got) == [], counts
