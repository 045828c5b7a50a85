"""The lockstep messages' bytes (``susp_ros.nodes.wire``) against rclpy's own serialisation, both ways.

Oracle: ``rclpy.serialization`` (the rosidl type support the nodes publish and take with): bytes written
here deserialise to the message the typed path builds, field for field, and bytes rclpy serialises read
back to that message's values, on the fast path and on the fallback (another frame id).
"""
from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from susp_interfaces.msg import ActuatorCommand, EpisodeResult, RoadInput, VehicleState

from susp_ros.core.model import OUTPUT_NAMES
from susp_ros.nodes import wire
from susp_ros.nodes.convert import stamp, state_msg
from tests.waiting import spin_for, wait_until

FIELDS = [f for f in VehicleState.get_fields_and_field_types() if f != "header"]


def _same(msg: object, ref: object, fields: list[str]) -> None:
    assert msg.header.stamp == ref.header.stamp and msg.header.frame_id == ref.header.frame_id  # type: ignore[attr-defined]
    for f in fields:
        a, b = np.asarray(getattr(msg, f)), np.asarray(getattr(ref, f))
        assert a.shape == b.shape and np.array_equal(a, b), f


@pytest.mark.parametrize("seed,element_force", [(0, True), (1, False), (2, True)])
def test_state_bytes_are_the_typed_state(seed: int, element_force: bool) -> None:
    rng = np.random.default_rng(seed)
    y, x = rng.standard_normal(len(OUTPUT_NAMES)) * 10.0 ** rng.integers(-6, 4), rng.standard_normal(16)
    fe = rng.standard_normal(4) * 1e3 if element_force else None
    episode, step, t = int(rng.integers(0, 2**32)), int(rng.integers(0, 2**40)), float(rng.uniform(0, 1e4))
    data = wire.StateWriter()(episode, step, t, y, x, fe)
    ref = state_msg(episode, step, t, y, x, fe)
    assert len(data) == len(serialize_message(ref)) == wire.STATE.size
    _same(deserialize_message(data, VehicleState), ref, FIELDS)
    rec = wire.STATE.read(serialize_message(ref))  # rclpy's bytes, read here
    assert (int(rec["sec"]), int(rec["nanosec"])) == (ref.header.stamp.sec, ref.header.stamp.nanosec)
    for f in FIELDS:
        assert np.array_equal(np.asarray(rec[f]), np.asarray(getattr(ref, f))), f


def test_a_writer_refills_one_buffer_without_leaking_the_last_state() -> None:
    w, rng = wire.StateWriter(), np.random.default_rng(3)
    y1, y2, x = rng.standard_normal(len(OUTPUT_NAMES)), rng.standard_normal(len(OUTPUT_NAMES)), rng.standard_normal(16)
    first = w(1, 1, 0.001, y1, x, np.ones(4))
    second = w(1, 2, 0.002, y2, x)  # no element forces: zero, not the last state's
    _same(deserialize_message(first, VehicleState), state_msg(1, 1, 0.001, y1, x, np.ones(4)), FIELDS)
    _same(deserialize_message(second, VehicleState), state_msg(1, 2, 0.002, y2, x), FIELDS)


def test_command_answers_the_state_it_was_given() -> None:
    state = wire.STATE.read(wire.StateWriter()(7, 123, 0.123, np.zeros(len(OUTPUT_NAMES)), np.zeros(16)))
    data = wire.CommandWriter()(state, np.array([1.5, -2.0, 3e3, -4e-3]), True)
    ref = ActuatorCommand(episode_id=7, step=123, force=[1.5, -2.0, 3e3, -4e-3], saturated=True)
    ref.header.stamp, ref.header.frame_id = stamp(0.123), "base_link"
    _same(deserialize_message(data, ActuatorCommand), ref, ["episode_id", "step", "force", "saturated"])
    assert wire.command(serialize_message(ref)) == (7, 123, pytest.approx([1.5, -2.0, 3e3, -4e-3], abs=0))


def test_other_layouts_are_read_through_rclpy() -> None:
    """A command published by hand (empty frame id) or a road sample with another frame: the fallback."""
    cmd = ActuatorCommand(episode_id=2, step=9, force=[1.0, 2.0, 3.0, 4.0])  # frame_id ""
    data = serialize_message(cmd)
    assert len(data) != wire.COMMAND.size
    episode, step, force = wire.command(data)
    assert (episode, step) == (2, 9) and np.array_equal(force, [1.0, 2.0, 3.0, 4.0])
    road = RoadInput(episode_id=4, step=5, elevation=[0.1, 0.2, 0.3, 0.4], rate=[1.0, 2.0, 3.0, 4.0])
    for frame in ("road", "somewhere_else"):
        road.header.frame_id = frame
        episode, step, q = wire.road_sample(serialize_message(road))
        assert (episode, step) == (4, 5) and np.array_equal(q, [0.1, 0.2, 0.3, 0.4])


def test_a_message_with_variable_fields_has_no_fixed_layout() -> None:
    with pytest.raises(TypeError, match="not a fixed-size primitive field"):
        wire.Layout(EpisodeResult)


@pytest.mark.parametrize("seed", [0, 1])
def test_road_bytes_are_the_typed_road_sample(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q, qd = rng.standard_normal(4) * 0.01, rng.standard_normal(4)
    episode, step, t = int(rng.integers(0, 2**32)), int(rng.integers(0, 2**40)), float(rng.uniform(0, 1e4))
    ref = RoadInput(episode_id=episode, step=step, elevation=q.tolist(), rate=qd.tolist())
    ref.header.stamp, ref.header.frame_id = stamp(t), "road"
    data = wire.RoadWriter()(episode, step, t, q, qd)
    assert len(data) == len(serialize_message(ref)) == wire.ROAD.size  # (rclpy leaves its padding unset)
    _same(deserialize_message(data, RoadInput), ref, ["episode_id", "step", "elevation", "rate"])
    got = wire.road_sample(data)
    assert got[:2] == (episode, step) and np.array_equal(got[2], q)


def test_the_controllers_view_of_a_state_and_its_answer() -> None:
    """control_view on the plant's bytes and on rclpy's (a big step and episode: unsigned, 32 / 64 bit)."""
    rng = np.random.default_rng(5)
    y, x, f = rng.standard_normal(len(OUTPUT_NAMES)), rng.standard_normal(16), rng.standard_normal(4) * 1e3
    y[[OUTPUT_NAMES.index(f"force_{i}") for i in range(1, 5)]] = f
    episode, step, t = 2**32 - 1, 2**63 + 5, 12345.678901234
    ref = state_msg(episode, step, t, y, x)
    for data in (wire.StateWriter()(episode, step, t, y, x), serialize_message(ref)):
        head, xv, fv = wire.control_view(data)
        assert head == (ref.header.stamp.sec, ref.header.stamp.nanosec, episode, step)
        assert np.array_equal(xv, x) and np.array_equal(fv, ref.actuator_force)
        answer = wire.CommandWriter().answer(head, np.array([1.0, -2.0, 3.0, -4.0]), False)
        cmd = deserialize_message(answer, ActuatorCommand)
        assert (cmd.header.stamp, cmd.episode_id, cmd.step) == (ref.header.stamp, episode, step)
        assert list(cmd.force) == [1.0, -2.0, 3.0, -4.0] and cmd.saturated is False
    other = VehicleState(episode_id=3, step=4, x=x.tolist())  # frame_id "": the fallback
    head, xv, _ = wire.control_view(serialize_message(other))
    assert head == (0, 0, 3, 4) and np.array_equal(xv, x)


def test_packing_needs_the_layouts_order() -> None:
    with pytest.raises(ValueError, match="not in the layout's order"):
        wire.COMMAND.packing("step", "episode_id")


def test_padded_bytes_fit_and_longer_do_not() -> None:
    data = serialize_message(ActuatorCommand(episode_id=1, step=2, header=VehicleState().header.__class__(
        frame_id="base_link")))
    assert len(data) == wire.COMMAND.size == 77
    assert wire.COMMAND.fits(data) and wire.COMMAND.fits(data + b"\0\0\0")
    assert not wire.COMMAND.fits(data + b"\0\0\0\0") and not wire.COMMAND.fits(data[:-1])


_PUBLISHER = textwrap.dedent("""
    import sys, time
    import numpy as np, rclpy
    from susp_interfaces.msg import ActuatorCommand
    from susp_ros.nodes import wire
    from susp_ros.nodes.qos import lockstep_qos
    rclpy.init()
    node = rclpy.create_node("wire_test_publisher")
    pub = node.create_publisher(ActuatorCommand, "wire_test/command", lockstep_qos())
    data = wire.CommandWriter().answer((1, 2, 3, 4), np.array([1.0, 2.0, 3.0, 4.0]), True)
    while not pub.get_subscription_count():
        time.sleep(0.01)
    for _ in range(5):
        pub.publish(data)
    sys.stdin.read()
""")


def test_a_command_from_another_process_takes_the_fast_path() -> None:
    """The bytes a subscription takes from another process (padded by Fast DDS) are read without rclpy:
    the plant's take of every command (the fallback would deserialise a Python message per step)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("wire_test_subscriber", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    got: list[bytes] = []
    from susp_ros.nodes.qos import lockstep_qos

    node.create_subscription(ActuatorCommand, "wire_test/command", got.append, lockstep_qos(), raw=True)
    child = subprocess.Popen([sys.executable, "-c", _PUBLISHER], stdin=subprocess.PIPE)
    try:
        wait_until(lambda: len(got) == 5 or child.poll() is not None, 60.0, "5 commands from the publisher",
                   step=lambda: executor.spin_once(timeout_sec=0.05))
        spin_for(0.2, lambda: executor.spin_once(timeout_sec=0.05))
    finally:
        assert child.stdin is not None
        child.stdin.close()
        child.wait(timeout=30)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert len(got) == 5
    assert all(wire.COMMAND.fits(g) for g in got), {len(g) for g in got}
    assert wire.command(got[0])[:2] == (3, 4)
