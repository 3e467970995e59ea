# The side-by-side comparison of tools/compare.py (docs/comparison.md) as a sweep file:
# paper, tracking and the model-based baseline on the cases of the robustness matrix
# (sweeps/robustness_matrix.yaml), gains unchanged, 60 s, seed 0, metrics from ground truth
# for t >= 10 s. 13 x 3 = 39 flights in the tool's order (case by case, the three
# configurations of a case one after the other). The tool's "time saturated" column is not
# among the sweep's metrics.
#
#   ./fly sweep ros_ws/src/payload_bringup/sweeps/comparison.yaml [--scheduler tcp://HOST:8786]
name: comparison
base: {duration_s: 60.0, seed: 0}
t_from: 10.0
blocks:
  - cases: &configs [{controller: paper}, {controller: tracking}, {controller: baseline}]
    label: 'nominal (m_i 1 kg, J x1, m_o 5 kg)'
  - grid: {drones.mass: [0.7, 1.3, 1.5]}
    cases: *configs
  - grid: {drones.inertia_scale: [0.5, 2.0]}
    cases: *configs
  - grid: {drones.mass: [0.7, 1.5], drones.inertia_scale: [0.5, 2.0]}
    cases: *configs
  - zip:
      payload.mass: [3.0, 7.0, 8.0]
      payload.inertia_diag: [0.49799999999999994, 1.162, 1.3279999999999998]
    cases: *configs
table: [pos_err_rms, pos_err_max, euler_max, formation_err_max, torque_abs_max,
        drone_distance_min]
figures:
  - {x: drones.mass, y: formation_err_max, by: controller}
  - {x: drones.inertia_scale, y: formation_err_max, by: controller}
  - {x: payload.mass, y: pos_err_rms, by: controller}
