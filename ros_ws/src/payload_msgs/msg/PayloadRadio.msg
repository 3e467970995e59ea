# The payload's computer (payload_controller) -> drone agent i over the radio: what the payload
# transmits (paper Sec. III, Remark 5: its state, acceleration, angular velocity and angular
# acceleration) and agent i's link set-point (Lemma-3, eq. 13), one message per drone per
# control step, on /drone_<i>/radio (BEST_EFFORT, KEEP_LAST 1 in real time).
# header.stamp: sim time of the payload sensor sample the message was computed from [s];
# header.frame_id: world_ned.
std_msgs/Header header
# Sequence number of the radio messages to this drone: 0, 1, 2, ... in the order sent, one per
# payload sample; a gap at the receiver is a lost sample [-].
uint64 seq
# Control step index k of the payload sample (the simulator's step counter) [-].
uint64 step
# Drone / link index 1..4 of the receiving agent [-].
uint8 drone_index
# Payload pose: position of the payload centre of mass in world_ned [m];
# orientation q_world_payload (payload_frd -> world_ned), quaternion [x, y, z, w] [-].
geometry_msgs/Pose pose
# Payload velocity in world_ned [m/s].
geometry_msgs/Vector3 velocity_world
# Payload linear acceleration d^2 p_o / dt^2 in world_ned [m/s^2] (gravity not included).
geometry_msgs/Vector3 acceleration_world
# Payload angular velocity omega_o in payload_frd [rad/s].
geometry_msgs/Vector3 angular_velocity_body
# Payload angular acceleration d omega_o / dt in payload_frd [rad/s^2].
geometry_msgs/Vector3 angular_acceleration_body
# Desired unit vector q_i^d from drone i to its payload joint, world_ned [-].
geometry_msgs/Vector3 q_des_world
# Desired rate of q_i^d, world_ned [1/s] (zero when the controller provides no feed-forward).
geometry_msgs/Vector3 dq_des_world
# Desired magnitude f_i^d of the force link i applies to the payload [N] (mu_i = -f_i q_i).
float64 force_des
