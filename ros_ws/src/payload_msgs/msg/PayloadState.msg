# What the payload's sensor module reports and transmits to every drone (Remark 5).
# header.stamp: sim time of the step; header.frame_id: world_ned.
std_msgs/Header header
# Control step index k of the lockstep graph (the sim's step counter).
uint64 step
# Payload pose: position of the payload centre of mass in world_ned [m];
# orientation q_world_payload (payload_frd -> world_ned), quaternion [x, y, z, w].
geometry_msgs/Pose pose
# Payload velocity in world_ned [m/s].
geometry_msgs/Vector3 velocity_world
# Payload linear acceleration in world_ned [m/s^2] (gravity not included: d^2 p_o / dt^2).
geometry_msgs/Vector3 acceleration_world
# Payload angular velocity omega_o in payload_frd [rad/s].
geometry_msgs/Vector3 angular_velocity_body
# Payload angular acceleration d omega_o / dt in payload_frd [rad/s^2].
geometry_msgs/Vector3 angular_acceleration_body
