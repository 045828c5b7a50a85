"""The one parameter table (``susp_ros/parameters.py``) and everything derived from it.

A row added to the table must show up in the node's declarations, the start-up check, the node-level
keys of a shared parameter file, the ``susp`` flags and the README's table; the README's copy must
equal the generated one.  The real nodes' parameter lists are compared with the table in
``tests/nodes/test_param_dump.py``.
"""
from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from susp_ros import parameters as P
from susp_ros.core.road import parameter_reason as core_reason
from susp_ros.errors import ConfigError

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_holds_the_generated_table():
    text = README.read_text()
    assert P.readme_section() in text, "README's parameter table is stale: python -m susp_ros.parameters README.md"


@pytest.mark.parametrize("node", P.NODES)
def test_each_node_declares_its_rows_of_the_table(node):
    mod = importlib.import_module(f"susp_ros.nodes.{node}")
    rows = P.node_specs(node)
    assert rows, node
    assert [(s.name, s.default, s.description) for s in mod.SPECS] == [(s.name, s.default, s.description)
                                                                          for s in rows]


def test_one_row_per_name_and_node():
    seen = [(n, s.name) for s in P.table() for n in s.nodes]
    assert len(seen) == len(set(seen))


def test_every_number_has_a_unit_and_a_rule():
    for s in P.table():
        if isinstance(s.default, int | float) and not isinstance(s.default, bool):
            assert s.unit, s.name
            assert s.describe_rule(), s.name
            assert s.check(s.default) is None, (s.name, s.check(s.default))


def test_core_families_answer_with_the_core_words():
    """vehicle.*, design.*, lqr.*, road.* rows are checked by the core (rules; road classes), not by the row."""
    for name, bad in (("vehicle.kt", -1.0), ("design.kp", 0.0), ("lqr.r", 0.0), ("road.bump.speed", 0.0)):
        row = next(s for s in P.table() if s.name == name)
        assert row.by_core
        assert row.check(bad) == core_reason(name, bad) is not None


def test_node_keys_hold_law_and_the_law_parameters():
    keys = P.node_keys()
    assert {"law", "skyhook.c_sky", "semi_skyhook.c_min", "rate", "use_sim_time",
            "start_type_description_service", "flush_timeout"} <= keys
    assert not {k for k in keys if k.startswith(("vehicle.", "design.", "lqr.", "road."))}


def test_eval_accepts_a_controller_section_in_a_shared_file(tmp_path):
    """A file written for the whole graph (controller's law and law parameters) is a valid susp eval file."""
    from susp_ros.cli import build_parser
    from susp_ros.config import episode_config_from_args

    f = tmp_path / "graph.yaml"
    f.write_text("/**/controller:\n  ros__parameters:\n    law: skyhook\n    skyhook:\n      c_sky: 3000.0\n"
                 "    rate: 500.0\n/**/plant:\n  ros__parameters:\n    vehicle:\n      m: 1900.0\n")
    args = build_parser().parse_args(["eval", "--params-file", str(f), "--duration", "2"])
    cfg = episode_config_from_args(args)
    assert cfg.vehicle.m == 1900.0


def _with_row(monkeypatch: pytest.MonkeyPatch, row: P.ParamSpec) -> None:
    monkeypatch.setattr(P, "_SECTIONS", (*P._SECTIONS, (row.nodes, lambda: [row])))
    P._section.cache_clear()


@pytest.fixture
def added(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    row = P.ParamSpec("brand_new_gain", 2.5, "a parameter added to the table for this test [N/m]", 0.0, 10.0,
                      nodes=("plant",), flag="--brand-new-gain", commands=("sim",))
    _with_row(monkeypatch, row)
    yield row
    monkeypatch.undo()
    P._section.cache_clear()


def test_a_row_added_to_the_table_appears_everywhere(added, tmp_path):
    from susp_ros.cli import build_parser
    from susp_ros.nodes.params import check_params_files, node_specs

    # the node declares it, with a descriptor whose range is the row's
    spec = next(s for s in node_specs("plant") if s.name == added.name)
    d = spec.descriptor()
    assert d.floating_point_range[0].to_value == 10.0 and "[N/m]" in d.description
    # the start-up check knows it: accepted in range, refused outside, in a file and with -p
    ok = tmp_path / "ok.yaml"
    ok.write_text(f"/plant:\n  ros__parameters:\n    {added.name}: 3.0\n")
    check_params_files(["plant", "--ros-args", "--params-file", str(ok)], node_specs("plant"), "plant")
    with pytest.raises(ConfigError, match=added.name):
        check_params_files(["plant", "--ros-args", "-p", f"{added.name}:=11.0"], node_specs("plant"), "plant")
    # a node-level key of a shared file, a flag of susp sim, a line of the README's table
    assert added.name in P.node_keys()
    args = build_parser().parse_args(["sim", "--brand-new-gain", "4.5"])
    assert args.brand_new_gain == 4.5
    assert f"| `{added.name}` | double | 2.5 | [0, 10] N/m | plant | `--brand-new-gain` (sim) |" in P.markdown_table()
    # and the README's copy is now stale: its test fails until it is regenerated
    assert P.readme_section() not in README.read_text()


def _subparser(parser, words: list[str]):
    import argparse

    for w in words:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[w]
    return parser


@pytest.mark.parametrize("command", ["eval", "freq", "sim", "optimize", "bag play"])
def test_every_flag_of_the_table_is_a_flag_of_its_command(command):
    from susp_ros.cli import build_parser

    parser = _subparser(build_parser(), command.split())
    flags = {o for a in parser._actions for o in a.option_strings}
    want = set(P.flag_rows(command))
    assert want and want <= flags, sorted(want - flags)
    if command in ("eval", "sim", "optimize"):
        assert set(P.ROAD_FLAGS) <= flags


def test_flag_defaults_and_types_come_from_the_rows():
    from susp_ros.cli import build_parser

    a = build_parser().parse_args(["optimize"])
    assert (a.method, a.seed, a.pop_size, a.backend, a.min_evaluators, a.discovery_timeout, a.with_lqr) == \
        tuple(P.spec("optimizer", n).default for n in ("method", "seed", "pop_size", "backend", "min_evaluators",
                                                       "discovery_timeout", "with_lqr"))
    e = build_parser().parse_args(["eval"])
    assert (e.duration, e.rate) == (P.spec("evaluator", "duration").default, P.spec("evaluator", "rate").default)
    s = build_parser().parse_args(["sim", "--realtime", "--rate-factor", "2"])
    assert s.realtime is True and s.rate_factor == 2.0
