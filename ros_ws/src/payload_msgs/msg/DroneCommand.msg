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
# Diagnostics below (not used by the simulator).
# Desired force u_i = u_par + u_perp (eq. 4) in world_ned [N].
geometry_msgs/Vector3 force_des_world
# Desired attitude [phi, theta, psi] of eq. (5) [rad] (Z-Y-X Euler angles, world_ned).
geometry_msgs/Vector3 attitude_des_euler
# Kalman estimate of the link unit vector q_i, world_ned [-].
geometry_msgs/Vector3 q_hat_world
# Kalman estimate of dq_i/dt, world_ned [1/s].
geometry_msgs/Vector3 dq_hat_world
