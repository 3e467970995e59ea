/**:
  ros__parameters:
    rate_hz: 200.0
    duration_s: 2.2
    seed: 0
    controller: tracking
    gravity: 9.81
    payload:
      mass: 5.0
      inertia_diag:
      - 0.83
      - 0.83
      - 0.83
      joint_offset_x: 1.0
      joint_offset_y: 1.0
    link:
      length: 2.0
    drones:
      mass:
      - 1.0
      - 1.0
      - 1.0
      - 1.0
      inertia_diag:
      - 0.08
      - 0.08
      - 0.14
      inertia_scale:
      - 1.0
      - 1.0
      - 1.0
      - 1.0
    actuators:
      enabled: true
      layout: x
      arm_length: 0.45
      yaw_torque_coefficient: 0.016
      rotor_thrust_max:
      - 12.5
      - 12.5
      - 12.5
      - 12.5
      motor_time_constant: 0.03
    formation:
      r_x: 3.0
      r_y: 3.0
    reference:
      x:
        amplitude:
        - 1.2
        omega:
        - 0.6283185307179586
        phase:
        - 0.0
        offset: 0.0
      y:
        amplitude:
        - 4.2
        omega:
        - 0.3141592653589793
        phase:
        - 1.5707963267948966
        offset: 0.0
      z:
        amplitude:
        - 0.0
        omega:
        - 0.0
        phase:
        - 0.0
        offset: -0.5
      yaw: 0.0
    initial:
      position:
      - 0.0
      - 4.2
      - -0.5
    noise:
      rel_position_std: 0.01
      rel_acceleration_std: 0.01
      payload_position_std: 0.0
      payload_velocity_std: 0.0
      payload_angular_velocity_std: 0.0
      payload_angular_acceleration_std: 0.0
      payload_attitude_std: 0.0
      payload_acceleration_std: 0.0
      drone_attitude_std: 0.0
      drone_angular_velocity_std: 0.0
    sim:
      substeps: 1
      command_timeout_s: 2.0
      clock_period_steps: 10
      max_timeouts: 3
      command_hold_s: 0.05
      failsafe_level_s: 0.5
      failsafe_level_bandwidth: 8.0
    timing: lockstep
    agent:
      max_input_age_s: 0.2
    radio:
      deadline_s: 0.02
    viz:
      period_steps: 10
      trail_s: 10.0
      rotor_radius: 0.15
      line_width: 0.03
    gains:
      paper:
        k_p: 1.0
        k_a: 1.0
        k_a_yaw: 0.0
        k_q: 10.0
        vel_ff_gain: 0.0
        acc_ff_gain: 0.0
        dxd_source: analytic
        levant:
          k1: 10.0
          k2: 1.0
          smoothing: 0.01
        link_rate_ff: false
        link_rate_tau: 0.05
        formation_mode: paper
        reference_hold_s: 0.0
        reference_blend_s: 0.0
        reference_blend_order: 2
        attitude_blend_s: 0.0
        u_par_mode: desired
        ff3:
          mode: analytic
          k1: 10.0
          k2: 1.0
          eps: 0.01
          tau: 0.02
        ff4_angle:
          mode: levant
          k1: 10.0
          k2: 1.0
          eps: 0.01
          tau: 0.02
        ff4_rate:
          mode: none
          k1: 10.0
          k2: 1.0
          eps: 0.01
          tau: 0.02
        weight_ff: false
        weight_ff_tau: 0.5
        weight_ff_accel: true
        weight_ff_turn: false
        amfc3_norm_kg: 0.0
        kf:
          sigma_acc_model: 0.0
          sigma_rate_init: 0.05
        amfc1:
          q:
          - 1.0
          - 1.0
          - 1.0
          r:
          - 1.0
          - 1.0
          - 1.0
          gamma1:
          - 1000.0
          - 1000.0
          - 1000.0
          gamma2:
          - 1000.0
          - 1000.0
          - 1000.0
          beta1: 1.0
          beta2: 1.0
        amfc2:
          q:
          - 1.0
          - 1.0
          - 1.0
          r:
          - 1.0
          - 1.0
          - 1.0
          gamma1:
          - 1000.0
          - 1000.0
          - 1000.0
          gamma2:
          - 1000.0
          - 1000.0
          - 1000.0
          beta1: 1.0
          beta2: 0.001
          a_hat_max:
          - 0.0
          - 0.0
          - 0.0
        amfc3:
          q:
          - 1.0
          - 1.0
          - 1.0
          r:
          - 1.0
          - 1.0
          - 1.0
          gamma1:
          - 0.01
          - 0.01
          - 0.01
          gamma2:
          - 0.01
          - 0.01
          - 0.01
          beta1: 1.0
          beta2: 1.0
        amfc4:
          q:
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          r:
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          gamma1:
          - 1.0
          - 1.0
          - 1.0
          - 1000.0
          - 1000.0
          - 1000.0
          gamma2:
          - 1.0
          - 1.0
          - 1.0
          - 1000.0
          - 1000.0
          - 1000.0
          beta1: 1.0
          beta2: 1.0
      tracking:
        k_p: 1.0
        k_a: 1.0
        k_a_yaw: 1.0
        k_q: 10.0
        vel_ff_gain: 1.0
        acc_ff_gain: 0.0
        dxd_source: analytic
        levant:
          k1: 10.0
          k2: 1.0
          smoothing: 0.01
        link_rate_ff: true
        link_rate_tau: 0.05
        formation_mode: paper
        reference_hold_s: 2.0
        reference_blend_s: 6.0
        reference_blend_order: 4
        attitude_blend_s: 4.5
        u_par_mode: desired
        ff3:
          mode: analytic
          k1: 10.0
          k2: 1.0
          eps: 0.01
          tau: 0.02
        ff4_angle:
          mode: levant
          k1: 10.0
          k2: 1.0
          eps: 0.01
          tau: 0.02
        ff4_rate:
          mode: none
          k1: 10.0
          k2: 1.0
          eps: 0.01
          tau: 0.02
        weight_ff: true
        weight_ff_tau: 0.5
        weight_ff_accel: true
        weight_ff_turn: true
        amfc3_norm_kg: 1.0
        kf:
          sigma_acc_model: 0.0
          sigma_rate_init: 0.005
        amfc1:
          q:
          - 0.25
          - 0.25
          - 1.0
          r:
          - 1.0
          - 1.0
          - 1.0
          gamma1:
          - 1000.0
          - 1000.0
          - 1000.0
          gamma2:
          - 1000.0
          - 1000.0
          - 1000.0
          beta1: 1.0
          beta2: 1.0
        amfc2:
          q:
          - 1.0
          - 1.0
          - 1.0
          r:
          - 1.0
          - 1.0
          - 1.0
          gamma1:
          - 1000.0
          - 1000.0
          - 1000.0
          gamma2:
          - 1000.0
          - 1000.0
          - 1000.0
          beta1: 1.0
          beta2: 0.001
          a_hat_max:
          - 0.0
          - 0.0
          - 0.5
        amfc3:
          q:
          - 1.0
          - 1.0
          - 1.0
          r:
          - 1.0
          - 1.0
          - 1.0
          gamma1:
          - 0.01
          - 0.01
          - 0.01
          gamma2:
          - 0.01
          - 0.01
          - 0.01
          beta1: 1.0
          beta2: 100.0
        amfc4:
          q:
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          r:
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          - 1.0
          gamma1:
          - 1.0
          - 1.0
          - 1.0
          - 1000.0
          - 1000.0
          - 1000.0
          gamma2:
          - 1.0
          - 1.0
          - 1.0
          - 1000.0
          - 1000.0
          - 1000.0
          beta1: 1.0
          beta2: 100.0
      baseline:
        reference_hold_s: 2.0
        reference_blend_s: 6.0
        reference_blend_order: 2
        attitude_blend_s: 0.0
        kp_pos: 2.0
        kd_pos: 2.0
        kp_att:
        - 2.0
        - 2.0
        - 6.0
        kd_att:
        - 2.0
        - 2.0
        - 2.0
        link_rate_tau: 0.05
        k_q: 9.0
        k_w: 4.2
        k_r: 144.0
        k_omega: 16.8
        assumed_drone_mass:
        - 1.0
        - 1.0
        - 1.0
        - 1.0
        assumed_drone_inertia_diag:
        - 0.08
        - 0.08
        - 0.14
        kf:
          sigma_acc_model: 0.0
          sigma_rate_init: 0.05
