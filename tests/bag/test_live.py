"""``susp bag metrics`` on a live episode (``susp sim``) equals that episode's result.

The recorder is started first; ``susp sim`` then starts the episode graph
(road_profile, plant, controller, iso_metrics), runs one 1 s episode and
prints its result.  When the bag holds every ``/vehicle_state`` sample, the
metrics recomputed from it must equal the live result to 1e-9 relative, the
per-wheel contact and the validity lines included: of the linear car, and of
the nonlinear car with every element on, whose elements ``susp bag metrics``
reads from the bag (the episode result's ``car``), not from any flag or file.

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

EPISODE = 31
ROOT = Path(__file__).resolve().parents[2]
#: every element on, an active LQR through the actuator's lag and rate limit, on a bump that lifts the wheels off
NONLINEAR = ("--mode", "active", "--road", "bump", "--road-param", "height=0.12", "--road-param", "length=0.5",
             "--road-param", "start_time=0.1", "--car-option", "tyre_liftoff=true",
             "--car-option", "bump_stop_clearance_front=0.02", "--car-option", "bump_stop_k_front=50000",
             "--car-option", "bump_stop_k3_front=1e8", "--car-option", "rebound_stop_clearance_rear=0.03",
             "--car-option", "rebound_stop_k_rear=50000",
             "--car-option", f"damper_curve_front={ROOT / 'config' / 'damper_asymmetric.csv'}",
             "--car-option", f"damper_curve_rear={ROOT / 'config' / 'damper_asymmetric.csv'}",
             "--car-option", "actuator_bandwidth_hz=15", "--car-option", "actuator_rate_limit=200000")


def _compare(live: Any, bag: Any, path: str = "") -> list[str]:
    bad: list[str] = []
    if isinstance(live, dict):
        for k, v in live.items():
            if k in ("episode_id", "wall_time_s", "design_name", "controller"):  # a bag records forces, not the law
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


def _live_and_bag(tmp_path: Path, env: dict[str, str], *args: str) -> tuple[dict[str, Any], Path, dict[str, int]]:
    """The live result of ``susp sim`` with ``args``, its bag and the bag's message count per topic."""
    rec = recorder(env, tmp_path / "bags", tmp_path / "recorder.log", close_delay=0.5)
    try:
        p = susp(env, "sim", "--duration", "1", "--json", "--episode-id", str(EPISODE), "--log-dir",
                 str(tmp_path / "logs"), *args, timeout=120)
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
    return live, bag, counts


def test_bag_metrics_equal_live_episode_result(tmp_path: Path, env: dict[str, str]) -> None:
    live, bag, counts = _live_and_bag(tmp_path, env)
    assert counts.get("/actuator_command", 0) == 0, counts  # passive: the controller commands nothing
    got = bag_metrics(bag)  # raises BagError if the recording missed samples: publishers wait to match
    assert _compare(live, got) == [], counts


def test_bag_metrics_of_the_nonlinear_car_equal_live_episode_result(tmp_path: Path, env: dict[str, str]) -> None:
    """Every element on: the bag's metrics are the corrected outputs', its contact the states' (one rule, in the
    core), and they are not what the linear car's reading of the same states gives."""
    from susp_ros.core.nonlinear import CarOptions

    live, bag, counts = _live_and_bag(tmp_path, env, *NONLINEAR)
    assert counts.get("/actuator_command") == 1001, counts  # active: a command answers every state
    assert sum(live["liftoffs"]) > 0 and max(live["travel_beyond_stops"]) > 0, "the road is too gentle"
    got = bag_metrics(bag)
    assert _compare(live, got) == [], counts
    with BagReader(bag) as r:
        trial = r.trials()[-1]
    assert trial["car"]["tyre_liftoff"] is True and len(trial["car"]["damper_curve_front"]["x"]) > 2
    # the oracle can fail: the same states read as the linear car's do not give the episode's numbers
    from susp_ros.bag.analysis import load_states
    from susp_ros.core.evaluate import EpisodeConfig, metrics_from_states
    from susp_ros.core.params import Design

    with BagReader(bag) as r:
        st = load_states(r)
    lin = metrics_from_states(Design(**live["design"]), EpisodeConfig(mode="active", duration=1.0,
                                                                      options=CarOptions()), st.x, st.q, st.f)
    assert abs(lin["body_acc_max"] - live["body_acc_max"]) > 1e-6 * live["body_acc_max"]
