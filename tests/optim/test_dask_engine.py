"""The Dask engine (``--dask local[:N]``, ``--dask tcp://HOST:PORT``) against the in-process engine.

Oracles: :class:`~susp_ros.optim.engine.LocalEngine` and the core's evaluator called directly on the
whole population (bit for bit: ``repr`` of every result equal); Dask's own commands start the
scheduler and workers of the ``tcp://`` tests.  Everything listens on 127.0.0.1.
"""
from __future__ import annotations

import os
import signal
import socket
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from dask_procs import start_scheduler, start_worker, stop

from susp_ros.core.evaluate import EpisodeConfig
from susp_ros.errors import ConfigError, EvaluationError
from susp_ros.optim import SearchSpace, batch_evaluate_fn
from susp_ros.optim.dask_engine import dask_engine, parse_spec
from susp_ros.optim.engine import LocalEngine, engine_from_spec, map_ordered
from susp_ros.optim.work_items import EngineEvaluateFn, evaluate_designs, evaluate_on_engine, split_rows

pytestmark = pytest.mark.timeout(120)

CFG = EpisodeConfig(duration=1.0)


def _designs(n: int, seed: int = 0) -> np.ndarray:
    return SearchSpace.default().from_unit(np.random.default_rng(seed).random((n, 6)))


def _same(a: list, b: list) -> None:
    assert len(a) == len(b)
    for r, s in zip(a, b, strict=True):
        assert repr(r) == repr(s)


@pytest.fixture(scope="module")
def engine():
    e = dask_engine("local:2")
    try:
        yield e
    finally:
        e.close()


def test_spec_forms():
    assert parse_spec("local:3") == ("local", 3)
    assert parse_spec("local")[1] >= 1
    assert parse_spec("tcp://10.0.0.2:8786") == ("tcp", "tcp://10.0.0.2:8786")
    for bad in ("locale", "local:0", "tcp://h", "tcp://h:99999", "http://h:8786", ""):
        with pytest.raises(ConfigError, match="expected 'local', 'local:N'|at least 1 worker"):
            parse_spec(bad)
    assert isinstance(engine_from_spec(None), LocalEngine) and isinstance(engine_from_spec(""), LocalEngine)


def test_split_rows_covers_every_row_once():
    for n, w in ((1, 4), (7, 2), (40, 2), (40, 3), (5, 100)):
        s = split_rows(n, w)
        assert np.concatenate([np.arange(n)[x] for x in s]).tolist() == list(range(n))
        assert len(s) == min(n, 2 * w)


def test_results_are_the_in_process_ones_bit_for_bit(engine):
    """Items with repeats (two equal items are two results), the episode shared: LocalEngine's numbers."""
    assert engine.workers == 2 and engine.name == "dask local (2 workers)"
    x = _designs(9)
    items = [(x[s], None, None, 128) for s in (slice(0, 4), slice(4, 5), slice(0, 4), slice(5, 9))]
    seen = [i for i, _ in engine.map_unordered(evaluate_designs, items, CFG)]
    assert sorted(seen) == [0, 1, 2, 3]  # every index once
    _same(sum(map_ordered(engine, evaluate_designs, items, CFG), []),
          sum(map_ordered(LocalEngine(), evaluate_designs, items, CFG), []))
    # the population split over the workers equals the whole population evaluated at once
    from susp_ros.core.evaluate import evaluate
    _same(evaluate_on_engine(engine, x, CFG), [dict(r) for r in evaluate(x, CFG).to_dicts()])


def test_the_episode_crosses_once(engine):
    x = _designs(4, seed=1)
    evaluate_on_engine(engine, x, CFG)
    fut = engine._shared[1]
    # scattered with broadcast=True; Dask's memory manager may drop a copy later (peers share it then)
    assert len(engine.client.who_has([fut])[fut.key]) >= 1
    key = fut.key
    evaluate_on_engine(engine, x, CFG)
    assert engine._shared[1].key == key  # the same object: not scattered again


def test_an_optimiser_population_split_over_dask_is_the_same(engine):
    ev = batch_evaluate_fn("passive", CFG)
    x = _designs(6, seed=2)
    for per_worker in (1, 3):
        _same(EngineEvaluateFn(ev, engine, per_worker)(x), ev(x))


def _slow(item: int, shared: float) -> int:
    time.sleep(shared)
    return item * item


def test_a_lost_worker_is_survived_each_index_once(engine):
    """One of the two workers killed mid-map: Dask reschedules its items; nothing lost, nothing twice."""
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this file
    try:
        pids = engine.client.run(os.getpid)
        victim = sorted(pids.values())[0]
        got: list[tuple[int, int]] = []
        for i, r in engine.map_unordered(_slow, list(range(12)), 0.25):
            got.append((i, r))
            if len(got) == 2:
                os.kill(victim, signal.SIGKILL)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert sorted(got) == [(i, i * i) for i in range(12)]


def test_no_scheduler_is_a_clear_bounded_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # nobody listens there once closed
    t0 = time.monotonic()
    with pytest.raises(EvaluationError, match=rf"no Dask scheduler answered at tcp://127.0.0.1:{port} within 1 s"):
        dask_engine(f"tcp://127.0.0.1:{port}", connect_timeout=1.0)
    assert time.monotonic() - t0 < 30


def test_a_worker_that_cannot_import_susp_ros_is_named(tmp_path: Path):
    fake = tmp_path / "fake" / "susp_ros"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('this susp_ros is broken')\n")
    env = dict(os.environ, PYTHONPATH=str(fake.parent))
    sched, address = start_scheduler(tmp_path, env)
    worker = start_worker(address, tmp_path, env)
    try:
        with pytest.raises(EvaluationError, match=r"a Dask worker of tcp://127.0.0.1:\d+ cannot import susp_ros "
                                                  r"\(this susp_ros is broken\); install the same susp_ros"):
            dask_engine(address, worker_timeout=60.0)
    finally:
        stop(worker)
        stop(sched)
