# Drone agent -> simulator (the drone's motors): thrust and torque for one control step.
# header.stamp: sim time of the step this command answers; frame_id: drone_<i>/base_link_frd.
std_msgs/Header header
uint64 step
# Drone index 1..4.
uint8 drone_index
# Collective thrust T_i >= 0 [N], acting along the drone's body -z (up in FRD).
float64 thrust
# Body torque tau_i in drone_<i>/base_link_frd [N m].
geometry_msgs/Vector3 torque_body
# Diagnostics (not used by the simulator): desired force u_i in world_ned [N],
# desired attitude [phi, theta, psi] [rad] (eq. 5), link estimate q_hat and its rate (world_ned).
geometry_msgs/Vector3 force_des_world
geometry_msgs/Vector3 attitude_des_euler
geometry_msgs/Vector3 q_hat_world
geometry_msgs/Vector3 dq_hat_world
