# The robustness matrix of tools/robustness.py (docs/robustness.md), (a) and (b), as a sweep
# file: both controller configurations, gains unchanged, the paper's Sec. IV scenario, 60 s,
# seed 0, metrics from ground truth for t >= 10 s. 2 x 13 = 26 flights, the tool's order.
#
#   ./fly sweep ros_ws/src/payload_bringup/sweeps/robustness_matrix.yaml
#   ./fly sweep ros_ws/src/payload_bringup/sweeps/robustness_matrix.yaml --scheduler tcp://HOST:8786
#
# (a) drone mass / inertia the controller is not told; (b) payload mass, which it is told,
# with the inertia scaled in proportion, payload.inertia_diag = 0.83 m_o / 5 (written as
# Python computes 0.83 * m_o / 5.0, so the values are the tool's to the last bit).
name: robustness_matrix
base: {duration_s: 60.0, seed: 0}
t_from: 10.0
grid:
  controller: [paper, tracking]
blocks:
  - cases: [{label: 'nominal (m_i 1 kg, J x1, m_o 5 kg)'}]
  - grid: {drones.mass: [0.7, 1.3, 1.5]}                       # (a) drone mass, x4
  - grid: {drones.inertia_scale: [0.5, 2.0]}                   # (a) drone inertia, x4
  - grid: {drones.mass: [0.7, 1.5], drones.inertia_scale: [0.5, 2.0]}   # (a) the corners
  - zip:                                                       # (b) payload mass
      payload.mass: [3.0, 7.0, 8.0]
      payload.inertia_diag: [0.49799999999999994, 1.162, 1.3279999999999998]
table: [pos_err_rms, pos_err_max, euler_max, formation_err_max, q1_err_rms, torque_abs_max,
        startup_sag, drone_distance_min]
figures:
  - {x: drones.mass, y: formation_err_max, by: controller}
  - {x: drones.inertia_scale, y: formation_err_max, by: controller}
  - {x: payload.mass, y: pos_err_rms, by: controller}
