# Payload controller -> drone agent: the desired state of one link (Lemma-3, eq. 13).
# header.stamp: sim time of the step the setpoint was computed for; frame_id: world_ned.
std_msgs/Header header
uint64 step
# Drone / link index 1..4.
uint8 drone_index
# Desired unit vector q_i^d from the drone to its payload joint, world_ned [-].
geometry_msgs/Vector3 q_des_world
# Desired rate of q_i^d, world_ned [1/s] (zero when the controller provides no feed-forward).
geometry_msgs/Vector3 dq_des_world
# Desired magnitude f_i^d of the force the link applies to the payload [N] (mu_i = -f_i q_i).
float64 force_des
