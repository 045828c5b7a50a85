"""Start the susp_ros node graph on a ROS 2 Jazzy install.

    ros2 launch susp_ros sim.launch.py design:=paper_ga_active record:=true

Arguments: ``design`` (stem of config/design_<name>.yaml, default
paper_ga_passive; the file also sets the plant's mode), ``record``
(true: also start the MCAP recorder), ``bag_dir`` (recorder output), ``law`` (the
controller's law: lqr, skyhook, groundhook, hybrid, semi_skyhook; its parameters are
``<law>.<name>`` parameters of the controller, docs/core.md), ``namespace``
(e.g. /g0: every node, topic, service and the action in that namespace, the graph's
clock on <namespace>/clock, so that several graphs share one ROS domain), ``view``
(true: also start car_view, the car as markers on car_markers for RViz / Foxglove).
Then run an episode with the plant's action, e.g.
``ros2 action send_goal /run_episode susp_interfaces/action/RunEpisode "{episode_id: 1, duration: 10.0}" --feedback``.

Bad arguments stop the launch before any node starts, with one line naming the argument and its
valid values (``check_arguments``, run first as an ``OpaqueFunction``), e.g. ``design:=paper_ga_activ``
or ``law:=nonsense``.

Discovery: unless already set, every node applies ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
and (Fast DDS) ``FASTRTPS_DEFAULT_PROFILES_FILE`` = config/fastdds_discovery.xml itself
before rclpy starts (``susp_ros.rosenv.discovery_defaults``), so nothing is set here.
"""
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from susp_ros.topics import GRAPH_NODES, RECORDED_TOPICS, TOPIC_CLOCK

NODES = GRAPH_NODES


CONFIG_FILES = ("vehicle.yaml", "road_paper.yaml", "lqr.yaml", "sim.yaml")
BOOLEANS = ("true", "false", "1", "0")  # what IfCondition accepts (any case)


def _config(*parts):
    return PathJoinSubstitution([FindPackageShare("susp_ros"), "config", *parts])


def check_arguments(args, config_dir):
    """Raise ValueError, one line naming the first bad argument and its valid values, if ``args`` (the launch
    configurations, name -> text) cannot start the graph; ``config_dir`` holds the installed design files."""
    from susp_ros.core.control import LAWS
    from susp_ros.errors import ConfigError
    from susp_ros.rosenv import normalize_namespace

    designs = sorted(p.name[len("design_"):-len(".yaml")] for p in Path(config_dir).glob("design_*.yaml"))
    valid = {"design": (designs, "config/design_<name>.yaml"), "law": (list(LAWS), "the controller's laws"),
             "record": (list(BOOLEANS), ""), "view": (list(BOOLEANS), "")}
    for name, (values, where) in valid.items():
        value = args.get(name, "")
        text = value.strip().lower() if name in ("record", "view") else value
        if text not in values:
            raise ValueError(f"launch argument {name}:={value!r} is not valid; valid values: "
                             f"{', '.join(values)}" + (f" ({where})" if where else ""))
    try:
        normalize_namespace(args.get("namespace", ""))
    except ConfigError as exc:
        raise ValueError(f"launch argument namespace:={args.get('namespace')!r}: {exc}") from None


def _check(context):
    check_arguments(context.launch_configurations, _config().perform(context))
    return []


def generate_launch_description():
    design = LaunchConfiguration("design")
    # a parameter file given as a list of substitutions is their concatenation (launch_ros
    # ParameterFile); PathJoinSubstitution takes only str / Substitution items on Jazzy's launch 3.4
    params = [_config(f) for f in CONFIG_FILES] + [[_config(), "/design_", design, ".yaml"]]
    own = {"controller": [{"law": LaunchConfiguration("law")}]}
    ns = LaunchConfiguration("namespace")
    # rclpy's time source subscribes to the absolute /clock: "clock" resolves in the node's namespace
    clock = [(TOPIC_CLOCK, TOPIC_CLOCK.lstrip("/"))]
    nodes = [Node(package="susp_ros", executable=n, name=n, namespace=ns, parameters=params + own.get(n, []),
                  output="screen", remappings=clock) for n in NODES]
    recorder = Node(package="susp_ros", executable="recorder", name="recorder", namespace=ns, output="screen",
                    remappings=[(t, t[1:]) for t in RECORDED_TOPICS],
                    parameters=[{"use_sim_time": True, "output_dir": LaunchConfiguration("bag_dir")}],
                    condition=IfCondition(LaunchConfiguration("record")))
    view = Node(package="susp_ros", executable="car_view", name="car_view", namespace=ns, parameters=params,
                output="screen", remappings=clock, condition=IfCondition(LaunchConfiguration("view")))
    return LaunchDescription([
        DeclareLaunchArgument("design", default_value="paper_ga_passive",
                              description="config/design_<name>.yaml: paper_ga_passive, paper_ga_active, "
                                          "paper_sa_passive, paper_sa_active"),
        DeclareLaunchArgument("record", default_value="false", description="also record MCAP bags"),
        DeclareLaunchArgument("law", default_value="lqr", description="controller law: lqr, skyhook, groundhook, "
                                                                      "hybrid, semi_skyhook"),
        DeclareLaunchArgument("bag_dir", default_value="bags", description="recorder output directory"),
        DeclareLaunchArgument("namespace", default_value="", description="ROS namespace of the graph, e.g. /g0"),
        DeclareLaunchArgument("view", default_value="false",
                              description="also start car_view (markers on car_markers for RViz / Foxglove)"),
        OpaqueFunction(function=_check),  # before any node: a bad argument ends the launch here
        *nodes,
        recorder,
        view,
    ])
