cmake_minimum_required(VERSION 3.8)
project(payload_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/PayloadState.msg"
  "msg/RelativeMeasurement.msg"
  "msg/LinkSetpoint.msg"
  "msg/DroneCommand.msg"
  "msg/SimStatus.msg"
  "msg/RejectCount.msg"
  "msg/PayloadRadio.msg"
  "msg/NodeTiming.msg"
  "msg/CommandStatus.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
