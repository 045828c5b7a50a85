"""``susp sim`` as a user runs it: separate processes, JSON like ``susp eval``, clean Ctrl-C."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
from waiting import wait_until

from susp_ros.core.evaluate import EPISODE_KEYS
from susp_ros.rosenv import ros_env


def _susp(*args: str, env: dict[str, str] | None = None, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "susp_ros.cli", *args], env=env or ros_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _pids_with(marker: str) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                if marker.encode() in (d / "environ").read_bytes():
                    out.append(int(d.name))
            except OSError:
                pass
    return out


@pytest.mark.timeout(600)  # susp sim may take 300 s, susp eval 120 s
def test_sim_json_has_the_eval_keys_and_values():
    sim = _susp("sim", "--design", "paper-sa-active", "--duration", "2", "--json")
    out, err = sim.communicate(timeout=300)
    assert sim.returncode == 0, err
    ev = _susp("eval", "--design", "paper-sa-active", "--duration", "2", "--json")
    out2, err2 = ev.communicate(timeout=120)
    assert ev.returncode == 0, err2
    a, b = json.loads(out), json.loads(out2)
    # every key, the per-wheel contact and validity ones (issue 19) too
    assert set(b) <= set(a), set(b) - set(a)
    assert set(EPISODE_KEYS) <= set(a)
    assert a["validity"] == b["validity"]
    assert a["mode"] == "active"
    assert abs(a["seat_wrms"] - b["seat_wrms"]) <= 1e-9 * b["seat_wrms"]


def test_sim_gives_the_car_options_to_the_plant_and_refuses_a_bad_one_before_starting():
    """``--car-option`` (the one table's flags, as ``susp eval`` has them) become the plant's ``vehicle.*``
    parameters (curve files by their absolute path, numbers as doubles); a bad combination fails in one line
    before any process starts.  (The graph stepping them: tests/nodes/test_graph_car.py.)"""
    from susp_ros.cli import build_parser
    from susp_ros.commands.sim_cmd import _car_params

    root = Path(__file__).resolve().parents[2]
    cwd = os.getcwd()
    os.chdir(root)
    try:
        args = build_parser().parse_args(["sim", "--car-option", "tyre_liftoff=true", "--car-option",
                                          "bump_stop_k_front=50000", "--car-option",
                                          "damper_curve_rear=config/damper_asymmetric.csv"])
        got = _car_params(args)
    finally:
        os.chdir(cwd)
    assert got == {"vehicle.tyre_liftoff": True, "vehicle.bump_stop_k_front": 50000.0,
                   "vehicle.damper_curve_rear": str(root / "config" / "damper_asymmetric.csv")}
    assert isinstance(got["vehicle.bump_stop_k_front"], float)
    bad = _susp("sim", "--duration", "1", "--car-option", "actuator_rate_limit=1e5")
    _, err = bad.communicate(timeout=60)
    assert bad.returncode != 0 and "needs vehicle.actuator_bandwidth_hz" in err, err
    assert "graph up" not in err and "Traceback" not in err, err


def test_ctrl_c_stops_every_process(tmp_path):
    marker = uuid.uuid4().hex
    env = ros_env()
    env["SUSP_TEST_MARK"] = marker
    err_log = tmp_path / "susp_sim.err"
    with open(err_log, "w") as err_f:
        sim = subprocess.Popen([sys.executable, "-m", "susp_ros.cli", "sim", "--design", "paper-ga-active",
                                "--duration", "60", "--log-dir", str(tmp_path)], env=env, stdout=subprocess.PIPE,
                               stderr=err_f, text=True, start_new_session=True)

    def episode_runs() -> bool:  # susp sim prints a progress line per feedback of the running episode
        return sim.poll() is not None or ("%  t = " in err_log.read_text(errors="replace")
                                          and len(_pids_with(marker)) >= 5)

    try:
        wait_until(episode_runs, 120, "the episode to run (a progress line of susp sim, its node processes)")
        assert sim.poll() is None, err_log.read_text()
        os.killpg(sim.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole foreground group
        sim.communicate(timeout=30)
    finally:
        if sim.poll() is None:
            os.killpg(sim.pid, signal.SIGKILL)
    err = err_log.read_text()
    assert sim.returncode in (0, 130), err
    assert "Traceback" not in err, err
    wait_until(lambda: _pids_with(marker) == [], 5.0, "every process to end after Ctrl-C (processes left behind)")
