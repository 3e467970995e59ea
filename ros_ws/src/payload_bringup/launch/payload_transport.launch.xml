<?xml version="1.0"?>
<!--
  The graph of `./fly` (graph mode) as a ROS 2 launch file: the recorder, the payload
  controller, four drone agents in /drone_1 .. /drone_4 and the simulator, with the same
  parameters as ./fly passes them (tests/test_launch_file.py reads this file and checks it
  against what ./fly starts: executables, namespaces, parameters, remappings).

    ros2 launch payload_bringup payload_transport.launch.xml bag:=bags/my_flight
    ros2 launch payload_bringup payload_transport.launch.xml bag:=bags/b2 controller:=paper \
        duration:=20.0 params_file:=my_params.yaml

  `./fly` writes the resolved parameters (its own overlays included) into one file; here
  `params_file` is that file (default: the installed payload_transport.yaml), and
  `controller` and `duration` are passed on as -p overrides. The recorder writes the MCAP
  bag `bag` (a folder that must not exist); analyse it with `./fly analyze BAG`.
-->
<launch>
  <arg name="params_file" default="$(find-pkg-share payload_bringup)/config/payload_transport.yaml"
       description="ROS 2 parameter file read by every node (payload_common/params.py)"/>
  <arg name="controller" default="tracking" description="controller configuration: paper | tracking"/>
  <arg name="duration" default="60.0" description="flight duration [s] of sim time (duration_s)"/>
  <arg name="bag" description="rosbag2 MCAP folder the recorder writes (must not exist)"/>

  <node pkg="payload_bringup" exec="recorder_node" output="screen">
    <param name="use_sim_time" value="true"/>
    <param name="bag_path" value="$(var bag)"/>
    <param name="topics" value-sep="," value="/clock:rosgraph_msgs/msg/Clock,/tf_static:tf2_msgs/msg/TFMessage,/tf:tf2_msgs/msg/TFMessage,/viz/scene:visualization_msgs/msg/MarkerArray,/sim/status:payload_msgs/msg/SimStatus,/sim/payload/odom:nav_msgs/msg/Odometry,/payload/state:payload_msgs/msg/PayloadState,/payload/reference:geometry_msgs/msg/PoseStamped,/payload_controller/rejected:payload_msgs/msg/RejectCount,/payload_sim/rejected:payload_msgs/msg/RejectCount,/sim/command_status:payload_msgs/msg/CommandStatus,/payload_sim/timing:payload_msgs/msg/NodeTiming,/payload_controller/timing:payload_msgs/msg/NodeTiming,/sim/drone_1/odom:nav_msgs/msg/Odometry,/sim/drone_1/applied:payload_msgs/msg/DroneCommand,/drone_1/relative_measurement:payload_msgs/msg/RelativeMeasurement,/drone_1/imu:sensor_msgs/msg/Imu,/drone_1/radio:payload_msgs/msg/PayloadRadio,/drone_1/cmd:payload_msgs/msg/DroneCommand,/drone_1/drone_agent/rejected:payload_msgs/msg/RejectCount,/drone_1/drone_agent/timing:payload_msgs/msg/NodeTiming,/sim/drone_2/odom:nav_msgs/msg/Odometry,/sim/drone_2/applied:payload_msgs/msg/DroneCommand,/drone_2/relative_measurement:payload_msgs/msg/RelativeMeasurement,/drone_2/imu:sensor_msgs/msg/Imu,/drone_2/radio:payload_msgs/msg/PayloadRadio,/drone_2/cmd:payload_msgs/msg/DroneCommand,/drone_2/drone_agent/rejected:payload_msgs/msg/RejectCount,/drone_2/drone_agent/timing:payload_msgs/msg/NodeTiming,/sim/drone_3/odom:nav_msgs/msg/Odometry,/sim/drone_3/applied:payload_msgs/msg/DroneCommand,/drone_3/relative_measurement:payload_msgs/msg/RelativeMeasurement,/drone_3/imu:sensor_msgs/msg/Imu,/drone_3/radio:payload_msgs/msg/PayloadRadio,/drone_3/cmd:payload_msgs/msg/DroneCommand,/drone_3/drone_agent/rejected:payload_msgs/msg/RejectCount,/drone_3/drone_agent/timing:payload_msgs/msg/NodeTiming,/sim/drone_4/odom:nav_msgs/msg/Odometry,/sim/drone_4/applied:payload_msgs/msg/DroneCommand,/drone_4/relative_measurement:payload_msgs/msg/RelativeMeasurement,/drone_4/imu:sensor_msgs/msg/Imu,/drone_4/radio:payload_msgs/msg/PayloadRadio,/drone_4/cmd:payload_msgs/msg/DroneCommand,/drone_4/drone_agent/rejected:payload_msgs/msg/RejectCount,/drone_4/drone_agent/timing:payload_msgs/msg/NodeTiming"/>
    <param name="timing" value="lockstep"/>
  </node>

  <node pkg="payload_controller" exec="payload_controller_node" output="screen">
    <param from="$(var params_file)"/>
    <param name="use_sim_time" value="true"/>
    <param name="wait_extra_subscribers" value="1"/>
    <param name="controller" value="$(var controller)"/>
  </node>

  <node pkg="drone_agent" exec="drone_agent_node" namespace="/drone_1" output="screen">
    <param from="$(var params_file)"/>
    <param name="use_sim_time" value="true"/>
    <param name="wait_extra_subscribers" value="1"/>
    <param name="drone_index" value="1"/>
    <param name="controller" value="$(var controller)"/>
  </node>

  <node pkg="drone_agent" exec="drone_agent_node" namespace="/drone_2" output="screen">
    <param from="$(var params_file)"/>
    <param name="use_sim_time" value="true"/>
    <param name="wait_extra_subscribers" value="1"/>
    <param name="drone_index" value="2"/>
    <param name="controller" value="$(var controller)"/>
  </node>

  <node pkg="drone_agent" exec="drone_agent_node" namespace="/drone_3" output="screen">
    <param from="$(var params_file)"/>
    <param name="use_sim_time" value="true"/>
    <param name="wait_extra_subscribers" value="1"/>
    <param name="drone_index" value="3"/>
    <param name="controller" value="$(var controller)"/>
  </node>

  <node pkg="drone_agent" exec="drone_agent_node" namespace="/drone_4" output="screen">
    <param from="$(var params_file)"/>
    <param name="use_sim_time" value="true"/>
    <param name="wait_extra_subscribers" value="1"/>
    <param name="drone_index" value="4"/>
    <param name="controller" value="$(var controller)"/>
  </node>

  <node pkg="payload_sim" exec="payload_sim_node" output="screen">
    <param from="$(var params_file)"/>
    <param name="sim.wait_extra_subscribers" value="1"/>
    <param name="controller" value="$(var controller)"/>
    <param name="duration_s" value="$(var duration)"/>
  </node>
</launch>
