"""The shipped Foxglove layout and RViz config name topics, fields and frames that exist (issue 20).

Oracle: the message definitions themselves (the generated classes' field tables) and the names of
:mod:`susp_ros.topics` and of the car_view node's parameters; a typo in a plot path or a topic
would leave a panel empty without any error in Foxglove.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import yaml

from susp_ros.bag.typesupport import import_message_type
from susp_ros.topics import TOPIC_TYPES

CONFIG = Path(__file__).resolve().parent.parent / "config"


def _car_view_default(name: str) -> object:
    from susp_ros.nodes.car_view import SPECS
    return next(s.default for s in SPECS if s.name == name)


def _field_ok(type_name: str, path: str) -> bool:
    """``seat_acceleration`` or ``force[2]`` (nested with dots) is a field of ``type_name`` (index in range)."""
    cls = import_message_type(type_name)
    for part in path.split("."):
        m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part)
        assert m, part
        fields = cls.get_fields_and_field_types()
        if m.group(1) not in fields:
            return False
        kind = fields[m.group(1)]
        if m.group(2) is not None:
            size = re.search(r"\[(\d+)\]$", kind)
            if size is None or int(m.group(2)) >= int(size.group(1)):
                return False
            kind = kind[: size.start()]
        if "/" in kind:
            cls = import_message_type(kind)
    return True


def test_foxglove_layout_panels_name_existing_topics_and_fields() -> None:
    doc = json.loads((CONFIG / "foxglove_layout.json").read_text())
    panels = doc["configById"]
    kinds = {k.split("!")[0] for k in panels}
    assert {"3D", "Plot", "Table"} <= kinds
    three_d = next(v for k, v in panels.items() if k.startswith("3D!"))
    assert three_d["followTf"] == _car_view_default("frame_id")  # the car's frame
    assert three_d["topics"] == {"/car_markers": {"visible": True}}
    assert TOPIC_TYPES["/car_markers"] == "visualization_msgs/msg/MarkerArray"
    plotted = []
    for k, v in panels.items():
        if k.startswith("Plot!"):
            for p in v["paths"]:
                topic, _, field = p["value"].partition(".")
                assert topic in TOPIC_TYPES, p
                assert _field_ok(TOPIC_TYPES[topic], field), p
                plotted.append(p["value"])
        if k.startswith("Table!"):
            assert v["topicPath"] == "/episode_result"
    for want in ("/vehicle_state.seat_acceleration", "/vehicle_state.body_acceleration",
                 *(f"/vehicle_state.suspension_travel[{i}]" for i in range(4)),
                 *(f"/actuator_command.force[{i}]" for i in range(4))):
        assert want in plotted
    # every panel appears once in the mosaic, and the mosaic names no other

    def leaves(node: object) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])  # type: ignore

    assert sorted(leaves(doc["layout"])) == sorted(panels)


def test_rviz_config_shows_the_markers_in_the_car_frame() -> None:
    doc = yaml.safe_load((CONFIG / "car_view.rviz").read_text())
    vm = doc["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == _car_view_default("frame_id")
    markers = [d for d in vm["Displays"] if d["Class"] == "rviz_default_plugins/MarkerArray"]
    assert len(markers) == 1 and markers[0]["Topic"]["Value"] == "/car_markers"
    # the namespaces the node fills
    import numpy as np
    from std_msgs.msg import Header

    from susp_ros.core.params import Vehicle
    from susp_ros.core.scene import SceneGeometry, car_scene, road_profiles
    from susp_ros.nodes.car_view import scene_markers

    v = Vehicle()
    arr = scene_markers(Header(), car_scene(v, np.zeros(16), np.zeros(4), np.zeros(4), 0.0, 20.0), SceneGeometry(),
                        road_profiles(v, np.zeros(1), np.zeros((1, 4)), 0.0, 20.0, 1.0, 1.0))
    assert set(markers[0]["Namespaces"]) == {m.ns for m in arr.markers}
