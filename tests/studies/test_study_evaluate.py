"""Samples -> metrics: the numbers do not depend on how samples are cut into work items (what a resumed or
distributed sweep relies on), work items are picklable, and the checkpoint survives a torn last line."""
from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from susp_ros.cli import build_parser
from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.errors import ConfigError
from susp_ros.studies.evaluate import CarModel, Checkpoint, evaluate_item, make_items, run_samples
from susp_ros.studies.functions import Ishigami
from susp_ros.studies.robustness import mc_design
from susp_ros.studies.space import base_flat_from_args, space_from

pytestmark = pytest.mark.core


@pytest.mark.parametrize(("flags", "method", "factor"), [
    (["--duration", "1", "--controller", "lqr"], "time", "road.paper.speed=choice:15,25"),
    (["--method", "spectral", "--controller", "lqr"], "spectral", "road.iso8608.road_class=choice:B,C"),
])
def test_results_do_not_depend_on_the_work_items(flags, method, factor):
    space = space_from(["design.kf=75000:100000", "design.cf=875:3000", factor])
    model = CarModel(space, base_flat_from_args(build_parser().parse_args(["eval", *flags])),
                     PAPER_DESIGNS["paper-ga-active"], method)
    X = mc_design(space, 6, 1)[1]
    Y1, e1 = run_samples(model, X, batch=1)
    Y2, e2 = run_samples(model, X, batch=4)
    Y3, e3 = run_samples(model, X, batch=6)
    assert e1 == e2 == e3 == [None] * 6
    np.testing.assert_array_equal(Y1, Y2)  # bit for bit
    np.testing.assert_array_equal(Y1, Y3)
    # the items group the samples of one episode side by side, and cross a process boundary intact
    items = make_items(X, model, 4)
    order = [i for idx, _ in items for i in idx]
    assert sorted(order) == list(range(6))
    keys = model.group_keys(X[order])
    changes = sum(a != b for a, b in zip(keys, keys[1:], strict=False))
    assert changes == len(set(keys)) - 1  # each episode's samples side by side
    item, shared = pickle.loads(pickle.dumps((items[0], model)))
    a, b = evaluate_item(item, shared), evaluate_item(items[0], model)
    assert a["indices"] == b["indices"] and a["errors"] == b["errors"]
    np.testing.assert_array_equal(np.array(a["Y"]), np.array(b["Y"]))


def test_a_failed_sample_fails_alone():
    space = space_from(["design.kf=75000:100000", "payload.x=-0.5:3.0"])
    model = CarModel(space, base_flat_from_args(build_parser().parse_args(["eval", "--method", "spectral"])),
                     PAPER_DESIGNS["paper-ga-passive"], "spectral")
    X = np.array([[80000.0, 0.0], [80000.0, 3.0]])
    Y, errors = run_samples(model, X)
    assert errors[0] is None and np.all(np.isfinite(Y[0, :4]))
    assert errors[1] is None  # 3 m ahead with no payload mass: the CG does not move
    space = space_from(["payload.mass=0:6000", "payload.x=3.0"])
    model = CarModel(space, model.base_flat, model.base_design, "spectral")
    Y, errors = run_samples(model, np.array([[0.0, 3.0], [6000.0, 3.0]]))
    assert errors[0] is None and "beyond an axle" in (errors[1] or "")
    assert np.all(np.isnan(Y[1]))


def test_checkpoint_resume_skips_finished_items_and_a_torn_line(tmp_path):
    m = Ishigami()
    X = m.space().transform(np.random.default_rng(0).random((10, 3)))
    path = tmp_path / "ck.jsonl"
    ck = Checkpoint(path, "abc", resume=False)
    full, _ = run_samples(m, X, batch=3, checkpoint=ck)
    ck.close()
    lines = path.read_text().splitlines()
    assert json.loads(lines[0]) == {"study": "abc"} and len(lines) == 5
    path.write_text("\n".join(lines[:3]) + "\n" + lines[3][:20])  # two items and a torn third
    ck = Checkpoint(path, "abc", resume=True)
    assert sorted(ck.done) == [0, 1]
    calls = []

    class Counting:
        outputs = m.outputs

        def __call__(self, X):
            calls.append(len(X))
            return m(X)

    again, _ = run_samples(Counting(), X, batch=3, checkpoint=ck)
    ck.close()
    np.testing.assert_array_equal(again, full)
    assert calls == [3, 1]  # items 2 and 3 only
    assert sorted(json.loads(x)["item"] for x in path.read_text().splitlines()[1:]) == [0, 1, 2, 3]
    with pytest.raises(ConfigError, match="another study"):
        Checkpoint(path, "xyz", resume=True)
    with pytest.raises(ConfigError, match="no checkpoint to resume"):
        Checkpoint(tmp_path / "none.jsonl", "abc", resume=True)
