"""A custom message crosses process boundaries over DDS intact (real processes, no mocks).

A subscriber process and a publisher process, both started as subprocesses
from small scripts written to ``tmp_path``, with the environment of
:func:`susp_ros.rosenv.ros_env` (localhost discovery, the session's
``ROS_DOMAIN_ID``).  The publisher fills every field of a
``susp_interfaces/msg/VehicleState`` and a ``RoadInput`` with distinct values
(integers beyond 2**32, exact binary fractions and awkward decimals, unicode
strings) and publishes them repeatedly until the subscriber has reported both;
the subscriber dumps what it received field by field; every field must be equal.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from waiting import poll_until

from susp_ros.rosenv import ros_env

TOTAL_TIMEOUT = 20.0

# Shared by both processes and by the test: fill a message with distinct values, dump it.
FIELDS = r'''
import array


def _scalar(typ, k):
    if typ in ("double", "float"):
        v = (-1) ** k * (k + 0.1234567890123) / 7.0
        return float(v) if typ == "double" else float(k) + 0.5
    if typ == "boolean":
        return True                               # default is False
    if typ == "string":
        return f"s{k}-\u00e4\u00f6\u00fc-\u2713"
    if typ == "uint64":
        return 2 ** 63 + 1000 + k                 # beyond int64
    if typ == "int64":
        return -(2 ** 40) - k
    if typ == "uint32":
        return 4_000_000_000 + k                  # beyond int32
    if typ == "int32":
        return -1_000_000 - k
    if typ in ("uint8", "uint16", "int8", "int16", "octet", "char"):
        return 100 + k % 27
    raise TypeError(f"no test value for field type {typ!r}")


def fill(msg, counter):
    """Set every field of ``msg`` (recursively) to a value not used before."""
    for name, typ in msg.get_fields_and_field_types().items():
        cur = getattr(msg, name)
        if hasattr(cur, "get_fields_and_field_types"):
            fill(cur, counter)
            continue
        base, _, rest = typ.partition("[")
        if rest:
            n = int(rest[:-1]) if rest[:-1] else 3
            vals = []
            for _ in range(n):
                counter[0] += 1
                vals.append(_scalar(base, counter[0]))
            setattr(msg, name, vals)
        else:
            counter[0] += 1
            setattr(msg, name, _scalar(typ, counter[0]))
    return msg


def dump(msg):
    """Plain-Python view of every field (nested messages as dicts, arrays as lists)."""
    out = {}
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        if hasattr(v, "get_fields_and_field_types"):
            out[name] = dump(v)
        elif isinstance(v, (str, bool, int, float)):
            out[name] = v
        else:                                     # numpy array, array.array, list
            out[name] = [x.item() if hasattr(x, "item") else x for x in v]
    return out


def make_messages():
    from susp_interfaces.msg import RoadInput, VehicleState
    counter = [0]
    vs = fill(VehicleState(), counter)
    vs.header.frame_id = "base_link-\u2713"
    road = fill(RoadInput(), counter)
    road.header.frame_id = "road-\u00e4"
    return {"vehicle_state": vs, "road": road}
'''

#: what both scripts start with: argv[1] (the fields module's directory) on the path, rclpy, one node
#: (argv[0] names it) and the reliable keep-last-10 QoS both sides use
PRELUDE = r'''
import json, os, sys, time
sys.path.insert(0, sys.argv[1])
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from susp_interfaces.msg import RoadInput, VehicleState
from fields import dump, make_messages
rclpy.init()
node = rclpy.create_node("dds_test_" + os.path.basename(sys.argv[0]).removesuffix(".py"))
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
'''

SUBSCRIBER = PRELUDE + r'''
out_path, ready_path, timeout = sys.argv[2], sys.argv[3], float(sys.argv[4])
got = {}
node.create_subscription(VehicleState, "dds_test/vehicle_state",
                         lambda m: got.setdefault("vehicle_state", dump(m)), qos)
node.create_subscription(RoadInput, "dds_test/road", lambda m: got.setdefault("road", dump(m)), qos)
open(ready_path, "w").write("ready")
deadline = time.monotonic() + timeout
while len(got) < 2 and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
node.destroy_node()
rclpy.shutdown()
if len(got) < 2:
    print(f"subscriber: received only {sorted(got)} within {timeout} s", file=sys.stderr)
    sys.exit(3)
with open(out_path + ".tmp", "w") as f:
    json.dump(got, f)
os.replace(out_path + ".tmp", out_path)
print("subscriber: received", sorted(got))
'''

PUBLISHER = PRELUDE + r'''
sent_path, stop_path, timeout = sys.argv[2], sys.argv[3], float(sys.argv[4])
pub_vs = node.create_publisher(VehicleState, "dds_test/vehicle_state", qos)
pub_road = node.create_publisher(RoadInput, "dds_test/road", qos)
msgs = make_messages()
with open(sent_path, "w") as f:
    json.dump({k: dump(v) for k, v in msgs.items()}, f)
deadline = time.monotonic() + timeout
n = 0
while not os.path.exists(stop_path) and time.monotonic() < deadline:
    pub_vs.publish(msgs["vehicle_state"])
    pub_road.publish(msgs["road"])
    n += 1
    rclpy.spin_once(node, timeout_sec=0.1)
stopped = os.path.exists(stop_path)
node.destroy_node()
rclpy.shutdown()
print(f"publisher: published {n} times, stop file seen: {stopped}")
sys.exit(0 if stopped else 4)
'''


def _leaves(obj, path=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, f"{path}.{k}" if path else k)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, obj


@pytest.fixture()
def scripts(tmp_path: Path) -> Path:
    (tmp_path / "fields.py").write_text(FIELDS)
    (tmp_path / "subscriber.py").write_text(SUBSCRIBER)
    (tmp_path / "publisher.py").write_text(PUBLISHER)
    return tmp_path


def test_ros_env_keeps_discovery_on_this_host():
    env = ros_env()
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert 0 <= int(env["ROS_DOMAIN_ID"]) <= 101
    assert env["ROS_DOMAIN_ID"] == os.environ["ROS_DOMAIN_ID"]  # the session's id (tests/conftest.py)


def test_discovery_profile_defaults_and_user_settings():
    """Children get the Fast DDS discovery profile unless the user chose a profile or another rmw."""
    import xml.etree.ElementTree as ET

    from susp_ros.rosenv import discovery_defaults, discovery_profile

    profile = discovery_profile()
    assert profile is not None and profile.name == "fastdds_discovery.xml"
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    part = ET.parse(profile).getroot().find("f:participant", ns)
    assert part is not None and part.get("is_default_profile") == "true"
    ann = part.find("f:rtps/f:builtin/f:discovery_config/f:leaseAnnouncement", ns)
    period = int(ann.findtext("f:sec", "0", ns)) + int(ann.findtext("f:nanosec", "0", ns)) * 1e-9
    assert 0 < period <= 0.5  # Fast DDS' default is 3 s: late joiners would wait that long
    hb = ET.parse(profile).getroot().find("f:publisher/f:times/f:heartbeatPeriod", ns)
    assert 0 < int(hb.findtext("f:sec", "0", ns)) + int(hb.findtext("f:nanosec", "0", ns)) * 1e-9 <= 0.2
    assert discovery_defaults({})["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(profile)
    assert discovery_defaults({})["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    mine = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert discovery_defaults(dict(mine)) == mine
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in discovery_defaults({"FASTDDS_DEFAULT_PROFILES_FILE": "/x.xml"})
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in discovery_defaults({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"})
    assert ros_env(base={})["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(profile)


def _designed(scripts: Path) -> tuple[dict, dict]:
    """(test messages, default messages) as plain dicts, built in this process."""
    sys.path.insert(0, str(scripts))
    try:
        import fields  # the file written by the fixture
        from susp_interfaces.msg import RoadInput, VehicleState
        msgs = {k: fields.dump(v) for k, v in fields.make_messages().items()}
        defaults = {"vehicle_state": fields.dump(VehicleState()), "road": fields.dump(RoadInput())}
    finally:
        sys.path.remove(str(scripts))
        sys.modules.pop("fields", None)
    return msgs, defaults


def test_test_values_are_distinct_and_cover_every_field(scripts):
    msgs, defaults = _designed(scripts)
    for key in msgs:
        leaves = dict(_leaves(msgs[key]))
        default_leaves = dict(_leaves(defaults[key]))
        assert leaves.keys() == default_leaves.keys()
        for path, value in leaves.items():
            assert value != default_leaves[path], f"{key}.{path} left at its default"
        values = [v for v in leaves.values() if not isinstance(v, bool)]
        assert len(values) == len(set(values)), f"{key}: field values are not distinct"
    vs = msgs["vehicle_state"]
    assert len(vs["x"]) == 16 and len(vs["wheel_displacement"]) == 4
    assert vs["step"] > 2 ** 63 and vs["episode_id"] > 2 ** 31
    assert len(msgs["road"]["elevation"]) == 4 and len(msgs["road"]["rate"]) == 4


def _wait_for(path: Path, proc: subprocess.Popen, deadline: float) -> bool:
    poll_until(lambda: path.exists() or proc.poll() is not None, deadline - time.monotonic())
    return path.exists()


def test_custom_messages_cross_processes_intact(scripts: Path):
    env = ros_env()
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    received, ready, sent, stop = (scripts / n for n in ("received.json", "ready", "sent.json", "stop"))
    t0 = time.monotonic()
    deadline = t0 + TOTAL_TIMEOUT
    # the logs outlive this statement: the child processes write them; closed in the finally below
    logs = {n: open(scripts / f"{n}.log", "w") for n in ("subscriber", "publisher")}  # noqa: SIM115
    procs: dict[str, subprocess.Popen] = {}
    try:
        procs["subscriber"] = subprocess.Popen(
            [sys.executable, str(scripts / "subscriber.py"), str(scripts), str(received), str(ready),
             str(TOTAL_TIMEOUT - 2)], env=env, stdout=logs["subscriber"], stderr=subprocess.STDOUT,
            start_new_session=True)
        assert _wait_for(ready, procs["subscriber"], deadline), "subscriber did not get ready"
        procs["publisher"] = subprocess.Popen(
            [sys.executable, str(scripts / "publisher.py"), str(scripts), str(sent), str(stop),
             str(TOTAL_TIMEOUT)], env=env, stdout=logs["publisher"], stderr=subprocess.STDOUT,
            start_new_session=True)
        got_it = _wait_for(received, procs["subscriber"], deadline)
        stop.write_text("stop")
        rc_sub = procs["subscriber"].wait(max(1.0, deadline - time.monotonic()))
        rc_pub = procs["publisher"].wait(max(5.0, deadline + 5 - time.monotonic()))
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        for f in logs.values():
            f.close()
    out = {n: (scripts / f"{n}.log").read_text() for n in logs}
    detail = f"\n--- subscriber ---\n{out['subscriber']}\n--- publisher ---\n{out['publisher']}"
    assert got_it, f"nothing received within {TOTAL_TIMEOUT} s" + detail
    assert rc_sub == 0 and rc_pub == 0, f"exit codes subscriber={rc_sub} publisher={rc_pub}" + detail
    assert "Traceback" not in out["subscriber"] + out["publisher"], detail
    expected = json.loads(sent.read_text())
    assert expected == json.loads(json.dumps(_designed(scripts)[0])), "publisher did not send the designed values"
    got = json.loads(received.read_text())
    assert set(got) == {"vehicle_state", "road"}
    for key in expected:
        exp_leaves, got_leaves = dict(_leaves(expected[key])), dict(_leaves(got[key]))
        assert got_leaves.keys() == exp_leaves.keys(), key
        diff = {p: (exp_leaves[p], got_leaves[p]) for p in exp_leaves if exp_leaves[p] != got_leaves[p]}
        assert not diff, f"{key}: fields changed in transit: {diff}"
        for p, v in exp_leaves.items():  # exact types too (int stays int, float stays float)
            assert type(got_leaves[p]) is type(v), f"{key}.{p}: {type(got_leaves[p])} != {type(v)}"
    assert time.monotonic() - t0 < TOTAL_TIMEOUT + 6
