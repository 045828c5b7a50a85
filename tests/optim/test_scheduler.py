"""The optimizer's scheduler without ROS: fake workers that are slow, die, come back, join late, answer twice.

Time is a fake clock the scheduler waits on (no sleeps).  Oracles: every result is the analytic
sphere of tests/optim/conftest.py evaluated on the candidate directly, and a whole GA run through
the scheduler gives exactly the trials of the same run on the function itself.
"""
from __future__ import annotations

import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from conftest import Sphere

from susp_ros.errors import EvaluationError
from susp_ros.optim import run
from susp_ros.optim.scheduler import Scheduler, split, spread, wait_until


class FakeClock:
    """Time that passes only when the scheduler waits."""

    def __init__(self) -> None:
        self.t = 0.0
        self.waits = 0
        self.at: list[tuple[float, Any]] = []  # (time, action) to run once time has reached it

    def now(self) -> float:
        return self.t

    def wait(self, seconds: float) -> None:
        assert seconds >= 0.0
        self.waits += 1
        assert self.waits < 10**6, "the scheduler does not stop waiting"
        self.t += seconds
        for item in [a for a in self.at if a[0] <= self.t]:
            self.at.remove(item)
            item[1]()


class FakeWorker:
    """Evaluates ``fn`` on its chunk at ``speed`` designs per second after an acceptance delay.

    ``lose``: the first ``lose`` requests vanish (never accepted); ``dead``: (from, until) times
    at which it is off the network and answers nothing it had not finished; ``refuse``: every
    request is refused; ``short``: answers one result too few; ``silent``: accepts and never answers.
    """

    def __init__(self, name: str, clock: FakeClock, fn: Any, *, speed: float = 100.0, accept_delay: float = 0.01,
                 lose: int = 0, dead: tuple[float, float] | None = None, refuse: bool = False,
                 short: bool = False, silent: bool = False) -> None:
        self.name, self.clock, self.fn, self.speed, self.accept_delay = name, clock, fn, speed, accept_delay
        self.lose, self.dead, self.refuse, self.short, self.silent = lose, dead, refuse, short, silent
        self.sent: list[np.ndarray] = []  # the chunks it was given, in order
        self.answered = 0

    def gone(self, t: float) -> bool:
        return self.dead is not None and self.dead[0] <= t < self.dead[1]

    def alive(self) -> bool:
        return not self.gone(self.clock.t)

    def submit(self, X: np.ndarray) -> FakeTicket:
        self.sent.append(np.array(X))
        lost = self.lose > 0 or self.gone(self.clock.t)
        self.lose -= 1
        return FakeTicket(self, np.array(X), self.clock.t, lost)


class FakeTicket:
    def __init__(self, w: FakeWorker, X: np.ndarray, t: float, lost: bool) -> None:
        self.w, self.X, self.t, self.lost = w, X, t, lost
        self.done_at = t + w.accept_delay + len(X) / w.speed
        self._res: list[dict[str, Any]] | None = None

    def _dead_between(self, a: float, b: float) -> bool:
        d = self.w.dead
        return d is not None and d[0] <= b and d[1] > a

    def accepted(self) -> bool | None:
        now = self.w.clock.t
        if self.lost or now < self.t + self.w.accept_delay or self._dead_between(self.t, self.t + self.w.accept_delay):
            return None
        return not self.w.refuse

    def results(self) -> list[dict[str, Any]] | None:
        if self._res is not None:
            return self._res
        if self.accepted() is not True or self.w.silent or self.w.clock.t < self.done_at \
                or self._dead_between(self.t, self.done_at):
            return None
        res = [dict(r, by=self.w.name) for r in self.w.fn(self.X)]
        self._res = res[:-1] if self.w.short else res
        self.w.answered += 1
        return self._res


def sched(workers, clock, **kw) -> tuple[Scheduler, list[str]]:
    logs: list[str] = []
    kw.setdefault("timeout", 60.0)
    s = Scheduler(workers, clock=clock, log=lambda level, msg: logs.append(f"{level}: {msg}"), **kw)
    return s, logs


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def pop(space) -> np.ndarray:
    return space.lower + np.random.default_rng(3).random((20, space.n_var)) * space.span


def _check(out, pop, sphere) -> None:
    """Every result is the sphere's of its own candidate, in order."""
    want = sphere(pop)
    assert len(out) == len(pop)
    for r, w in zip(out, want, strict=True):
        assert r["objective"] == w["objective"] and r["design"] == w["design"]


# ------------------------------------------------------------------ splitting
def test_split_covers_every_index_in_order_in_proportion():
    rng = np.random.default_rng(0)
    for _ in range(200):
        n, k = int(rng.integers(0, 60)), int(rng.integers(1, 6))
        speeds = [float(v) if rng.random() > 0.3 else 0.0 for v in rng.random(k) * 10]
        chunks = split(n, speeds)
        if n == 0:
            assert chunks == []
            continue
        assert np.concatenate(chunks).tolist() == list(range(n))
        known = [v for v in speeds if v > 0]
        w = np.array([v if v > 0 else (np.mean(known) if known else 1.0) for v in speeds])
        assert all(abs(len(c) - n * wi / w.sum()) < 1.0 for c, wi in zip(chunks, w, strict=True))


# ------------------------------------------------------------------ one batch
def test_a_batch_is_split_by_measured_speed_and_the_results_are_in_order(clock, pop, sphere):
    fast, slow = FakeWorker("fast", clock, sphere, speed=30.0), FakeWorker("slow", clock, sphere, speed=10.0)
    s, _ = sched([fast, slow], clock, poll=0.01)
    _check(s.evaluate(pop), pop, sphere)
    assert [len(c) for c in fast.sent + slow.sent] == [10, 10]  # nothing measured yet: equal shares
    assert s.speed["fast"] == pytest.approx(30.0, rel=0.1) and s.speed["slow"] == pytest.approx(10.0, rel=0.1)
    _check(s.evaluate(pop), pop, sphere)
    assert len(fast.sent[1]) == 15 and len(slow.sent[1]) == 5
    np.testing.assert_array_equal(np.vstack([fast.sent[1], slow.sent[1]]), pop)  # contiguous chunks, in order


def test_a_worker_that_joins_late_is_used_from_the_next_batch(clock, pop, sphere):
    a = FakeWorker("a", clock, sphere)
    late = FakeWorker("late", clock, sphere)
    joined: list[FakeWorker] = []
    s, logs = sched([a], clock, discover=lambda known: [w for w in joined if w.name not in known])
    _check(s.evaluate(pop), pop, sphere)
    joined.append(late)
    _check(s.evaluate(pop), pop, sphere)
    assert len(late.sent) == 1 and 0 < len(late.sent[0]) < len(pop)
    assert "info: evaluator(s) joined: late" in logs
    assert s.discover() == []  # known workers are not added twice


def test_a_worker_that_dies_mid_chunk_is_given_up_after_its_grace_and_its_chunk_retried(clock, pop, sphere):
    a = FakeWorker("a", clock, sphere, speed=5.0, dead=(1.0, 1e9))  # 10 designs take 2 s: dies half way
    b = FakeWorker("b", clock, sphere, speed=100.0)
    s, logs = sched([a, b], clock, gone_grace=2.0)
    out = s.evaluate(pop)
    _check(out, pop, sphere)
    assert all(r["by"] == "b" for r in out)
    assert 3.0 <= clock.t < 4.0  # gone at 1 s, + 2 s grace, + the retry: not the 60 s timeout
    assert s.dead == {"a"} and any("evaluator 'a' did not answer batch 1 (gone for 2 s)" in m for m in logs)
    s.evaluate(pop)
    assert len(a.sent) == 1  # a dead worker gets nothing more while another is left


def test_a_silent_worker_costs_the_timeout_and_its_late_answer_is_ignored(clock, pop, sphere):
    a = FakeWorker("a", clock, sphere, speed=0.1)  # would answer after 100 s
    b = FakeWorker("b", clock, sphere)
    s, logs = sched([a, b], clock, timeout=10.0)
    out = s.evaluate(pop)
    assert 10.0 <= clock.t < 11.0
    _check(out, pop, sphere)
    assert [r["by"] for r in out] == ["b"] * 20
    assert any("no answer within 10 s" in m for m in logs)
    clock.wait(200.0)  # a's answer is there now; it is never read into a batch
    out2 = s.evaluate(pop)
    assert a.answered == 0 and [r["by"] for r in out2] == ["b"] * 20


def test_a_lost_request_is_sent_again(clock, pop, sphere):
    a = FakeWorker("a", clock, sphere, lose=1)
    s, logs = sched([a], clock, accept_timeout=3.0)
    _check(s.evaluate(pop), pop, sphere)
    assert len(a.sent) == 2 and 3.0 <= clock.t < 3.5
    assert not s.dead and not logs


def test_a_request_never_accepted_fails_after_the_resends(clock, pop, sphere):
    a = FakeWorker("a", clock, sphere, lose=100)
    b = FakeWorker("b", clock, sphere)
    s, logs = sched([a, b], clock, accept_timeout=3.0, resends=2)
    _check(s.evaluate(pop), pop, sphere)
    assert len(a.sent) == 3 and s.dead == {"a"}
    assert any("not accepted within 3 s, 3 times" in m for m in logs)


def test_a_worker_that_answers_twice_is_read_once(clock, pop, sphere):
    """Accepted only after 4 s: the request is sent again at 3 s, and both copies are answered."""
    a = FakeWorker("a", clock, sphere, accept_delay=4.0)
    s, _ = sched([a], clock, accept_timeout=3.0)
    out = s.evaluate(pop)
    _check(out, pop, sphere)
    assert len(a.sent) == 2 and len(out) == 20
    clock.wait(10.0)
    _check(s.evaluate(pop), pop, sphere)


@pytest.mark.parametrize("fault", ["refuse", "short"])
def test_a_refused_or_short_answer_is_retried_elsewhere_at_once(clock, pop, sphere, fault):
    a = FakeWorker("a", clock, sphere, **{fault: True})
    b = FakeWorker("b", clock, sphere)
    s, logs = sched([a, b], clock)
    out = s.evaluate(pop)
    _check(out, pop, sphere)
    assert [r["by"] for r in out] == ["b"] * 20
    assert clock.t < 1.0 and s.dead == {"a"}
    assert any(("refused" if fault == "refuse" else "9 results for 10 designs") in m for m in logs)


def test_when_every_worker_is_dead_the_batch_fails_in_bounded_time_and_one_that_comes_back_is_used(clock, pop,
                                                                                                 sphere):
    a = FakeWorker("a", clock, sphere, dead=(0.5, 30.0), speed=1.0)
    b = FakeWorker("b", clock, sphere, dead=(0.5, 1e9), speed=1.0)
    s, _ = sched([a, b], clock, timeout=60.0, gone_grace=2.0)
    with pytest.raises(EvaluationError, match="no evaluator node answers"):
        s.evaluate(pop)
    assert clock.t < 5.0
    clock.wait(30.0)  # a is back; b is not
    out = s.evaluate(pop)  # every worker is dead: all are tried again, the live ones first
    _check(out, pop, sphere)
    assert [r["by"] for r in out] == ["a"] * 20


def test_no_worker_at_all_is_an_error_and_an_empty_batch_needs_none(clock, pop):
    s, _ = sched([], clock)
    assert s.evaluate(pop[:0]) == []
    with pytest.raises(EvaluationError, match="no evaluator"):
        s.evaluate(pop)


# ------------------------------------------------------------------ a whole run
def test_a_ga_run_over_dying_and_late_workers_gives_the_trials_of_the_direct_run(clock, space, tmp_path):
    """Seeded GA: the same trials through the scheduler (a worker joins at 1 s, one dies at 2 s)
    as with the function itself."""
    from susp_ros.optim import TrialLog, read_trial_log

    direct = run("ga", Sphere(space), space, seed=11, budget=200, pop_size=20, log=TrialLog(tmp_path / "d.jsonl"))
    a = FakeWorker("a", clock, Sphere(space), speed=20.0, dead=(2.0, 1e9))
    b = FakeWorker("b", clock, Sphere(space), speed=7.0)
    late = FakeWorker("late", clock, Sphere(space), speed=50.0)
    joined: list[FakeWorker] = []
    clock.at.append((1.0, lambda: joined.append(late)))
    s, logs = sched([a, b], clock, discover=lambda known: [w for w in joined if w.name not in known])
    via = run("ga", s.evaluate, space, seed=11, budget=200, pop_size=20, log=TrialLog(tmp_path / "s.jsonl"))
    assert via.best_objective == direct.best_objective
    np.testing.assert_array_equal(via.best_x, direct.best_x)
    _, td, _ = read_trial_log(tmp_path / "d.jsonl")
    _, ts, _ = read_trial_log(tmp_path / "s.jsonl")
    assert len(td) == len(ts) == 200
    for x, y in zip(td, ts, strict=True):
        assert list(x.x) == list(y.x) and x.result["objective"] == y.result["objective"]
    assert s.dead == {"a"} and len(late.sent) >= 2 and a.sent and b.sent
    assert "info: evaluator(s) joined: late" in logs and clock.t > 2.0


# ------------------------------------------------------------------ waiting
def test_wait_for_workers_is_bounded_and_sees_late_joiners(clock, sphere):
    later = FakeWorker("b", clock, sphere)
    joined: list[FakeWorker] = []
    clock.at.append((5.0, lambda: joined.append(later)))
    s, _ = sched([FakeWorker("a", clock, sphere)], clock,
                 discover=lambda known: [w for w in joined if w.name not in known])
    assert s.wait_for(2, 60.0) == ["a", "b"]
    assert 5.0 <= clock.t < 5.5
    t0 = clock.t
    with pytest.raises(EvaluationError, match=r"only 2 of 3 evaluator\(s\) matching 'x\*' found within 3 s: a, b"):
        s.wait_for(3, 3.0, "matching 'x*'")
    assert 3.0 < clock.t - t0 < 3.5


def test_wait_until_returns_what_is_still_missing(clock):
    there = {"x": 2.0, "y": 1e9}
    missing = lambda: [k for k, t in there.items() if clock.t < t]  # noqa: E731
    assert wait_until(missing, 10.0, clock) == ["y"] and 10.0 < clock.t < 10.2
    clock.t = 0.0
    there["y"] = 4.0
    assert wait_until(missing, 10.0, clock) == [] and 4.0 <= clock.t < 4.1


# ------------------------------------------------------------------ spreading over lanes
def test_spread_runs_every_item_once_in_parallel_lanes_and_keeps_the_order():
    import threading

    seen: list[tuple[str, int]] = []
    lock = threading.Lock()

    def one(lane: str, i: int) -> int:
        with lock:
            seen.append((lane, i))
        return i * i

    assert spread(9, ["g0", "g1", "g2"], one) == [i * i for i in range(9)]
    assert sorted(i for _, i in seen) == list(range(9))
    assert spread(0, ["g0"], one) == []


def test_spread_raises_the_first_error_and_stops_taking_items():
    calls: list[int] = []

    def one(lane: str, i: int) -> int:
        calls.append(i)
        if i == 2:
            raise EvaluationError("episode 2 failed")
        return i

    with pytest.raises(EvaluationError, match="episode 2 failed"):
        spread(50, ["only"], one)
    assert calls == [0, 1, 2]


def test_the_scheduler_imports_no_ros():
    code = ("import sys, susp_ros.optim.scheduler, susp_ros.optim; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces', 'susp_interfaces')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
