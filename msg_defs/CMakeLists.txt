cmake_minimum_required(VERSION 3.8)
project(susp_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/RoadInput.msg"
  "msg/ActuatorCommand.msg"
  "msg/VehicleState.msg"
  "msg/Design.msg"
  "msg/Vehicle.msg"
  "msg/Curve.msg"
  "msg/CarOptions.msg"
  "msg/EpisodeResult.msg"
  "msg/EpisodeProgress.msg"
  "msg/OptimizerProgress.msg"
  "srv/ResetEpisode.srv"
  "action/RunEpisode.action"
  "action/EvaluateDesigns.action"
  DEPENDENCIES std_msgs builtin_interfaces
)

# The ros-jazzy PyPI wheels export CMake targets whose include directories
# point at the machine that built them (e.g. /opt/python/cp311-cp311/...).
# CMake's generate step rejects imported targets with non-existent include
# paths, so drop only those entries. On a normal ROS 2 install every path
# exists and this loop changes nothing.
get_directory_property(_susp_imported IMPORTED_TARGETS)
foreach(_tgt IN LISTS _susp_imported)
  get_target_property(_dirs ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_d IN LISTS _dirs)
      if(_d MATCHES "^\\$<" OR EXISTS "${_d}")
        list(APPEND _kept "${_d}")
      endif()
    endforeach()
    set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
