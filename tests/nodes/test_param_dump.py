"""``ros2 param dump /<node> > node.yaml``, edit, ``--ros-args --params-file node.yaml``: the node comes back.

For every node, in real processes over DDS: read all its parameters through its parameter services
(``ListParameters`` then ``GetParameters``, as ``ros2 param dump`` does), write them as
``ros2 param dump`` writes YAML (``/<node>: ros__parameters:`` with nested mappings, ros2cli's
``insert_dict`` and ``yaml.dump(default_flow_style=False)``), edit one value, restart the node with
the file and check that every parameter came back, the edited one with the new value.  The dump holds
what rclpy itself declares (``use_sim_time``, ``start_type_description_service``): before issue 18 the
node refused to start on them (exit 2, ``unknown key 'start_type_description_service'``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from susp_ros import parameters as P

#: per node: extra start arguments (the first run only: the dump carries them to the second) and the edit
CASES: dict[str, tuple[list[str], str, Any]] = {
    "plant": ([], "vehicle.m", 1800.0),
    "road_profile": ([], "lookahead", 150),
    "controller": ([], "skyhook.c_sky", 3000.0),
    "iso_metrics": ([], "alpha", 5000.0),
    "evaluator": ([], "chunk", 64),
    # no evaluator runs: the optimizer waits for its back-end (and serves its parameters) meanwhile
    "optimizer": (["-p", "backend_timeout:=600.0"], "seed", 7),
    "recorder": (["-p", "output_dir:={tmp}/bags"], "close_delay", 2.5),
    "player": (["-p", "bag:={tmp}/in.mcap", "-p", "delay:=600.0"], "wait_timeout", 3.0),
    "car_view": ([], "force_scale", 2e-4),
}


@pytest.fixture(scope="module")
def client():
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from susp_ros.rosenv import pick_domain_id

    domain = pick_domain_id()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("param_dump_probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    yield node, ex, domain
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _call(ex: Any, send: Any, what: str, timeout: float = 30.0, tries: int = 4) -> Any:
    """Send a (read-only) request and wait for its answer, sending it again after ``timeout`` s.

    A service reported available can still lose its first answer: the server's response writer may
    not have matched this client's reader yet (seen once on a loaded CI machine: no answer to
    /controller/list_parameters within 30 s, the node otherwise fine).  A dump only reads, so asking
    again is what a careful client does; a node that never answers still fails, after all the tries.
    """
    for _ in range(tries):
        fut = send()
        ex.spin_until_future_complete(fut, timeout_sec=timeout)
        if fut.done():
            return fut.result()
    raise AssertionError(f"no answer to {what} in {tries} tries of {timeout:g} s")


def _dump_of(client: Any, name: str, proc: Any, log: Path) -> dict[str, Any]:
    """:func:`_dump` of the node that ``proc`` runs; on failure, whether it still runs and its log's end."""
    try:
        return _dump(client, name)
    except AssertionError as exc:
        raise AssertionError(f"{exc} (the node is {'running' if proc.alive() else 'gone'}; its log ends: "
                             f"{log.read_text(errors='replace')[-1500:]!r})") from None


def _dump(client: Any, name: str) -> dict[str, Any]:
    """What ``ros2 param dump /<name>`` prints, as a mapping (its YAML re-read)."""
    from rclpy.parameter import PARAMETER_SEPARATOR_STRING, parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    node, ex, _ = client
    cli = AsyncParameterClient(node, f"/{name}")
    try:
        assert cli.wait_for_services(timeout_sec=120.0), f"/{name}: parameter services within 120 s"
        names = sorted(_call(ex, cli.list_parameters, f"/{name}/list_parameters", 10.0).result.names)
        values = [parameter_value_to_python(v) for v in _call(ex, lambda: cli.get_parameters(names),
                                                               f"/{name}/get_parameters", 10.0).values]
    finally:  # Jazzy's AsyncParameterClient has no destroy(): its clients go with the node's
        for c in (cli._get_parameter_client, cli._list_parameter_client, cli._set_parameter_client,
                  cli._get_parameter_types_client, cli._describe_parameters_client,
                  cli._set_parameters_atomically_client):
            node.destroy_client(c)

    def insert_dict(d: dict[str, Any], key: str, value: Any) -> None:  # ros2param/verb/dump.py
        split = key.split(PARAMETER_SEPARATOR_STRING, 1)
        if len(split) > 1:
            d.setdefault(split[0], {})
            insert_dict(d[split[0]], split[1], value)
        else:
            d[key] = value

    out: dict[str, Any] = {f"/{name}": {"ros__parameters": {}}}
    for k, v in zip(names, values, strict=True):
        insert_dict(out[f"/{name}"]["ros__parameters"], k, v)
    return out


def _flat(m: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in m.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _set(m: dict[str, Any], key: str, value: Any) -> None:
    *path, last = key.split(".")
    for p in path:
        m = m[p]
    assert last in m, key
    m[last] = value


def _bag(path: Path) -> None:
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from susp_ros.bag import BagWriter

    with BagWriter(path) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for k in range(10):
            c = Clock()
            c.clock.nanosec = k * 1000000
            w.write("/clock", serialize_message(c), k * 1000000)


@pytest.mark.parametrize("name", list(CASES))
def test_dump_edit_reload(client, tmp_path, name):
    from susp_ros.rosenv import NodeProcess, ros_env

    args, key, new = CASES[name]
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if name == "player":
        _bag(tmp_path / "in.mcap")
    env = ros_env(client[2])
    first = NodeProcess(name, ["--ros-args", *args], env, tmp_path / "first.log")
    try:
        dumped = _dump_of(client, name, first, tmp_path / "first.log")
    finally:
        assert first.stop(10.0) == 0, (tmp_path / "first.log").read_text()[-2000:]
    flat = _flat(dumped[f"/{name}"]["ros__parameters"])
    # the node shows exactly the table's parameters and rclpy's own ones
    assert set(flat) == {s.name for s in P.node_specs(name) + P.extra_specs(name)}
    assert {"use_sim_time", "start_type_description_service"} <= set(flat)
    assert flat[key] != new, "the edit must change the value"
    _set(dumped[f"/{name}"]["ros__parameters"], key, new)
    f = tmp_path / f"{name}.yaml"
    f.write_text(yaml.dump(dumped, default_flow_style=False))  # as ros2 param dump prints it
    second = NodeProcess(name, ["--ros-args", "--params-file", str(f)], env, tmp_path / "second.log")
    try:
        again = _flat(_dump_of(client, name, second, tmp_path / "second.log")[f"/{name}"]["ros__parameters"])
    finally:
        code = second.stop(10.0)
    log = (tmp_path / "second.log").read_text()
    assert code == 0, log[-2000:]
    assert again[key] == new
    assert again == {**flat, key: new}  # every other value came back as dumped


@pytest.mark.parametrize("override", ["start_type_description_service:=false", "use_sim_time:=true"])
def test_rclpy_parameters_pass_the_override_check(client, tmp_path, override):
    """``-p start_type_description_service:=false`` (listed by ``ros2 param list``) is accepted, and applied."""
    from susp_ros.rosenv import NodeProcess, ros_env

    p = NodeProcess("iso_metrics", ["--ros-args", "-p", override], ros_env(client[2]), tmp_path / "n.log")
    try:
        flat = _flat(_dump(client, "iso_metrics")["/iso_metrics"]["ros__parameters"])
    finally:
        code = p.stop(10.0)
    assert code == 0, (tmp_path / "n.log").read_text()[-2000:]
    key, text = override.split(":=")
    assert flat[key] is (text == "true")


def test_rclpy_parameter_names_are_rclpys():
    """The table's rclpy rows are the names rclpy's own modules declare (time_source, type_description_service)."""
    from rclpy.time_source import USE_SIM_TIME_NAME
    from rclpy.type_description_service import START_TYPE_DESCRIPTION_SERVICE_PARAM

    rows = {s.name: s for s in P.table() if s.declared_by == "rclpy"}
    assert set(rows) == {USE_SIM_TIME_NAME, START_TYPE_DESCRIPTION_SERVICE_PARAM}
    assert rows[START_TYPE_DESCRIPTION_SERVICE_PARAM].read_only
    assert all(set(s.nodes) == set(P.NODES) for s in rows.values())


def test_override_numbers_are_read_as_rcl_reads_them(client, tmp_path):
    """``-p vehicle.kt:=2e5``: rcl takes 2e5 as a double (YAML 1.2), so the start-up check must too."""
    from susp_ros.rosenv import NodeProcess, ros_env

    p = NodeProcess("plant", ["--ros-args", "-p", "vehicle.kt:=2e5"], ros_env(client[2]), tmp_path / "n.log")
    try:
        flat = _flat(_dump(client, "plant")["/plant"]["ros__parameters"])
    finally:
        code = p.stop(10.0)
    assert code == 0, (tmp_path / "n.log").read_text()[-2000:]
    assert flat["vehicle.kt"] == 200000.0
