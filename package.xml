<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>susp_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 simulation and design optimisation of passenger-car suspensions: an 8-DOF full-car model, passive and LQR active suspension, ISO 2631-1 ride-comfort metrics, GA/SA design optimisation, MCAP trial recording and playback.</description>
  <maintainer email="maintainers@susp-ros.org">susp_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>susp_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>rosgraph_msgs</depend>
  <depend>rcl_interfaces</depend>
  <depend>action_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>visualization_msgs</depend>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosdep keys (ros/rosdistro rosdep/python.yaml): python-control-pip installs
       `control` with pip, mcap-ros2-support installs `mcap-ros2-support` (and `mcap`)
       with pip. pymoo has no rosdep key: install it with pip (docs/colcon.md). -->
  <exec_depend>python-control-pip</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <!-- car_view publishes /tf where tf2_msgs is importable (every ROS install; no PyPI wheel) -->
  <exec_depend>tf2_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
