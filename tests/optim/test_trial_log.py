"""Trial log: written and flushed per batch, resumed without losing a trial, bad logs refused untouched."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import Sphere

from susp_ros.optim import TRIAL_LOG_FORMAT, SearchSpace, TrialLog, TrialLogError, read_trial_log, run

RUN = dict(seed=3, budget=300)


def _run(method: str, fn, space: SearchSpace, log: TrialLog | None = None, **kw):
    args = dict(RUN, pop_size=None if method == "sa-scipy" else 20)
    args.update(kw)
    return run(method, fn, space, args.pop("seed"), args.pop("budget"), log=log, **args)


def test_log_holds_header_and_every_trial(space: SearchSpace, tmp_path: Path) -> None:
    p = tmp_path / "t.jsonl"
    seen_lines = []

    def progress(info) -> None:   # the log is flushed when a batch completes
        seen_lines.append(len(p.read_bytes().splitlines()) - 1)

    r = _run("ga", Sphere(space), space, TrialLog(p, meta={"mode": "passive"}), progress=progress)
    lines = p.read_text().splitlines()
    h = json.loads(lines[0])
    assert h["format"] == TRIAL_LOG_FORMAT and h["version"] == 1
    assert (h["method"], h["seed"], h["budget"], h["pop_size"]) == ("ga", 3, 300, 20)
    assert h["space"] == space.to_dict() and h["meta"] == {"mode": "passive"}
    assert len(lines) == 1 + r.n_evals
    assert seen_lines == list(r.history_evals)
    header, trials, truncated = read_trial_log(p)
    assert not truncated and [t.index for t in trials] == list(range(r.n_evals))
    X = np.array([t.x for t in trials])
    assert X.tobytes() == r.X.tobytes()          # floats round-trip exactly
    best = trials[int(np.argmin([t.result["objective"] for t in trials]))]
    assert best.result == r.best and "g" in best.result


def test_new_log_refuses_existing_file(space: SearchSpace, tmp_path: Path) -> None:
    p = tmp_path / "t.jsonl"
    p.write_text("precious\n")
    with pytest.raises(TrialLogError, match="already exists"):
        _run("ga", Sphere(space), space, TrialLog(p))
    assert p.read_text() == "precious\n"
    _run("ga", Sphere(space), space, TrialLog(p, overwrite=True))
    assert json.loads(p.read_text().splitlines()[0])["format"] == TRIAL_LOG_FORMAT


@pytest.mark.parametrize("method", ["ga", "sa", "nsga2", "sa-scipy"])
def test_resume_after_kill_gives_same_result(space: SearchSpace, tmp_path: Path, method: str) -> None:
    ref = _run(method, Sphere(space), space)
    p = tmp_path / "t.jsonl"
    kill_after = 4 if method != "sa-scipy" else 57
    with pytest.raises(KeyboardInterrupt):
        _run(method, Sphere(space, raise_after=kill_after), space, TrialLog(p))
    _, logged, _ = read_trial_log(p)
    assert 0 < len(logged) < ref.n_evals
    fn = Sphere(space)
    r = _run(method, fn, space, TrialLog(p, resume=True))
    assert r.best_x.tobytes() == ref.best_x.tobytes() and r.best_objective == ref.best_objective
    assert r.X.tobytes() == ref.X.tobytes()
    assert fn.evaluated == r.n_new == ref.n_evals - len(logged)
    assert r.n_replayed == len(logged)
    _, trials, _ = read_trial_log(p)
    assert len(trials) == ref.n_evals


def test_resume_truncated_log_with_half_written_line(space: SearchSpace, tmp_path: Path) -> None:
    ref_path = tmp_path / "full.jsonl"
    ref = _run("ga", Sphere(space), space, TrialLog(ref_path))
    data = ref_path.read_bytes()
    lines = data.splitlines(keepends=True)
    n = 47                                    # mid-generation (pop 20)
    p = tmp_path / "t.jsonl"
    p.write_bytes(b"".join(lines[:1 + n]) + lines[1 + n][: len(lines[1 + n]) // 2])
    header, trials, truncated = read_trial_log(p)
    assert truncated and len(trials) == n
    fn = Sphere(space)
    r = _run("ga", fn, space, TrialLog(p, resume=True))
    assert r.best_x.tobytes() == ref.best_x.tobytes() and r.best_objective == ref.best_objective
    assert fn.evaluated == ref.n_evals - n
    # the half line was cut off: the resumed file equals the uninterrupted one, trial for trial
    a = [json.loads(x) for x in p.read_bytes().splitlines()[1:]]
    b = [json.loads(x) for x in data.splitlines()[1:]]
    assert a == b


def test_resume_complete_log_evaluates_nothing(space: SearchSpace, tmp_path: Path) -> None:
    p = tmp_path / "t.jsonl"
    ref = _run("sa", Sphere(space), space, TrialLog(p))
    before = p.read_bytes()
    fn = Sphere(space)
    r = _run("sa", fn, space, TrialLog(p, resume=True))
    assert fn.calls == 0 and r.n_replayed == ref.n_evals and r.best_x.tobytes() == ref.best_x.tobytes()
    assert p.read_bytes() == before


def _good_log(space: SearchSpace, tmp_path: Path) -> Path:
    p = tmp_path / "t.jsonl"
    with pytest.raises(KeyboardInterrupt):
        _run("ga", Sphere(space, raise_after=3), space, TrialLog(p, meta={"mode": "passive"}))
    return p


def _edit_line(p: Path, i: int, edit) -> None:
    lines = p.read_bytes().splitlines(keepends=True)
    lines[i] = edit(lines[i])
    p.write_bytes(b"".join(lines))


def _header_with(**kw):
    def edit(line: bytes) -> bytes:
        h = json.loads(line)
        h.update(kw)
        return (json.dumps(h) + "\n").encode()
    return edit


@pytest.mark.parametrize("what, edit, line, msg", [
    ("corrupt trial", lambda b: b'{"index": 5, "x": [1, 2\n', 6, r"line 6 is not JSON"),
    ("garbage header", lambda b: b"PK\x03\x04 not json\n", 1, "line 1 is not JSON"),
    ("foreign format", _header_with(format="optuna.journal"), 1, "foreign"),
    ("other version", _header_with(version=99), 1, "unsupported version"),
    ("other method", _header_with(method="sa"), 1, "method"),
    ("other seed", _header_with(seed=4), 1, "seed"),
    ("other budget", _header_with(budget=301), 1, "budget"),
    ("other space", _header_with(space={"names": ["kp"], "lower": [1], "upper": [2]}), 1, "space"),
    ("other mode", _header_with(meta={"mode": "active"}), 1, "meta"),
    ("index gap", lambda b: b.replace(b'"index":6', b'"index":7'), 8, "index 7, expected 6"),
    ("empty line", lambda b: b"\n", 4, "line 4 is empty"),
    ("bad x", lambda b: b.replace(b'"x":[', b'"x":[1,'), 3, "'x' must be 6"),
])
def test_bad_log_refused_and_untouched(space: SearchSpace, tmp_path: Path, what: str, edit, line: int,
                                       msg: str) -> None:
    p = _good_log(space, tmp_path)
    _edit_line(p, line - 1, edit)
    before = p.read_bytes()
    fn = Sphere(space)
    with pytest.raises(TrialLogError, match=msg) as ei:
        _run("ga", fn, space, TrialLog(p, resume=True, meta={"mode": "passive"}))
    assert str(p) in str(ei.value)
    assert p.read_bytes() == before and fn.calls == 0


def test_mismatching_trial_refused_and_untouched(space: SearchSpace, tmp_path: Path) -> None:
    p = _good_log(space, tmp_path)

    def edit(b: bytes) -> bytes:
        rec = json.loads(b)
        rec["x"][2] = rec["x"][2] * (1 + 1e-9)
        return (json.dumps(rec) + "\n").encode()

    _edit_line(p, 30, edit)              # trial 29 (line 31)
    before = p.read_bytes()
    fn = Sphere(space)
    with pytest.raises(TrialLogError, match=r"line 31: trial 29 .*not a prefix"):
        _run("ga", fn, space, TrialLog(p, resume=True, meta={"mode": "passive"}))
    assert p.read_bytes() == before and fn.calls == 0


def test_resume_missing_or_empty_file(space: SearchSpace, tmp_path: Path) -> None:
    with pytest.raises(TrialLogError, match="does not exist"):
        _run("ga", Sphere(space), space, TrialLog(tmp_path / "nope.jsonl", resume=True))
    e = tmp_path / "empty.jsonl"
    e.write_bytes(b"")
    with pytest.raises(TrialLogError, match="empty"):
        _run("ga", Sphere(space), space, TrialLog(e, resume=True))
    h = tmp_path / "half.jsonl"
    h.write_bytes(b'{"format": "susp_ros.tri')
    with pytest.raises(TrialLogError, match="header is incomplete"):
        _run("ga", Sphere(space), space, TrialLog(h, resume=True))
    assert h.read_bytes() == b'{"format": "susp_ros.tri'
