cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# Wheel gap: tf2_msgs is not published on PyPI, and /tf_static needs tf2_msgs/msg/TFMessage.
# This package carries the upstream definition of TFMessage unchanged (same RIHS01 type hash,
# checked by tests/test_interfaces.py), so it interoperates with any ROS 2 Jazzy tool.
# On a machine that has the real tf2_msgs, skip it: colcon build --packages-skip tf2_msgs.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
