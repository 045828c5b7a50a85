"""Domain ids of parallel runs: ``SUSP_ROS_DOMAIN_IDS`` confines :func:`~susp_ros.rosenv.pick_domain_id`,
so that the suite's workers (tests/conftest.py) never take each other's ids."""
from __future__ import annotations

import pytest

from susp_ros import rosenv

pytestmark = pytest.mark.core


def test_picks_stay_in_the_range_and_use_every_id_before_repeating(monkeypatch):
    monkeypatch.setattr(rosenv, "_PICKED", [])
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    for lo, hi in ((50, 94), (5, 41), (5, 78)):  # 37 and 74 ids too: the stride must not skip any
        monkeypatch.setattr(rosenv, "_PICKED", [])
        monkeypatch.setenv("SUSP_ROS_DOMAIN_IDS", f"{lo}-{hi}")
        got = [rosenv.pick_domain_id() for _ in range(hi - lo + 1)]
        assert sorted(got) == list(range(lo, hi + 1))


def test_the_environments_own_id_is_avoided(monkeypatch):
    monkeypatch.setattr(rosenv, "_PICKED", [])
    monkeypatch.setenv("SUSP_ROS_DOMAIN_IDS", "10-11")
    monkeypatch.setenv("ROS_DOMAIN_ID", "10")
    assert rosenv.pick_domain_id() == 11  # the only id left: 10 is the environment's


def test_default_range_unchanged(monkeypatch):
    monkeypatch.delenv("SUSP_ROS_DOMAIN_IDS", raising=False)
    assert rosenv.domain_id_range() == range(5, 95)


@pytest.mark.parametrize("bad", ["5", "9-3", "a-b", "0-300"])
def test_a_malformed_range_is_one_line(monkeypatch, bad):
    monkeypatch.setenv("SUSP_ROS_DOMAIN_IDS", bad)
    with pytest.raises(ValueError, match="SUSP_ROS_DOMAIN_IDS = .* must be LO-HI"):
        rosenv.domain_id_range()


def test_the_suites_workers_have_disjoint_shares():
    import os
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    r = rosenv.domain_id_range()
    if not worker:  # one process: the whole default range, the run's id inside it
        assert int(os.environ["ROS_DOMAIN_ID"]) in r
        return
    n = int(os.environ["PYTEST_XDIST_WORKER_COUNT"])
    k = int(worker[2:])
    assert len(r) == 90 // n and r[0] == 5 + k * (90 // n)
    assert int(os.environ["ROS_DOMAIN_ID"]) in r
