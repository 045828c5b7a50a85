"""Pure parts of the bag package: schema text, stamps from CDR, QoS YAML, per-episode routing, writer checks."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from susp_interfaces.msg import EpisodeResult, VehicleState

from susp_ros.bag import BagError, BagReader, BagWriter, message_definition, type_hash
from susp_ros.bag.definitions import DELIMITER, share_directories
from susp_ros.bag.episodes import ChannelSpec, EpisodeBags, SingleBag
from susp_ros.bag.process import recorder_args
from susp_ros.bag.typesupport import import_message_type, playback_qos, qos_from_yaml, qos_to_yaml, stamp_reader

EPISODE_TYPES = ["rosgraph_msgs/msg/Clock", "susp_interfaces/msg/RoadInput", "susp_interfaces/msg/VehicleState",
                 "susp_interfaces/msg/ActuatorCommand", "susp_interfaces/msg/EpisodeProgress",
                 "susp_interfaces/msg/EpisodeResult", "susp_interfaces/msg/OptimizerProgress"]


def _msg_file(type_name: str) -> str:
    pkg, _, typ = type_name.split("/")
    return (share_directories(pkg)[0] / "msg" / f"{typ}.msg").read_text()


def test_definition_is_rosbag2_concatenation() -> None:
    """Top-level text, then each dependency (sorted, depth first, once) after '='*80 and 'MSG: pkg/Type'."""
    d = message_definition("susp_interfaces/msg/EpisodeResult")
    expected = (_msg_file("susp_interfaces/msg/EpisodeResult")
                + "\n" + DELIMITER + "MSG: std_msgs/Header\n" + _msg_file("std_msgs/msg/Header")
                + "\n" + DELIMITER + "MSG: builtin_interfaces/Time\n" + _msg_file("builtin_interfaces/msg/Time")
                + "\n" + DELIMITER + "MSG: susp_interfaces/CarOptions\n" + _msg_file("susp_interfaces/msg/CarOptions")
                + "\n" + DELIMITER + "MSG: susp_interfaces/Curve\n" + _msg_file("susp_interfaces/msg/Curve")
                + "\n" + DELIMITER + "MSG: susp_interfaces/Design\n" + _msg_file("susp_interfaces/msg/Design"))
    assert d.encoding == "ros2msg"
    assert d.text == expected


@pytest.mark.parametrize("type_name", EPISODE_TYPES)
def test_definitions_parse_and_hash_like_rosbags(type_name: str) -> None:
    d = message_definition(type_name)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(d.text, type_name))
    assert type_hash(type_name) == store.hash_rihs01(type_name)


def test_unknown_type_has_empty_schema() -> None:
    d = message_definition("no_such_pkg/msg/Nothing")
    assert (d.encoding, d.text) == ("", "")
    assert type_hash("no_such_pkg/msg/Nothing") == ""
    with pytest.raises(BagError, match="no_such_pkg"):
        import_message_type("no_such_pkg/msg/Nothing")


@pytest.mark.parametrize("frame", ["", "a", "ab", "abc", "base_link"])
def test_stamp_reader_reads_header_and_episode(frame: str) -> None:
    m = VehicleState(episode_id=4242, step=9)
    m.header.stamp.sec, m.header.stamp.nanosec = 12, 345
    m.header.frame_id = frame
    assert stamp_reader(VehicleState)(serialize_message(m)) == (12_000_000_345, 4242)
    c = Clock()
    c.clock.sec, c.clock.nanosec = 3, 7
    assert stamp_reader(Clock)(serialize_message(c)) == (3_000_000_007, None)
    assert stamp_reader(String)(serialize_message(String(data="x"))) == (None, None)
    assert stamp_reader(VehicleState)(b"\x00\x01") == (None, None)  # malformed: no exception


def test_qos_yaml_round_trip() -> None:
    q = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
    text = qos_to_yaml([q])
    item = yaml.safe_load(text)[0]
    assert item["history"] == "keep_last" and item["reliability"] == "reliable"
    assert item["durability"] == "transient_local" and item["deadline"] == {"sec": 0, "nsec": 0}
    back = qos_from_yaml(text)[0]
    assert (back.reliability, back.durability, back.depth) == (q.reliability, q.durability, 10)
    # rosbag2 <= Humble wrote integers
    old = qos_from_yaml("- history: 3\n  depth: 0\n  reliability: 2\n  durability: 2\n")[0]
    assert old.reliability == ReliabilityPolicy.BEST_EFFORT and old.durability == DurabilityPolicy.VOLATILE
    pq = playback_qos([back])
    assert pq.durability == DurabilityPolicy.TRANSIENT_LOCAL and pq.depth >= 1000
    assert qos_from_yaml("{not: [valid") == []


def _lookup(topic: str) -> ChannelSpec:
    types = {"/vehicle_state": "susp_interfaces/msg/VehicleState", "/clock": "rosgraph_msgs/msg/Clock",
             "/episode_result": "susp_interfaces/msg/EpisodeResult"}
    return ChannelSpec(topic, types[topic])


def test_episode_bags_routing(tmp_path: Path) -> None:
    lines: list[str] = []
    bags = EpisodeBags(tmp_path, _lookup, close_delay=0.5, notify=lines.append)
    state = serialize_message(VehicleState())
    bags.write("/clock", b"c0", 0, None)  # before any episode: kept for the next bag
    bags.write("/vehicle_state", state, 1, 1)
    bags.write("/clock", b"c1", 1, None)
    assert bags.wants_result(1) and not bags.wants_result(99)  # a stale result is ignored
    bags.write("/episode_result", serialize_message(EpisodeResult(episode_id=1)), 2, 1)
    import time
    t = time.monotonic()  # the bags' clock (their last-message times are taken from it)
    bags.finish(1, {"episode_id": "1"}, now=t)
    bags.write("/vehicle_state", state, 3, 2)  # episode 2 starts while 1 is finishing
    bags.write("/vehicle_state", state, 2, 1)  # a late message of episode 1 still lands in its bag
    bags.poll(t + 0.4)
    assert [p.name for p in bags.open_paths()] == ["episode_1.mcap", "episode_2.mcap"]
    assert not bags.due(t + 0.4) and bags.due(t + 60)
    bags._bags[1].last_wall = t + 0.3  # a message of episode 1 0.3 s after its result: a recorder behind
    bags.poll(t + 0.6)  # close_delay after the result, not yet after its last message
    assert [p.name for p in bags.open_paths()] == ["episode_1.mcap", "episode_2.mcap"]
    bags.poll(t + 0.81)
    assert [p.name for p in bags.open_paths()] == ["episode_2.mcap"]
    bags.write("/vehicle_state", state, 4, 1)  # after close: dropped and counted
    assert bags.late == 1
    bags.close_all()
    with BagReader(tmp_path / "episode_1.mcap") as r:
        assert {t: i.message_count for t, i in r.topics.items()} == {"/clock": 2, "/vehicle_state": 2,
                                                                     "/episode_result": 1}
        assert r.trials() == [{"episode_id": 1}]
    with BagReader(tmp_path / "episode_2.mcap") as r:
        assert r.message_count == 1
    again = EpisodeBags(tmp_path, _lookup)
    again.write("/vehicle_state", state, 1, 1)  # never overwrite: a new name
    assert again.open_paths() == [tmp_path / "episode_1_1.mcap"]
    again.close_all()
    assert any("closed" in x for x in lines)
    idle = EpisodeBags(tmp_path / "idle", _lookup, idle_close=5.0)
    idle.write("/vehicle_state", state, 1, 3)  # an episode that never gets its result
    idle.poll(time.monotonic() + 1.0)
    assert len(idle.open_paths()) == 1
    idle.poll(time.monotonic() + 6.0)
    assert idle.open_paths() == []
    with BagReader(tmp_path / "idle" / "episode_3.mcap") as r:
        assert r.message_count == 1


def test_single_bag_keeps_every_trial(tmp_path: Path) -> None:
    sb = SingleBag(tmp_path / "all.mcap", _lookup)
    for e in (1, 2):
        sb.write("/vehicle_state", serialize_message(VehicleState(episode_id=e)), e, e)
        sb.finish(e, {"episode_id": str(e)}, 0.0)
    sb.close_all()
    with BagReader(tmp_path / "all.mcap") as r:
        assert [t["episode_id"] for t in r.trials()] == [1, 2]


def test_writer_refuses_bad_use(tmp_path: Path) -> None:
    p = tmp_path / "x.mcap"
    with BagWriter(p) as w:
        with pytest.raises(BagError, match="was not added"):
            w.write("/nope", b"", 0)
        w.add_topic("/a", "std_msgs/String")  # short type names are normalised
        with pytest.raises(BagError, match="already has type"):
            w.add_topic("/a", "std_msgs/msg/Bool")
        with pytest.raises(BagError, match="must be strings"):
            w.add_metadata("m", {"k": 1})  # type: ignore[dict-item]
    with pytest.raises(BagError, match="already exists"):
        BagWriter(p)
    with pytest.raises(BagError, match="compression"):
        BagWriter(tmp_path / "y.mcap", compression="gzip")
    with BagReader(p) as r:
        assert r.topics["/a"].type_name == "std_msgs/msg/String" and r.message_count == 0


def test_recorder_args() -> None:
    args = recorder_args("out", topics=["/a", "/b:std_msgs/msg/String"], close_delay=0.5,
                         trial_params={"vehicle.m": 1200.0})
    assert args[:3] == ["--ros-args", "-p", "output_dir:=out"]
    assert "topics:=['/a','/b:std_msgs/msg/String']" in args and "close_delay:=0.5" in args
    assert "trial_params:='{\"vehicle.m\": 1200.0}'" in args


@pytest.mark.parametrize("frame", ["", "a", "base_link", "base_link_", "x" * 13])
def test_step_reader_reads_episode_and_step(frame: str) -> None:
    """(episode_id, step) straight from CDR, against rclpy's serializer, whatever the padding before them."""
    from susp_interfaces.msg import ActuatorCommand, RoadInput

    from susp_ros.bag.typesupport import step_reader

    for cls in (VehicleState, RoadInput, ActuatorCommand):
        read = step_reader(cls)
        assert read is not None, cls
        for episode, step in ((0, 0), (7, 1), (4_000_000_000, 2**40 + 3)):
            m = cls(episode_id=episode, step=step)
            m.header.frame_id = frame
            assert read(serialize_message(m)) == (episode, step)
        assert read(b"\x00\x01") is None  # malformed: None, no exception
    assert step_reader(Clock) is None and step_reader(EpisodeResult) is None and step_reader(String) is None


def test_recorder_gap_detection_counts_missing_steps() -> None:
    """Gaps in an episode's steps, also for a topic published every 10th step (a 100 Hz controller)."""
    from susp_ros.bag.typesupport import stamp_reader, step_reader
    from susp_ros.nodes.recorder import _Topic

    t = _Topic("/vehicle_state", "susp_interfaces/msg/VehicleState", VehicleState, stamp_reader(VehicleState),
               step_reader(VehicleState))

    def gap(episode: int, step: int) -> tuple[int, int, int] | None:
        return t.gap(serialize_message(VehicleState(episode_id=episode, step=step)))

    assert [gap(1, k) for k in (0, 1, 2, 3)] == [None] * 4
    assert gap(1, 7) == (1, 3, 7)  # 4, 5, 6 missing
    assert gap(1, 7) is None and gap(1, 5) is None  # a repeat or an old sample is no gap
    assert gap(2, 0) is None and gap(2, 1) is None  # a new episode starts its own sequence
    assert [gap(3, k) for k in (0, 10, 20)] == [None] * 3
    assert gap(3, 50) == (3, 2, 50)  # stride 10: 30 and 40 missing
