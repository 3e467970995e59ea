# One drone's onboard relative measurement with respect to the payload (Remark 4-5).
# header.stamp: sim time of the step; header.frame_id: world_ned.
std_msgs/Header header
uint64 step
# Drone index 1..4.
uint8 drone_index
# Relative position p_i - p_o of the drone w.r.t. the payload centre of mass, world_ned [m].
geometry_msgs/Vector3 relative_position_world
# Relative acceleration d^2(p_i - p_o)/dt^2, world_ned [m/s^2].
geometry_msgs/Vector3 relative_acceleration_world
