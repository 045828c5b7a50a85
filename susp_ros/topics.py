"""The names of the graph's nodes, topics, action and services, and the types of its topics: the one place.

No ROS import here: the nodes, the bag package, :mod:`susp_ros.graph`, the
commands and ``launch/sim.launch.py`` all read these names.

Names are relative: they resolve in the node's namespace, so that a graph
started with ``--ros-args -r __ns:=/g0`` has /g0/plant, /g0/vehicle_state,
/g0/run_episode and several graphs run side by side in one domain.  /clock is
the exception: rclpy's TimeSource (use_sim_time) subscribes to the absolute
"/clock", so a namespaced graph remaps it for every node
(``-r /clock:=/g0/clock``, :func:`susp_ros.rosenv.namespace_args`).  Bags and
the recorder use the absolute names (:func:`absolute`), which a namespaced
graph remaps into its namespace.
"""
from __future__ import annotations

__all__ = [
    "TOPIC_CLOCK", "TOPIC_ROAD", "TOPIC_STATE", "TOPIC_COMMAND", "TOPIC_PROGRESS", "TOPIC_RESULT",
    "TOPIC_OPT_PROGRESS", "TOPIC_OPT_BEST", "EPISODE_ACTION", "reset_service_name", "absolute", "TOPIC_TYPES",
    "RECORDED_TOPICS", "GRAPH_NODES", "TOPIC_MARKERS", "VIEW_NODE", "NODE_INTERFACES", "node_interfaces",
    "CAR_FRAME", "ROAD_FRAME",
]

#: the nodes of the episode graph, in start order (``susp sim``, ``launch/sim.launch.py``)
GRAPH_NODES: tuple[str, ...] = ("road_profile", "plant", "controller", "iso_metrics")

#: the one absolute name of the graph: rclpy's TimeSource (use_sim_time) subscribes to it
TOPIC_CLOCK = "/clock"
TOPIC_ROAD = "road_input"
TOPIC_STATE = "vehicle_state"
TOPIC_COMMAND = "actuator_command"
TOPIC_PROGRESS = "iso_metrics/progress"
TOPIC_RESULT = "episode_result"
TOPIC_OPT_PROGRESS = "optimizer/progress"
TOPIC_OPT_BEST = "optimizer/best"
#: the car_view node's markers (visualization_msgs/MarkerArray); the node is not part of the episode graph
TOPIC_MARKERS = "car_markers"
VIEW_NODE = "car_view"
#: the plant's episode action
EPISODE_ACTION = "run_episode"
#: the header frame of the states, commands and results (the car's body), and of the road samples
CAR_FRAME = "base_link"
ROAD_FRAME = "road"


def reset_service_name(node_name: str) -> str:
    """Service through which the plant resets node ``node_name`` for an episode (in the plant's namespace)."""
    return f"{node_name}/reset_episode"


def absolute(name: str) -> str:
    """``"vehicle_state"`` -> ``"/vehicle_state"``: the name in the root namespace (as bags store it)."""
    return name if name.startswith("/") else "/" + name


#: every topic of an episode (absolute name) with its message type
TOPIC_TYPES: dict[str, str] = {
    absolute(TOPIC_CLOCK): "rosgraph_msgs/msg/Clock",
    absolute(TOPIC_ROAD): "susp_interfaces/msg/RoadInput",
    absolute(TOPIC_STATE): "susp_interfaces/msg/VehicleState",
    absolute(TOPIC_COMMAND): "susp_interfaces/msg/ActuatorCommand",
    absolute(TOPIC_PROGRESS): "susp_interfaces/msg/EpisodeProgress",
    absolute(TOPIC_RESULT): "susp_interfaces/msg/EpisodeResult",
    absolute(TOPIC_OPT_PROGRESS): "susp_interfaces/msg/OptimizerProgress",
    absolute(TOPIC_MARKERS): "visualization_msgs/msg/MarkerArray",
}

#: the topics a recorder records by default (``susp sim --record``, ``record:=true`` in the launch file);
#: ``/car_markers`` has a publisher only when the car_view node runs (``--view``, ``view:=true``), and a
#: bag gets a topic only with its first message
RECORDED_TOPICS: tuple[str, ...] = tuple(absolute(t) for t in (
    TOPIC_CLOCK, TOPIC_ROAD, TOPIC_STATE, TOPIC_COMMAND, TOPIC_PROGRESS, TOPIC_RESULT, TOPIC_MARKERS))

_RESET = "susp_interfaces/srv/ResetEpisode"

#: what each executable's node publishes, subscribes to, serves and calls: ``kind -> (name [type], ...)``,
#: names relative as the node uses them (the ``-h`` text of every executable; a test compares the running
#: nodes' graph with it); ``<...>`` marks a name that a parameter or the bag gives
NODE_INTERFACES: dict[str, dict[str, tuple[tuple[str, str], ...]]] = {
    "road_profile": {
        "publishes": ((TOPIC_ROAD, TOPIC_TYPES["/" + TOPIC_ROAD]),),
        "subscribes": ((TOPIC_CLOCK, TOPIC_TYPES[TOPIC_CLOCK]),),
        "serves": ((reset_service_name("road_profile"), _RESET),),
    },
    "plant": {
        "publishes": ((TOPIC_CLOCK, TOPIC_TYPES[TOPIC_CLOCK]), (TOPIC_STATE, TOPIC_TYPES["/" + TOPIC_STATE])),
        "subscribes": ((TOPIC_ROAD, TOPIC_TYPES["/" + TOPIC_ROAD]),
                       (TOPIC_COMMAND, TOPIC_TYPES["/" + TOPIC_COMMAND]),
                       (TOPIC_RESULT, TOPIC_TYPES["/" + TOPIC_RESULT])),
        "action server": ((EPISODE_ACTION, "susp_interfaces/action/RunEpisode"),),
        "calls": ((reset_service_name("<each of reset_nodes>"), _RESET),),
    },
    "controller": {
        "publishes": ((TOPIC_COMMAND, TOPIC_TYPES["/" + TOPIC_COMMAND]),),
        "subscribes": ((TOPIC_STATE, TOPIC_TYPES["/" + TOPIC_STATE]),),
        "serves": ((reset_service_name("controller"), _RESET),),
    },
    "iso_metrics": {
        "publishes": ((TOPIC_PROGRESS, TOPIC_TYPES["/" + TOPIC_PROGRESS]),
                      (TOPIC_RESULT, TOPIC_TYPES["/" + TOPIC_RESULT])),
        "subscribes": ((TOPIC_STATE, TOPIC_TYPES["/" + TOPIC_STATE]),),
        "serves": ((reset_service_name("iso_metrics"), _RESET),),
    },
    "evaluator": {
        "action server": (("<node>/evaluate", "susp_interfaces/action/EvaluateDesigns"),),
    },
    "optimizer": {
        "publishes": ((TOPIC_OPT_PROGRESS, TOPIC_TYPES["/" + TOPIC_OPT_PROGRESS]),
                      (TOPIC_OPT_BEST, TOPIC_TYPES["/" + TOPIC_RESULT])),
        "action client": (("<each of evaluators>/evaluate", "susp_interfaces/action/EvaluateDesigns"),
                          (f"<each of graphs>/{EPISODE_ACTION}", "susp_interfaces/action/RunEpisode")),
    },
    "recorder": {"subscribes": (("<each of topics>", "<its type>"),)},
    "player": {"publishes": (("<each topic of the bag>", "<its type>"),
                             (TOPIC_CLOCK + " (clock > 0)", TOPIC_TYPES[TOPIC_CLOCK]))},
    VIEW_NODE: {
        "publishes": ((TOPIC_MARKERS, TOPIC_TYPES[absolute(TOPIC_MARKERS)]),
                      ("/tf (where tf2_msgs is installed)", "tf2_msgs/msg/TFMessage")),
        "subscribes": ((TOPIC_STATE, TOPIC_TYPES["/" + TOPIC_STATE]), (TOPIC_ROAD, TOPIC_TYPES["/" + TOPIC_ROAD])),
    },
}


def node_interfaces(node: str) -> dict[str, list[str]]:
    """``kind -> ["/name [type]", ...]`` of ``node`` (:data:`NODE_INTERFACES`; empty for an unknown node)."""
    return {kind: [f"{absolute(n) if not n.startswith('<') else n}  [{t}]" for n, t in items]
            for kind, items in NODE_INTERFACES.get(node, {}).items()}
