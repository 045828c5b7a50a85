"""Start-up errors in real node processes: bad ``-p`` overrides, an optimizer without its back-end.

Each must end the process with a non-zero code and one line that names what
is wrong, never a traceback.
"""
from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from susp_ros.nodes.params import ParamSpec, _param_overrides, check_params_files
from susp_ros.rosenv import exe_path, ros_env

#: every node executable and the module holding its parameter schema
NODE_MODULES = {
    "road_profile": "road_profile", "plant": "plant", "controller": "controller", "iso_metrics": "iso_metrics",
    "optimizer": "optimizer", "evaluator": "evaluator", "recorder": "recorder", "player": "player",
}


def _specs(node: str) -> list[ParamSpec]:
    return list(importlib.import_module(f"susp_ros.nodes.{NODE_MODULES[node]}").SPECS)


def _ranged(node: str) -> ParamSpec:
    """A numeric parameter of ``node`` with a non-empty range (taken from the node's own schema)."""
    for s in _specs(node):
        if isinstance(s.default, float | int) and not isinstance(s.default, bool) \
                and s.lo is not None and s.hi is not None and s.hi > s.lo:
            return s
    raise AssertionError(f"node {node} has no ranged numeric parameter")


def _run(node: str, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, exe_path(node), *args], env=ros_env(), capture_output=True, text=True,
                          timeout=timeout)


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


@pytest.mark.parametrize("node", list(NODE_MODULES))
def test_out_of_range_override_gives_one_line_and_exit_2(node):
    spec = _ranged(node)
    value = spec.hi + max(1.0, abs(spec.hi))
    text = repr(float(value)) if isinstance(spec.default, float) else str(int(value))
    p = _run(node, "--ros-args", "-p", f"{spec.name}:={text}")
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr + p.stdout
    err = _lines(p.stderr)
    assert len(err) == 1, p.stderr
    # one line naming the node, the parameter, the value and the rule (the one validator's words)
    assert err[0].startswith(f"{node}: error: ") and spec.name in err[0] and text in err[0], err[0]


@pytest.mark.parametrize("node,rule,expect", [
    ("plant", "vehicle.m:=-5.0", "vehicle.m"),              # the command
    ("plant", "vehicle.m:=heavy", "must be a number"),
    ("plant", "mode:=semi", "must be one of"),
    ("controller", "no_such_parameter:=1", "no_such_parameter"),
    ("recorder", "output_dir:=5", "output_dir"),            # type mismatch that rclpy itself rejects
    ("plant", "vehicle.m", "expected -p name:=value"),
])
def test_bad_override_names_the_parameter(node, rule, expect):
    p = _run(node, "--ros-args", "-p", rule)
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr + p.stdout
    err = _lines(p.stderr)
    assert len(err) == 1 and expect in err[0], p.stderr


def test_override_rules_as_rcl_reads_them():
    argv = ["plant", "pos", "--ros-args", "-p", "a:=1", "--param", "plant:b:=x", "-p", "/plant:c:=2",
            "-p", "other:d:=3", "--", "-p", "outside:=4", "--ros-args", "-r", "__node:=car", "-p", "car:e:=5"]
    assert _param_overrides(argv, "plant") == [("a", "1"), ("b", "x"), ("c", "2"), ("e", "5")]
    specs = [ParamSpec("a", 1.0, "", 0.0, 2.0)]
    check_params_files(["plant", "--ros-args", "-p", "a:=1.5", "-p", "use_sim_time:=true"], specs, "plant")
    check_params_files(["plant", "--ros-args", "-p", "other:a:=7.0"], specs, "plant")  # not for this node
    # a node's own number is refused by the core's one validator, in its words
    with pytest.raises(Exception, match=r"a = 7\.0 must be in \[0, 2\]"):
        check_params_files(["plant", "--ros-args", "-p", "a:=7.0"], specs, "plant")


@pytest.mark.parametrize("backend,extra,missing", [
    ("batch", ["-p", "evaluators:=[nobody_a,nobody_b]"], ["/nobody_a/evaluate", "/nobody_b/evaluate"]),
    ("graph", [], ["/run_episode", "/plant"]),
])
def test_optimizer_without_backend_names_what_is_missing(backend, extra, missing):
    p = _run("optimizer", "--ros-args", "-p", f"backend:={backend}", "-p", "backend_timeout:=1.0", *extra)
    out = p.stdout + p.stderr
    assert p.returncode == 1, (p.returncode, out)
    assert "Traceback" not in out
    waiting = [ln for ln in _lines(out) if "waiting up to 1 s" in ln]
    assert len(waiting) == 1 and all(m in waiting[0] for m in missing), out
    errors = [ln for ln in _lines(out) if "ERROR" in ln or "error" in ln.lower()]
    assert len(errors) == 1, out
    assert "not available within 1 s" in errors[0] and all(m in errors[0] for m in missing), errors[0]


@pytest.mark.parametrize("spec,value", [
    (ParamSpec("flush_timeout", 1.0, "wait [s]", 0.0, 60.0), -1.0),
    (ParamSpec("flush_timeout", 1.0, "wait [s]", 0.0, 60.0), float("nan")),
    (ParamSpec("flush_timeout", 1.0, "wait [s]", 0.0, 60.0), "soon"),
    (ParamSpec("rate", 1.0, "speed [-]", None, None, positive=True), 0.0),
    (ParamSpec("block", 100, "samples [-]", 1, 100000), 2.5),
])
def test_a_nodes_own_number_is_refused_in_the_words_of_the_core(spec, value):
    from susp_ros.core.rules import Rule

    got = spec.check(value)
    assert got is not None and got.startswith(f"{spec.name} = {value!r} must be")
    # the same words as a core rule of that range
    lo, lo_open = (0.0, True) if spec.positive and spec.lo is None else (spec.lo, False)
    unit = spec.description[spec.description.rindex("[") + 1:-1]
    assert got == Rule(lo, spec.hi, lo_open=lo_open, unit=unit, integer=isinstance(spec.default, int)).reason(
        spec.name, value)
    assert spec.check(spec.default) is None
