rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 2200000000
  files:
  - duration:
      nanoseconds: 2200000000
    message_count: 12118
    path: reference.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 12118
  relative_file_paths:
  - reference.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 45
    topic_metadata:
      name: /clock
      offered_qos_profiles: []
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 1
    topic_metadata:
      name: /tf_static
      offered_qos_profiles: []
      serialization_format: cdr
      type: tf2_msgs/msg/TFMessage
      type_description_hash: 
        RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087
  - message_count: 45
    topic_metadata:
      name: /tf
      offered_qos_profiles: []
      serialization_format: cdr
      type: tf2_msgs/msg/TFMessage
      type_description_hash: 
        RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087
  - message_count: 90
    topic_metadata:
      name: /viz/scene
      offered_qos_profiles: []
      serialization_format: cdr
      type: visualization_msgs/msg/MarkerArray
      type_description_hash: 
        RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf
  - message_count: 24
    topic_metadata:
      name: /sim/status
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/SimStatus
      type_description_hash: 
        RIHS01_4e9d481cc66432c01a30d653d6c74f4a2328f1b8a7f87ff48c3f756267a108a1
  - message_count: 441
    topic_metadata:
      name: /sim/payload/odom
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 441
    topic_metadata:
      name: /payload/state
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/PayloadState
      type_description_hash: 
        RIHS01_21b7d5e7d61d1c4121d464c1e0c2602082d05f00977cbffde086476fc9ba7458
  - message_count: 441
    topic_metadata:
      name: /payload/reference
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 0
    topic_metadata:
      name: /payload_controller/rejected
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RejectCount
      type_description_hash: 
        RIHS01_1ec4ae92d0a6f657fe59f85d64d80d135ea45ba975560d1a0ecc34165dc04fe6
  - message_count: 0
    topic_metadata:
      name: /payload_sim/rejected
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RejectCount
      type_description_hash: 
        RIHS01_1ec4ae92d0a6f657fe59f85d64d80d135ea45ba975560d1a0ecc34165dc04fe6
  - message_count: 441
    topic_metadata:
      name: /sim/drone_1/odom
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 440
    topic_metadata:
      name: /sim/drone_1/applied
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/DroneCommand
      type_description_hash: 
        RIHS01_e412305dcf7391952f905dddd2568f0277492a246f0f18f59051ad561b84cc5b
  - message_count: 441
    topic_metadata:
      name: /drone_1/relative_measurement
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RelativeMeasurement
      type_description_hash: 
        RIHS01_51d29157bc0f8a3993fb8ac06240fbae42bd365a14e4eb5e53ca5e61c7f59a2d
  - message_count: 441
    topic_metadata:
      name: /drone_1/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 441
    topic_metadata:
      name: /drone_1/link_setpoint
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/LinkSetpoint
      type_description_hash: 
        RIHS01_a0b7fe22679bd6e58ecb8ef327f496c3e2d552446f2d8860625b38e571458549
  - message_count: 441
    topic_metadata:
      name: /drone_1/cmd
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/DroneCommand
      type_description_hash: 
        RIHS01_e412305dcf7391952f905dddd2568f0277492a246f0f18f59051ad561b84cc5b
  - message_count: 0
    topic_metadata:
      name: /drone_1/drone_agent/rejected
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RejectCount
      type_description_hash: 
        RIHS01_1ec4ae92d0a6f657fe59f85d64d80d135ea45ba975560d1a0ecc34165dc04fe6
  - message_count: 441
    topic_metadata:
      name: /sim/drone_2/odom
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 440
    topic_metadata:
      name: /sim/drone_2/applied
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/DroneCommand
      type_description_hash: 
        RIHS01_e412305dcf7391952f905dddd2568f0277492a246f0f18f59051ad561b84cc5b
  - message_count: 441
    topic_metadata:
      name: /drone_2/relative_measurement
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RelativeMeasurement
      type_description_hash: 
        RIHS01_51d29157bc0f8a3993fb8ac06240fbae42bd365a14e4eb5e53ca5e61c7f59a2d
  - message_count: 441
    topic_metadata:
      name: /drone_2/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 441
    topic_metadata:
      name: /drone_2/link_setpoint
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/LinkSetpoint
      type_description_hash: 
        RIHS01_a0b7fe22679bd6e58ecb8ef327f496c3e2d552446f2d8860625b38e571458549
  - message_count: 441
    topic_metadata:
      name: /drone_2/cmd
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/DroneCommand
      type_description_hash: 
        RIHS01_e412305dcf7391952f905dddd2568f0277492a246f0f18f59051ad561b84cc5b
  - message_count: 0
    topic_metadata:
      name: /drone_2/drone_agent/rejected
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RejectCount
      type_description_hash: 
        RIHS01_1ec4ae92d0a6f657fe59f85d64d80d135ea45ba975560d1a0ecc34165dc04fe6
  - message_count: 441
    topic_metadata:
      name: /sim/drone_3/odom
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 440
    topic_metadata:
      name: /sim/drone_3/applied
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/DroneCommand
      type_description_hash: 
        RIHS01_e412305dcf7391952f905dddd2568f0277492a246f0f18f59051ad561b84cc5b
  - message_count: 441
    topic_metadata:
      name: /drone_3/relative_measurement
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RelativeMeasurement
      type_description_hash: 
        RIHS01_51d29157bc0f8a3993fb8ac06240fbae42bd365a14e4eb5e53ca5e61c7f59a2d
  - message_count: 441
    topic_metadata:
      name: /drone_3/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 441
    topic_metadata:
      name: /drone_3/link_setpoint
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/LinkSetpoint
      type_description_hash: 
        RIHS01_a0b7fe22679bd6e58ecb8ef327f496c3e2d552446f2d8860625b38e571458549
  - message_count: 441
    topic_metadata:
      name: /drone_3/cmd
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/DroneCommand
      type_description_hash: 
        RIHS01_e412305dcf7391952f905dddd2568f0277492a246f0f18f59051ad561b84cc5b
  - message_count: 0
    topic_metadata:
      name: /drone_3/drone_agent/rejected
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RejectCount
      type_description_hash: 
        RIHS01_1ec4ae92d0a6f657fe59f85d64d80d135ea45ba975560d1a0ecc34165dc04fe6
  - message_count: 441
    topic_metadata:
      name: /sim/drone_4/odom
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 440
    topic_metadata:
      name: /sim/drone_4/applied
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/DroneCommand
      type_description_hash: 
        RIHS01_e412305dcf7391952f905dddd2568f0277492a246f0f18f59051ad561b84cc5b
  - message_count: 441
    topic_metadata:
      name: /drone_4/relative_measurement
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RelativeMeasurement
      type_description_hash: 
        RIHS01_51d29157bc0f8a3993fb8ac06240fbae42bd365a14e4eb5e53ca5e61c7f59a2d
  - message_count: 441
    topic_metadata:
      name: /drone_4/imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 441
    topic_metadata:
      name: /drone_4/link_setpoint
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/LinkSetpoint
      type_description_hash: 
        RIHS01_a0b7fe22679bd6e58ecb8ef327f496c3e2d552446f2d8860625b38e571458549
  - message_count: 441
    topic_metadata:
      name: /drone_4/cmd
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/DroneCommand
      type_description_hash: 
        RIHS01_e412305dcf7391952f905dddd2568f0277492a246f0f18f59051ad561b84cc5b
  - message_count: 0
    topic_metadata:
      name: /drone_4/drone_agent/rejected
      offered_qos_profiles: []
      serialization_format: cdr
      type: payload_msgs/msg/RejectCount
      type_description_hash: 
        RIHS01_1ec4ae92d0a6f657fe59f85d64d80d135ea45ba975560d1a0ecc34165dc04fe6
  - message_count: 5
    topic_metadata:
      name: /graph/ready
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 0
    topic_metadata:
      name: /parameter_events
      offered_qos_profiles: []
      serialization_format: cdr
      type: rcl_interfaces/msg/ParameterEvent
      type_description_hash: 
        RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204
  - message_count: 1
    topic_metadata:
      name: /recorder/ready
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 3
    topic_metadata:
      name: /rosout
      offered_qos_profiles: []
      serialization_format: cdr
      type: rcl_interfaces/msg/Log
      type_description_hash: 
        RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac
  - message_count: 1
    topic_metadata:
      name: /sim/params
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  version: 9
