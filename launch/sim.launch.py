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

Discovery: unless already set, every node applies ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
and (Fast DDS) ``FASTRTPS_DEFAULT_PROFILES_FILE`` = config/fastdds_discovery.xml itself
before rclpy starts (``susp_ros.rosenv.discovery_defaults``), so nothing is set here.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from susp_ros.topics import GRAPH_NODES, RECORDED_TOPICS, TOPIC_CLOCK

NODES = GRAPH_NODES


CONFIG_FILES = ("vehicle.yaml", "road_paper.yaml", "lqr.yaml", "sim.yaml")


def _config(*parts):
    return PathJoinSubstitution([FindPackageShare("susp_ros"), "config", *parts])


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
        *nodes,
        recorder,
        view,
    ])
