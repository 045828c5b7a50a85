"""The road's flags of ``susp eval`` in both methods: the same episode as the parameter file that says it.

``--road TYPE``, ``--road-class``, ``--speed`` and ``--road-param KEY=VALUE`` (road.<type>.KEY) were
missing for the time method (``--road-class`` and ``--speed`` acted on the spectral method only, an
ISO 8608 road in the time domain needed a parameter file).  The oracle is that parameter file: the
flags must give exactly its result, and a different one than the default road.
``susp sim`` and ``susp optimize`` with the same flags: ``tests/nodes/test_road_flags_graph.py``.
"""
from __future__ import annotations

import json

import pytest

from susp_ros.cli import main


def _eval(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    code = main(["eval", "--json", *args])
    out = capsys.readouterr().out
    assert code == 0, out
    return json.loads(out)


def _file(tmp_path, text: str) -> str:
    f = tmp_path / "road.yaml"
    f.write_text("/**:\n  ros__parameters:\n" + "".join(f"    {line}\n" for line in text.strip().splitlines()))
    return str(f)


CASES = [
    # flags, the parameter file saying the same
    (["--road", "iso8608", "--road-class", "B", "--speed", "25", "--road-param", "seed=3"],
     "road.type: iso8608\nroad.iso8608.road_class: B\nroad.iso8608.speed: 25.0\nroad.iso8608.seed: 3"),
    (["--road-class", "D"], "road.type: iso8608\nroad.iso8608.road_class: D"),
    (["--road", "bump", "--road-param", "height=0.03", "--road-param", "length=4.0", "--speed", "12"],
     "road.type: bump\nroad.bump.height: 0.03\nroad.bump.length: 4.0\nroad.bump.speed: 12.0"),
    (["--speed", "30"], "road.paper.speed: 30.0"),
    (["--road-param", "road.step.height=0.02", "--road", "step"], "road.type: step\nroad.step.height: 0.02"),
]


@pytest.mark.parametrize("flags, text", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_time_method_road_flags_equal_the_parameter_file(capsys, tmp_path, flags, text):
    base = ["--duration", "2", "--design", "paper-ga-active"]
    by_flags = _eval(capsys, *base, *flags)
    by_file = _eval(capsys, *base, "--params-file", _file(tmp_path, text))
    default = _eval(capsys, *base)
    assert by_flags == by_file
    assert by_flags["seat_wrms"] != pytest.approx(default["seat_wrms"], rel=1e-6)  # the flags did act


def test_flags_override_the_file_road(capsys, tmp_path):
    f = _file(tmp_path, "road.type: iso8608\nroad.iso8608.road_class: B\nroad.iso8608.speed: 25.0")
    a = _eval(capsys, "--duration", "2", "--params-file", f, "--speed", "15")
    b = _eval(capsys, "--duration", "2", "--params-file",
              _file(tmp_path, "road.type: iso8608\nroad.iso8608.road_class: B\nroad.iso8608.speed: 15.0"))
    assert a == b


@pytest.mark.parametrize("flags, text", [
    (["--road-class", "B", "--speed", "25", "--road-param", "n_max=2.0"],
     "road.type: iso8608\nroad.iso8608.road_class: B\nroad.iso8608.speed: 25.0\nroad.iso8608.n_max: 2.0"),
    (["--road", "iso8608", "--road-param", "waviness=2.5"], "road.type: iso8608\nroad.iso8608.waviness: 2.5"),
])
def test_spectral_method_takes_every_road_flag(capsys, tmp_path, flags, text):
    by_flags = _eval(capsys, "--method", "spectral", *flags)
    by_file = _eval(capsys, "--method", "spectral", "--params-file", _file(tmp_path, text))
    default = _eval(capsys, "--method", "spectral")
    assert by_flags == by_file
    assert by_flags["seat_wrms"] != pytest.approx(default["seat_wrms"], rel=1e-6)


@pytest.mark.parametrize("flags, words", [
    (["--road", "bump", "--road-class", "B"], "--road-class is a key of the iso8608 road"),
    (["--road-param", "height"], "--road-param expects KEY=VALUE"),
    (["--road", "bump", "--road-param", "heigth=0.1", "--road-param", "height=0.1", "--road-param", "length=1.0"],
     "road.bump.heigth"),
    (["--road-class", "Z"], "road_class"),
    (["--speed", "-3"], "road.paper.speed = -3.0"),
    (["--method", "spectral", "--road", "bump", "--road-param", "height=0.1", "--road-param", "length=1.0"],
     "needs an ISO 8608 road"),
])
def test_bad_road_flags_are_named(capsys, flags, words):
    code = main(["eval", "--duration", "2", *flags])
    err = capsys.readouterr().err
    assert code != 0
    assert words in err and "Traceback" not in err, err
