# Parameters of the cooperative payload transport (ROS 2 parameter file).
# Generated from payload_common/params.py by tools/gen_params_yaml.py: edit the
# schema there, not this file. Read by every node (--params-file) and by
# ./fly --mode inprocess. Units and ranges are in the comments.
/**:
  ros__parameters:
    # control rate of the lockstep graph [Hz]; range [1, 5000]; read-only; read by sim,controller,agent
    rate_hz: 200.0
    # flight duration [s] (sim time); range [0, inf]; read by sim
    duration_s: 60.0
    # seed of the one noise generator of the simulator; range [0, inf]; read by sim
    seed: 0
    # controller configuration: paper | tracking | baseline (model-based PD + pseudo-inverse of refs [8], [9], docs/comparison.md; the simulator only records it); read by sim,controller,agent
    controller: 'tracking'
    # gravity g_e [m/s^2] (NED: +z is down); range [0, inf]; read-only; read by sim,controller,agent
    gravity: 9.81
    payload:
      # payload mass m_o [kg]; range [1e-06, inf]; read-only; read by sim,controller
      mass: 5.0
      # payload inertia J_o diagonal in payload_frd [kg m^2]; range [1e-09, inf]; read-only; read by sim,controller
      inertia_diag: [0.83, 0.83, 0.83]
      # d1: joints of links 1, 2 at [+-d1, 0, 0] in payload_frd [m]; range [1e-06, inf]; read-only; read by sim,controller,agent
      joint_offset_x: 1.0
      # d2: joints of links 3, 4 at [0, +-d2, 0] in payload_frd [m]; range [1e-06, inf]; read-only; read by sim,controller,agent
      joint_offset_y: 1.0
    link:
      # length l of every rigid link [m]; range [1e-06, inf]; read-only; read by sim,controller,agent
      length: 2.0
    drones:
      # mass m_i of drones 1..4 [kg] (sim only); range [1e-06, inf]; read-only; read by sim
      mass: [1.0, 1.0, 1.0, 1.0]
      # drone inertia J_i diagonal in base_link_frd [kg m^2] (sim only); range [1e-09, inf]; read-only; read by sim
      inertia_diag: [0.08, 0.08, 0.14]
      # per-drone factor on drones.inertia_diag [-] (sim only); range [1e-06, inf]; read-only; read by sim
      inertia_scale: [1.0, 1.0, 1.0, 1.0]
    actuators:
      # rotor model on: mixer with saturation and motor lag (false: ideal actuators, the commands act unchanged, and the agents do not limit them); read-only; read by sim,agent
      enabled: true
      # rotor layout: x (rotors at 45 deg) or plus (on the body axes); read-only; read by sim,agent
      layout: 'x'
      # distance from the drone centre to each rotor axis [m]; range [0.001, 10]; read-only; read by sim,agent
      arm_length: 0.45
      # rotor drag torque per unit thrust k_m [m]; range [1e-06, 1]; read-only; read by sim,agent
      yaw_torque_coefficient: 0.016
      # largest thrust of one rotor of drones 1..4 [N] (the smallest is 0); range [0.001, inf]; read-only; read by sim,agent
      rotor_thrust_max: [12.5, 12.5, 12.5, 12.5]
      # first-order time constant of the rotor thrust [s] (0: instantaneous); range [0, 1]; read-only; read by sim,agent
      motor_time_constant: 0.03
    formation:
      # desired x-distance r_x^d of drones 1-2 in payload_frd [m] (the simulator starts in this formation); range [1e-06, inf]; read by sim,controller
      r_x: 3.0
      # desired y-distance r_y^d of drones 3-4 in payload_frd [m]; range [1e-06, inf]; read by sim,controller
      r_y: 3.0
    reference:
      x:
        # x: sinusoid amplitudes [m]; read by controller
        amplitude: [1.2]
        # x: angular frequencies [rad/s]; read by controller
        omega: [0.6283185307179586]
        # x: phases [rad]; read by controller
        phase: [0.0]
        # x: offset [m]; read by controller
        offset: 0.0
      y:
        # y: sinusoid amplitudes [m]; read by controller
        amplitude: [4.2]
        # y: angular frequencies [rad/s]; read by controller
        omega: [0.3141592653589793]
        # y: phases [rad] (cos = sin + pi/2); read by controller
        phase: [1.5707963267948966]
        # y: offset [m]; read by controller
        offset: 0.0
      z:
        # z: sinusoid amplitudes [m]; read by controller
        amplitude: [0.0]
        # z: angular frequencies [rad/s]; read by controller
        omega: [0.0]
        # z: phases [rad]; read by controller
        phase: [0.0]
        # z: offset [m] (NED: negative is up); read by controller
        offset: -0.5
      # desired payload yaw [rad] (roll, pitch are zero); read by controller
      yaw: 0.0
    initial:
      # initial payload position, world_ned [m]; read by sim
      position: [0.0, 4.2, -0.5]
    noise:
      # relative position noise std per axis [m]; range [0, inf]; read by sim,controller,agent
      rel_position_std: 0.01
      # relative acceleration noise std per axis [m/s^2]; range [0, inf]; read by sim,controller,agent
      rel_acceleration_std: 0.01
      # payload position noise std [m]; range [0, inf]; read by sim
      payload_position_std: 0.0
      # payload velocity noise std [m/s]; range [0, inf]; read by sim
      payload_velocity_std: 0.0
      # payload angular velocity noise std [rad/s]; range [0, inf]; read by sim
      payload_angular_velocity_std: 0.0
      # payload angular acceleration noise std [rad/s^2]; range [0, inf]; read by sim
      payload_angular_acceleration_std: 0.0
      # payload attitude noise std (body rotation vector) [rad]; range [0, inf]; read by sim
      payload_attitude_std: 0.0
      # payload acceleration noise std [m/s^2]; range [0, inf]; read by sim
      payload_acceleration_std: 0.0
      # drone attitude noise std (body rotation vector) [rad]; range [0, inf]; read by sim
      drone_attitude_std: 0.0
      # drone body-rate noise std [rad/s]; range [0, inf]; read by sim
      drone_angular_velocity_std: 0.0
    sim:
      # integrator sub-steps per control period [-]; range [1, 1000]; read by sim
      substeps: 1
      # the per-step maths of the simulator (eq. 1 and its RK4 step, the sensors, the rotor model): compiled (numba kernels of payload_sim/kernels.py, compiled ahead at set-up) or reference (the readable numpy forms of dynamics.py, sensors.py, actuators.py that the docs cite); the two agree to round-off (1e-12 on every state over a 60 s flight, tested); read-only; read by sim
      backend: 'compiled'
    control:
      # the per-step maths of the payload controller and the drone agents (paper, tracking): compiled (numba kernels of payload_controller/control_kernels.py and drone_agent/agent_kernels.py, compiled ahead at set-up) or reference (the readable forms of payload_control.py, pinv.py, agent_control.py, link_kf.py that the docs cite); the two agree to round-off (tested); the baseline has one form; read-only; read by controller,agent
      backend: 'compiled'
    sim:
      # wall time to wait for the four commands of a step before reporting a timeout [s]; range [0.01, inf]; read by sim
      command_timeout_s: 2.0
      # publish /clock every this many steps (and at the last step); 10 is 20 Hz of sim time at 200 Hz. Lockstep nodes use the stamps of their inputs, so only ROS time (logs, stamps of side topics, bag times) moves in these increments [steps]; range [1, 10000]; read by sim
      clock_period_steps: 10
      # consecutive timeouts after which the simulator gives up and finishes with an error [-]; range [1, inf]; read by sim
      max_timeouts: 3
    # lockstep: every node computes step k once all its inputs stamped k are there (deterministic); realtime: the simulator ticks at the wall clock pace of rate_hz and never waits, every node computes on its own trigger with the newest inputs it has; read by sim,controller,agent
    timing: 'lockstep'
    sim:
      # real time: a drone command older than this is held as it is by the drone's own flight controller (counted as a fallback) [s]; range [0.001, 10]; read by sim
      command_hold_s: 0.05
      # real time: a drone command older than this makes the drone's own flight controller level its attitude and keep its last thrust (Crazyflie: 0.5 s) [s]; >= sim.command_hold_s; range [0.001, 60]; read by sim
      failsafe_level_s: 0.5
      # real time: sim time per wall time; 1 is the vehicles' pace, below 1 a slowed clock for a machine that cannot keep rate_hz (a test aid: the wall-time figures are then not those of the vehicles; scale radio.deadline_s with it) [-]; range [0.01, 1]; read by sim
      realtime_factor: 1.0
      # bandwidth w_n of the flight controller's levelling attitude loop (critically damped) [rad/s]; range [0.1, 100]; read by sim
      failsafe_level_bandwidth: 8.0
    agent:
      # real time: a radio input older than one period is extrapolated with its rates up to this age, then held (last desired link direction and force) [s]; >= 1 / rate_hz (1 s: all-links outages of 0.3-1 s fly with it, the hold loses them; docs/realtime.md); range [0, 10]; read by agent
      max_input_age_s: 1.0
    radio:
      # QoS deadline of the radio topics /drone_<i>/radio (a few periods); each miss is counted by the controller (offered) and the agent (requested) [s]; range [0.001, 10]; read by controller,agent
      deadline_s: 0.02
    viz:
      # publish /tf and /viz/scene every this many control steps; 10 is 20 Hz of sim time at 200 Hz [steps]; range [1, 10000]; read by sim,controller
      period_steps: 10
      # length of the payload trail in /viz/scene, and half width of the reference path window around now [s]; range [0, 600]; read by sim,controller
      trail_s: 10.0
      # drawn rotor disc radius [m] (the rotors are drawn at actuators.arm_length in actuators.layout); range [0.001, 10]; read by sim,controller
      rotor_radius: 0.15
      # width of the drawn links, arms and paths [m]; range [0.0001, 1]; read by sim,controller
      line_width: 0.03
    gains:
      paper:
        # position P gain k_p [1/s]; range [0, inf]; read by controller
        k_p: 1.0
        # attitude P gain k_a [1/s]; range [0, inf]; read by controller
        k_a: 1.0
        # attitude P gain of the yaw axis [1/s], 0 = k_a; tracking: 1.0, yaw stiffness from the angle loop, not from the A_hat drift of AMFC-2 (docs/decisions.md section 8: 3; 1.5 with the own-weight feed-forward, 1.0 with the agents carrying their turn with the payload, weight_ff_turn: a near-unit yaw plant, section 12 "Yaw"); range [0, inf]; read by controller
        k_a_yaw: 0.0
        # link direction P gain k_q [1/s]; range [0, inf]; read by agent
        k_q: 10.0
        # c_v: reference velocity feed-forward into the AMFC-1 set-point (errata 12) [-]; range [0, inf]; read by controller
        vel_ff_gain: 0.0
        # c_a: reference acceleration feed-forward added to X^d (errata 14) [-]; 0 when the agents carry their own inertia (weight_ff; docs/decisions.md section 12); range [0, inf]; read by controller
        acc_ff_gain: 0.0
        # AMFC-1/2 dx_d: analytic (chain rule) or levant (super-twisting differentiator, errata 9); read by controller
        dxd_source: 'analytic'
        levant:
          # controller Levant gain k1; range [1e-12, inf]; read by controller
          k1: 10.0
          # controller Levant gain k2; range [1e-12, inf]; read by controller
          k2: 1.0
          # controller Levant boundary layer eps of sat(s/eps) (payload_common.levant); range [1e-12, inf]; read by controller
          smoothing: 0.01
        # publish a filtered finite-difference dq_i^d (else zeros); tracking: on, removes the link lag behind the rotating q_i^d (docs/decisions.md section 7); read by controller
        link_rate_ff: false
        # low-pass time constant of dq_i^d [s]; range [1e-09, inf]; read by controller
        link_rate_tau: 0.05
        # k1, k2 of eq. (20): paper (equal split of eq. 19) or exact (Newton solve, errata 6); read by controller
        formation_mode: 'paper'
        # hold the reference start point for this long [s] (errata 12); range [0, inf]; read by controller
        reference_hold_s: 0.0
        # smooth (C2) start: blend from the hold point into the trajectory over this long [s]; 0 starts on the trajectory; range [0, inf]; read by controller
        reference_blend_s: 0.0
        # continuity of the smooth start: 2 (C2, quintic) or 4 (C4, nonic: the fed-forward jerk and snap stay continuous, docs/decisions.md section 12) [-]; read by controller
        reference_blend_order: 2
        # shape the attitude reference (reference.yaw) from the level start over this long, from t = 0, with its rate and acceleration fed forward [s]; 0: a step at t = 0 (the paper); range [0, inf]; read by controller
        attitude_blend_s: 0.0
        # parallel force: projected (-f_d (q.q_d) q), along_link (-f_d q) or desired (-f_d q_d: keeps the tension stiffness, docs/decisions.md); read by agent
        u_par_mode: 'desired'
        ff3:
          # AMFC-3 dx_d source: none | analytic | levant | filtered (errata 9); read by agent
          mode: 'analytic'
        ff4_angle:
          # AMFC-4 angle-channel dx_d source; read by agent
          mode: 'levant'
        ff4_rate:
          # AMFC-4 rate-channel dx_d source; read by agent
          mode: 'none'
        ff3:
          # ff3 Levant gain k1 [unit^0.5/s]; range [1e-12, inf]; read by agent
          k1: 10.0
          # ff3 Levant gain k2 [unit/s^2]; range [1e-12, inf]; read by agent
          k2: 1.0
          # ff3 Levant boundary layer eps of sat(s/eps) [unit]; range [1e-12, inf]; read by agent
          eps: 0.01
          # ff3 filtered-derivative time constant [s]; range [1e-12, inf]; read by agent
          tau: 0.02
        ff4_angle:
          # ff4_angle Levant gain k1 [unit^0.5/s]; range [1e-12, inf]; read by agent
          k1: 10.0
          # ff4_angle Levant gain k2 [unit/s^2]; range [1e-12, inf]; read by agent
          k2: 1.0
          # ff4_angle Levant boundary layer eps of sat(s/eps) [unit]; range [1e-12, inf]; read by agent
          eps: 0.01
          # ff4_angle filtered-derivative time constant [s]; range [1e-12, inf]; read by agent
          tau: 0.02
        ff4_rate:
          # ff4_rate Levant gain k1 [unit^0.5/s]; range [1e-12, inf]; read by agent
          k1: 10.0
          # ff4_rate Levant gain k2 [unit/s^2]; range [1e-12, inf]; read by agent
          k2: 1.0
          # ff4_rate Levant boundary layer eps of sat(s/eps) [unit]; range [1e-12, inf]; read by agent
          eps: 0.01
          # ff4_rate filtered-derivative time constant [s]; range [1e-12, inf]; read by agent
          tau: 0.02
        # own-weight feed-forward: each agent estimates its weight (and the take-over thrust) onboard from its perpendicular Newton law (least squares) and adds it to its force; tracking: on (docs/decisions.md section 12); read by agent
        weight_ff: false
        # forgetting time constant of the own-weight estimate [s]; range [0.001, inf]; read by agent
        weight_ff_tau: 0.5
        # the own-weight feed-forward also carries the drone's own inertia as it moves with the payload, u += m_hat ddp_o (docs/decisions.md section 12); read by agent
        weight_ff_accel: true
        # the own-weight feed-forward also carries the drone's own inertia as it turns with the payload, u += m_hat (dw x r_i + w x (w x r_i)), r_i = R_o rho_i - l q_i, from the transmitted payload rates (docs/decisions.md section 12, "Yaw"); read by agent
        weight_ff_turn: false
        # with weight_ff: scale the AMFC-3 output by m_hat / this mass, so the link loop (input gain 1/(m l)) has the gain of this drone whatever the own mass; tracking: 1 kg, the paper's drone (docs/decisions.md section 12) [kg]; 0 = off (B = I); range [0, inf]; read by agent
        amfc3_norm_kg: 0.0
        kf:
          # link KF extra process noise std [m/s^2]; range [0, inf]; read by agent
          sigma_acc_model: 0.0
          # link KF initial std of dq [1/s]; tracking: 0.005, the take-over is at rest (0.05 let the first second's noisy link rates kick the payload yaw to 0.02 rad, docs/decisions.md section 12); range [1e-12, inf]; read by agent
          sigma_rate_init: 0.05
        amfc1:
          # gains.paper.amfc1 (Lemma-1, diagonal of the 3x3 matrix) Q; range [1e-12, inf]; read by controller
          q: [1.0, 1.0, 1.0]
          # gains.paper.amfc1 (Lemma-1, diagonal of the 3x3 matrix) R; range [1e-12, inf]; read by controller
          r: [1.0, 1.0, 1.0]
          # gains.paper.amfc1 (Lemma-1, diagonal of the 3x3 matrix) gamma1; range [1e-12, inf]; read by controller
          gamma1: [1000.0, 1000.0, 1000.0]
          # gains.paper.amfc1 (Lemma-1, diagonal of the 3x3 matrix) gamma2; range [1e-12, inf]; read by controller
          gamma2: [1000.0, 1000.0, 1000.0]
          # gains.paper.amfc1 beta1 (leakage of g_hat) [-]; range [1e-12, inf]; read by controller
          beta1: 1.0
          # gains.paper.amfc1 beta2 (leakage of A_hat) [-]; range [1e-12, inf]; read by controller
          beta2: 1.0
        amfc2:
          # gains.paper.amfc2 (Lemma-1, diagonal of the 3x3 matrix) Q; range [1e-12, inf]; read by controller
          q: [1.0, 1.0, 1.0]
          # gains.paper.amfc2 (Lemma-1, diagonal of the 3x3 matrix) R; range [1e-12, inf]; read by controller
          r: [1.0, 1.0, 1.0]
          # gains.paper.amfc2 (Lemma-1, diagonal of the 3x3 matrix) gamma1; range [1e-12, inf]; read by controller
          gamma1: [1000.0, 1000.0, 1000.0]
          # gains.paper.amfc2 (Lemma-1, diagonal of the 3x3 matrix) gamma2; range [1e-12, inf]; read by controller
          gamma2: [1000.0, 1000.0, 1000.0]
          # gains.paper.amfc2 beta1 (leakage of g_hat) [-]; range [1e-12, inf]; read by controller
          beta1: 1.0
          # gains.paper.amfc2 beta2 (leakage of A_hat) [-]; range [1e-12, inf]; read by controller
          beta2: 0.001
          # AMFC-2 projection bound of A_hat per channel (roll, pitch, yaw), 0 = none [-]; range [0, inf]; read by controller
          a_hat_max: [0.0, 0.0, 0.0]
        amfc3:
          # gains.paper.amfc3 (Lemma-1, diagonal of the 3x3 matrix) Q; range [1e-12, inf]; read by agent
          q: [1.0, 1.0, 1.0]
          # gains.paper.amfc3 (Lemma-1, diagonal of the 3x3 matrix) R; range [1e-12, inf]; read by agent
          r: [1.0, 1.0, 1.0]
          # gains.paper.amfc3 (Lemma-1, diagonal of the 3x3 matrix) gamma1; range [1e-12, inf]; read by agent
          gamma1: [0.01, 0.01, 0.01]
          # gains.paper.amfc3 (Lemma-1, diagonal of the 3x3 matrix) gamma2; range [1e-12, inf]; read by agent
          gamma2: [0.01, 0.01, 0.01]
          # gains.paper.amfc3 beta1 (leakage of g_hat) [-]; range [1e-12, inf]; read by agent
          beta1: 1.0
          # gains.paper.amfc3 beta2 (leakage of A_hat) [-]; range [1e-12, inf]; read by agent
          beta2: 1.0
        amfc4:
          # gains.paper.amfc4 (Lemma-1, diagonal of the 6x6 matrix) Q; range [1e-12, inf]; read by agent
          q: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
          # gains.paper.amfc4 (Lemma-1, diagonal of the 6x6 matrix) R; range [1e-12, inf]; read by agent
          r: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
          # gains.paper.amfc4 (Lemma-1, diagonal of the 6x6 matrix) gamma1; range [1e-12, inf]; read by agent
          gamma1: [1.0, 1.0, 1.0, 1000.0, 1000.0, 1000.0]
          # gains.paper.amfc4 (Lemma-1, diagonal of the 6x6 matrix) gamma2; range [1e-12, inf]; read by agent
          gamma2: [1.0, 1.0, 1.0, 1000.0, 1000.0, 1000.0]
          # gains.paper.amfc4 beta1 (leakage of g_hat) [-]; range [1e-12, inf]; read by agent
          beta1: 1.0
          # gains.paper.amfc4 beta2 (leakage of A_hat) [-]; range [1e-12, inf]; read by agent
          beta2: 1.0
      tracking:
        # position P gain k_p [1/s]; range [0, inf]; read by controller
        k_p: 1.0
        # attitude P gain k_a [1/s]; range [0, inf]; read by controller
        k_a: 1.0
        # attitude P gain of the yaw axis [1/s], 0 = k_a; tracking: 1.0, yaw stiffness from the angle loop, not from the A_hat drift of AMFC-2 (docs/decisions.md section 8: 3; 1.5 with the own-weight feed-forward, 1.0 with the agents carrying their turn with the payload, weight_ff_turn: a near-unit yaw plant, section 12 "Yaw"); range [0, inf]; read by controller
        k_a_yaw: 1.0
        # link direction P gain k_q [1/s]; range [0, inf]; read by agent
        k_q: 10.0
        # c_v: reference velocity feed-forward into the AMFC-1 set-point (errata 12) [-]; range [0, inf]; read by controller
        vel_ff_gain: 1.0
        # c_a: reference acceleration feed-forward added to X^d (errata 14) [-]; 0 when the agents carry their own inertia (weight_ff; docs/decisions.md section 12); range [0, inf]; read by controller
        acc_ff_gain: 0.0
        # AMFC-1/2 dx_d: analytic (chain rule) or levant (super-twisting differentiator, errata 9); read by controller
        dxd_source: 'analytic'
        levant:
          # controller Levant gain k1; range [1e-12, inf]; read by controller
          k1: 10.0
          # controller Levant gain k2; range [1e-12, inf]; read by controller
          k2: 1.0
          # controller Levant boundary layer eps of sat(s/eps) (payload_common.levant); range [1e-12, inf]; read by controller
          smoothing: 0.01
        # publish a filtered finite-difference dq_i^d (else zeros); tracking: on, removes the link lag behind the rotating q_i^d (docs/decisions.md section 7); read by controller
        link_rate_ff: true
        # low-pass time constant of dq_i^d [s]; range [1e-09, inf]; read by controller
        link_rate_tau: 0.05
        # k1, k2 of eq. (20): paper (equal split of eq. 19) or exact (Newton solve, errata 6); read by controller
        formation_mode: 'paper'
        # hold the reference start point for this long [s] (errata 12); range [0, inf]; read by controller
        reference_hold_s: 2.0
        # smooth (C2) start: blend from the hold point into the trajectory over this long [s]; 0 starts on the trajectory; range [0, inf]; read by controller
        reference_blend_s: 6.0
        # continuity of the smooth start: 2 (C2, quintic) or 4 (C4, nonic: the fed-forward jerk and snap stay continuous, docs/decisions.md section 12) [-]; read by controller
        reference_blend_order: 4
        # shape the attitude reference (reference.yaw) from the level start over this long, from t = 0, with its rate and acceleration fed forward [s]; 0: a step at t = 0 (the paper); range [0, inf]; read by controller
        attitude_blend_s: 4.5
        # parallel force: projected (-f_d (q.q_d) q), along_link (-f_d q) or desired (-f_d q_d: keeps the tension stiffness, docs/decisions.md); read by agent
        u_par_mode: 'desired'
        ff3:
          # AMFC-3 dx_d source: none | analytic | levant | filtered (errata 9); read by agent
          mode: 'analytic'
        ff4_angle:
          # AMFC-4 angle-channel dx_d source; read by agent
          mode: 'levant'
        ff4_rate:
          # AMFC-4 rate-channel dx_d source; read by agent
          mode: 'none'
        ff3:
          # ff3 Levant gain k1 [unit^0.5/s]; range [1e-12, inf]; read by agent
          k1: 10.0
          # ff3 Levant gain k2 [unit/s^2]; range [1e-12, inf]; read by agent
          k2: 1.0
          # ff3 Levant boundary layer eps of sat(s/eps) [unit]; range [1e-12, inf]; read by agent
          eps: 0.01
          # ff3 filtered-derivative time constant [s]; range [1e-12, inf]; read by agent
          tau: 0.02
        ff4_angle:
          # ff4_angle Levant gain k1 [unit^0.5/s]; range [1e-12, inf]; read by agent
          k1: 10.0
          # ff4_angle Levant gain k2 [unit/s^2]; range [1e-12, inf]; read by agent
          k2: 1.0
          # ff4_angle Levant boundary layer eps of sat(s/eps) [unit]; range [1e-12, inf]; read by agent
          eps: 0.01
          # ff4_angle filtered-derivative time constant [s]; range [1e-12, inf]; read by agent
          tau: 0.02
        ff4_rate:
          # ff4_rate Levant gain k1 [unit^0.5/s]; range [1e-12, inf]; read by agent
          k1: 10.0
          # ff4_rate Levant gain k2 [unit/s^2]; range [1e-12, inf]; read by agent
          k2: 1.0
          # ff4_rate Levant boundary layer eps of sat(s/eps) [unit]; range [1e-12, inf]; read by agent
          eps: 0.01
          # ff4_rate filtered-derivative time constant [s]; range [1e-12, inf]; read by agent
          tau: 0.02
        # own-weight feed-forward: each agent estimates its weight (and the take-over thrust) onboard from its perpendicular Newton law (least squares) and adds it to its force; tracking: on (docs/decisions.md section 12); read by agent
        weight_ff: true
        # forgetting time constant of the own-weight estimate [s]; range [0.001, inf]; read by agent
        weight_ff_tau: 0.5
        # the own-weight feed-forward also carries the drone's own inertia as it moves with the payload, u += m_hat ddp_o (docs/decisions.md section 12); read by agent
        weight_ff_accel: true
        # the own-weight feed-forward also carries the drone's own inertia as it turns with the payload, u += m_hat (dw x r_i + w x (w x r_i)), r_i = R_o rho_i - l q_i, from the transmitted payload rates (docs/decisions.md section 12, "Yaw"); read by agent
        weight_ff_turn: true
        # with weight_ff: scale the AMFC-3 output by m_hat / this mass, so the link loop (input gain 1/(m l)) has the gain of this drone whatever the own mass; tracking: 1 kg, the paper's drone (docs/decisions.md section 12) [kg]; 0 = off (B = I); range [0, inf]; read by agent
        amfc3_norm_kg: 1.0
        kf:
          # link KF extra process noise std [m/s^2]; range [0, inf]; read by agent
          sigma_acc_model: 0.0
          # link KF initial std of dq [1/s]; tracking: 0.005, the take-over is at rest (0.05 let the first second's noisy link rates kick the payload yaw to 0.02 rad, docs/decisions.md section 12); range [1e-12, inf]; read by agent
          sigma_rate_init: 0.005
        amfc1:
          # gains.tracking.amfc1 (Lemma-1, diagonal of the 3x3 matrix) Q; range [1e-12, inf]; read by controller
          q: [0.25, 0.25, 1.0]
          # gains.tracking.amfc1 (Lemma-1, diagonal of the 3x3 matrix) R; range [1e-12, inf]; read by controller
          r: [1.0, 1.0, 1.0]
          # gains.tracking.amfc1 (Lemma-1, diagonal of the 3x3 matrix) gamma1; range [1e-12, inf]; read by controller
          gamma1: [1000.0, 1000.0, 1000.0]
          # gains.tracking.amfc1 (Lemma-1, diagonal of the 3x3 matrix) gamma2; range [1e-12, inf]; read by controller
          gamma2: [1000.0, 1000.0, 1000.0]
          # gains.tracking.amfc1 beta1 (leakage of g_hat) [-]; range [1e-12, inf]; read by controller
          beta1: 1.0
          # gains.tracking.amfc1 beta2 (leakage of A_hat) [-]; range [1e-12, inf]; read by controller
          beta2: 1.0
        amfc2:
          # gains.tracking.amfc2 (Lemma-1, diagonal of the 3x3 matrix) Q; range [1e-12, inf]; read by controller
          q: [1.0, 1.0, 1.0]
          # gains.tracking.amfc2 (Lemma-1, diagonal of the 3x3 matrix) R; range [1e-12, inf]; read by controller
          r: [1.0, 1.0, 1.0]
          # gains.tracking.amfc2 (Lemma-1, diagonal of the 3x3 matrix) gamma1; range [1e-12, inf]; read by controller
          gamma1: [1000.0, 1000.0, 1000.0]
          # gains.tracking.amfc2 (Lemma-1, diagonal of the 3x3 matrix) gamma2; range [1e-12, inf]; read by controller
          gamma2: [1000.0, 1000.0, 1000.0]
          # gains.tracking.amfc2 beta1 (leakage of g_hat) [-]; range [1e-12, inf]; read by controller
          beta1: 1.0
          # gains.tracking.amfc2 beta2 (leakage of A_hat) [-]; range [1e-12, inf]; read by controller
          beta2: 0.001
          # AMFC-2 projection bound of A_hat per channel (roll, pitch, yaw), 0 = none [-]; range [0, inf]; read by controller
          a_hat_max: [0.0, 0.0, 0.5]
        amfc3:
          # gains.tracking.amfc3 (Lemma-1, diagonal of the 3x3 matrix) Q; range [1e-12, inf]; read by agent
          q: [1.0, 1.0, 1.0]
          # gains.tracking.amfc3 (Lemma-1, diagonal of the 3x3 matrix) R; range [1e-12, inf]; read by agent
          r: [1.0, 1.0, 1.0]
          # gains.tracking.amfc3 (Lemma-1, diagonal of the 3x3 matrix) gamma1; range [1e-12, inf]; read by agent
          gamma1: [0.01, 0.01, 0.01]
          # gains.tracking.amfc3 (Lemma-1, diagonal of the 3x3 matrix) gamma2; range [1e-12, inf]; read by agent
          gamma2: [0.01, 0.01, 0.01]
          # gains.tracking.amfc3 beta1 (leakage of g_hat) [-]; range [1e-12, inf]; read by agent
          beta1: 1.0
          # gains.tracking.amfc3 beta2 (leakage of A_hat) [-]; range [1e-12, inf]; read by agent
          beta2: 100.0
        amfc4:
          # gains.tracking.amfc4 (Lemma-1, diagonal of the 6x6 matrix) Q; range [1e-12, inf]; read by agent
          q: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
          # gains.tracking.amfc4 (Lemma-1, diagonal of the 6x6 matrix) R; range [1e-12, inf]; read by agent
          r: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
          # gains.tracking.amfc4 (Lemma-1, diagonal of the 6x6 matrix) gamma1; range [1e-12, inf]; read by agent
          gamma1: [1.0, 1.0, 1.0, 1000.0, 1000.0, 1000.0]
          # gains.tracking.amfc4 (Lemma-1, diagonal of the 6x6 matrix) gamma2; range [1e-12, inf]; read by agent
          gamma2: [1.0, 1.0, 1.0, 1000.0, 1000.0, 1000.0]
          # gains.tracking.amfc4 beta1 (leakage of g_hat) [-]; range [1e-12, inf]; read by agent
          beta1: 1.0
          # gains.tracking.amfc4 beta2 (leakage of A_hat) [-]; range [1e-12, inf]; read by agent
          beta2: 100.0
      baseline:
        # hold the reference start point for this long [s] (as tracking); range [0, inf]; read by controller
        reference_hold_s: 2.0
        # smooth (C2) start over this long [s] (as tracking); range [0, inf]; read by controller
        reference_blend_s: 6.0
        # continuity of the smooth start: 2 (C2) or 4 (C4) [-] (the reference of before issue 12); read by controller
        reference_blend_order: 2
        # shape the attitude reference over this long [s]; 0: a step at t = 0 (the reference of before issue 12); range [0, inf]; read by controller
        attitude_blend_s: 0.0
        # payload position P gain [1/s^2]; range [0, inf]; read by controller
        kp_pos: 2.0
        # payload position D gain [1/s]; range [0, inf]; read by controller
        kd_pos: 2.0
        # payload attitude P gain on the SO(3) error e_R (roll, pitch, yaw) [1/s^2]; range [0, inf]; read by controller
        kp_att: [2.0, 2.0, 6.0]
        # payload attitude D gain on omega_o (roll, pitch, yaw) [1/s]; range [0, inf]; read by controller
        kd_att: [2.0, 2.0, 2.0]
        # low-pass time constant of the published dq_i^d [s] (as tracking); range [1e-09, inf]; read by controller
        link_rate_tau: 0.05
        # link direction P gain [1/s^2] (w_n 3 rad/s); range [0, inf]; read by agent
        k_q: 9.0
        # link rate D gain [1/s] (damping 0.7); range [0, inf]; read by agent
        k_w: 4.2
        # drone attitude P gain on e_R (geometric, SO(3)) [1/s^2] (w_n 12 rad/s); range [0, inf]; read by agent
        k_r: 144.0
        # drone body-rate D gain [1/s] (damping 0.7); range [0, inf]; read by agent
        k_omega: 16.8
        # the baseline's model of the masses of drones 1..4 [kg] (nominal; NOT the simulator's drones.mass: a mistuned model when they differ); range [1e-06, inf]; read by agent
        assumed_drone_mass: [1.0, 1.0, 1.0, 1.0]
        # the baseline's model of every drone's inertia diagonal in base_link_frd [kg m^2] (nominal; not drones.inertia_*); range [1e-09, inf]; read by agent
        assumed_drone_inertia_diag: [0.08, 0.08, 0.14]
        kf:
          # link KF extra process noise std [m/s^2] (as tracking); range [0, inf]; read by agent
          sigma_acc_model: 0.0
          # link KF initial std of dq [1/s] (as tracking); range [1e-12, inf]; read by agent
          sigma_rate_init: 0.05
