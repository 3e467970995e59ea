"""The project's parameters: one schema, one YAML file, read the same way by every mode.

Every parameter of the scenario and the controllers is declared once here, in
:data:`SCHEMA`, with its default (the paper's value), unit, allowed range, whether it is a
physical constant (read-only in the nodes) and which roles may read it:

- ``sim``: the simulator (the only role that knows the drones' mass and inertia),
- ``controller``: the payload controller (knows the payload's mass, inertia, geometry),
- ``agent``: a drone agent (onboard information only: no drone mass or inertia).

The YAML file (``payload_bringup/config/payload_transport.yaml``) is a ROS 2 parameter file
(``/**: ros__parameters:`` with nested groups); nested keys become dotted parameter names
(``payload.mass``), exactly as rclpy reads them. :func:`load_files` reads such files for the
in-process mode and the tests; the nodes get the same values through ``--params-file``.

Controller gains exist three times, as ``gains.paper.*``, ``gains.tracking.*`` and
``gains.baseline.*`` (the model-based scheme of the paper's refs [8], [9]); the string
parameter ``controller`` selects one. :func:`gains_view` returns the selected group with the
prefix removed, and it is the only way the cores read gains: so ``gains.baseline.
assumed_drone_mass`` / ``assumed_drone_inertia_diag`` (the baseline's own model of the drones,
role ``agent``) reach a drone agent only when ``controller`` is ``baseline``
(``payload_common/test/test_params.py``). The simulator's ``drones.*`` stay sim-only.

No ROS import here (``payload_common.ros.ros_params`` does the rclpy side).
"""
from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import yaml

from payload_common import validate

SIM, CTRL, AGENT = 'sim', 'controller', 'agent'
ALL = (SIM, CTRL, AGENT)
CONTROLLERS = ('paper', 'tracking', 'baseline')
# Nominal drones (Sec. IV): the simulator's defaults and the baseline's assumed model.
DRONE_MASS_NOMINAL = [1.0, 1.0, 1.0, 1.0]
DRONE_INERTIA_NOMINAL = [0.08, 0.08, 0.14]
TIMINGS = ('lockstep', 'realtime')
BACKENDS = ('compiled', 'reference')


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: dotted name, default, description (with unit), range, roles."""

    name: str
    default: object
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False
    roles: tuple = ALL
    choices: tuple = ()

    def check(self, value) -> object:
        """Return ``value`` converted to the default's type; raise ValueError when invalid."""
        d = self.default
        try:
            if isinstance(d, bool):
                if not isinstance(value, bool):
                    raise TypeError
                return value
            if isinstance(d, int):
                if isinstance(value, bool) or not float(value).is_integer():
                    raise TypeError
                v = int(value)
            elif isinstance(d, float):
                v = float(value)
            elif isinstance(d, str):
                if not isinstance(value, str):
                    raise TypeError
                v = value
            else:
                v = [float(x) for x in value]
                if len(d) and len(v) != len(d):
                    raise ValueError(f'parameter {self.name!r} must have {len(d)} elements '
                                     f'({self.description}), got {len(v)}')
        except (TypeError, ValueError) as exc:
            if isinstance(exc, ValueError) and 'elements' in str(exc):
                raise
            raise ValueError(f'parameter {self.name!r} must be {type(d).__name__} '
                             f'({self.description}), got {value!r}') from None
        values = v if isinstance(v, list) else [v] if isinstance(v, (int, float)) else []
        for x in values:
            try:
                validate.finite(self.name, x)
            except ValueError:
                raise ValueError(f'parameter {self.name!r} must be finite, got {value!r}') \
                    from None
            if (self.lo is not None and x < self.lo) or (self.hi is not None and x > self.hi):
                raise ValueError(f'parameter {self.name!r} = {value!r} is out of its allowed '
                                 f'range {self.range_text()} ({self.description})')
        if self.choices and v not in self.choices:
            raise ValueError(f'parameter {self.name!r} must be one of {self.choices}, '
                             f'got {v!r}')
        return v

    def range_text(self) -> str:
        lo = '-inf' if self.lo is None else f'{self.lo:g}'
        hi = 'inf' if self.hi is None else f'{self.hi:g}'
        return f'[{lo}, {hi}]'


def _amfc(prefix: str, n: int, q, r, gamma1, gamma2, beta1, beta2, roles) -> list:
    text = f'{prefix} (Lemma-1, diagonal of the {n}x{n} matrix)'
    return [
        ParamSpec(f'{prefix}.q', [float(v) for v in q], f'{text} Q', 1e-12, None, roles=roles),
        ParamSpec(f'{prefix}.r', [float(v) for v in r], f'{text} R', 1e-12, None, roles=roles),
        ParamSpec(f'{prefix}.gamma1', [float(v) for v in gamma1], f'{text} gamma1', 1e-12, None,
                  roles=roles),
        ParamSpec(f'{prefix}.gamma2', [float(v) for v in gamma2], f'{text} gamma2', 1e-12, None,
                  roles=roles),
        ParamSpec(f'{prefix}.beta1', float(beta1), f'{prefix} beta1 (leakage of g_hat) [-]',
                  1e-12, None, roles=roles),
        ParamSpec(f'{prefix}.beta2', float(beta2), f'{prefix} beta2 (leakage of A_hat) [-]',
                  1e-12, None, roles=roles),
    ]


def _gains(name: str, tracking: bool) -> list:
    g = f'gains.{name}'
    specs = [
        ParamSpec(f'{g}.k_p', 1.0, 'position P gain k_p [1/s]', 0.0, None, roles=(CTRL,)),
        ParamSpec(f'{g}.k_a', 1.0, 'attitude P gain k_a [1/s]', 0.0, None, roles=(CTRL,)),
        ParamSpec(f'{g}.k_a_yaw', 1.0 if tracking else 0.0, 'attitude P gain of the yaw '
                  'axis [1/s], 0 = k_a; tracking: 1.0, yaw stiffness from the angle loop, not '
                  'from the A_hat drift of AMFC-2 (docs/decisions.md section 8: 3; 1.5 with the '
                  'own-weight feed-forward, 1.0 with the agents carrying their turn with the '
                  'payload, weight_ff_turn: a near-unit yaw plant, section 12 "Yaw")', 0.0, None,
                  roles=(CTRL,)),
        ParamSpec(f'{g}.k_q', 10.0, 'link direction P gain k_q [1/s]', 0.0, None,
                  roles=(AGENT,)),
        ParamSpec(f'{g}.vel_ff_gain', 1.0 if tracking else 0.0,
                  'c_v: reference velocity feed-forward into the AMFC-1 set-point (errata 12) '
                  '[-]', 0.0, None, roles=(CTRL,)),
        ParamSpec(f'{g}.acc_ff_gain', 0.0, 'c_a: reference '
                  'acceleration feed-forward added to X^d (errata 14) [-]; 0 when the agents '
                  'carry their own inertia (weight_ff; docs/decisions.md section 12)', 0.0,
                  None, roles=(CTRL,)),
        ParamSpec(f'{g}.dxd_source', 'analytic', 'AMFC-1/2 dx_d: analytic (chain rule) or '
                  'levant (super-twisting differentiator, errata 9)', roles=(CTRL,),
                  choices=('analytic', 'levant')),
        ParamSpec(f'{g}.levant.k1', 10.0, 'controller Levant gain k1', 1e-12, None,
                  roles=(CTRL,)),
        ParamSpec(f'{g}.levant.k2', 1.0, 'controller Levant gain k2', 1e-12, None,
                  roles=(CTRL,)),
        ParamSpec(f'{g}.levant.smoothing', 0.01, 'controller Levant boundary layer eps of '
                  'sat(s/eps) (payload_common.levant)', 1e-12, None, roles=(CTRL,)),
        ParamSpec(f'{g}.link_rate_ff', tracking, 'publish a filtered finite-difference dq_i^d '
                  '(else zeros); tracking: on, removes the link lag behind the rotating q_i^d '
                  '(docs/decisions.md section 7)', roles=(CTRL,)),
        ParamSpec(f'{g}.link_rate_tau', 0.05, 'low-pass time constant of dq_i^d [s]', 1e-9,
                  None, roles=(CTRL,)),
        ParamSpec(f'{g}.formation_mode', 'paper', 'k1, k2 of eq. (20): paper (equal split of '
                  'eq. 19) or exact (Newton solve, errata 6)', roles=(CTRL,),
                  choices=('paper', 'exact')),
        ParamSpec(f'{g}.reference_hold_s', 2.0 if tracking else 0.0,
                  'hold the reference start point for this long [s] (errata 12)', 0.0, None,
                  roles=(CTRL,)),
        ParamSpec(f'{g}.reference_blend_s', 6.0 if tracking else 0.0,
                  'smooth (C2) start: blend from the hold point into the trajectory over '
                  'this long [s]; 0 starts on the trajectory', 0.0, None, roles=(CTRL,)),
        ParamSpec(f'{g}.reference_blend_order', 4 if tracking else 2, 'continuity of the '
                  'smooth start: 2 (C2, quintic) or 4 (C4, nonic: the fed-forward jerk and '
                  'snap stay continuous, docs/decisions.md section 12) [-]', roles=(CTRL,),
                  choices=(2, 4)),
        ParamSpec(f'{g}.attitude_blend_s', 4.5 if tracking else 0.0, 'shape the attitude '
                  'reference (reference.yaw) from the level start over this long, from t = 0, '
                  'with its rate and acceleration fed forward [s]; 0: a step at t = 0 (the '
                  'paper)', 0.0, None, roles=(CTRL,)),
    ]
    ff_modes = ('none', 'analytic', 'levant', 'filtered')
    specs += [
        ParamSpec(f'{g}.u_par_mode', 'desired', 'parallel force: projected (-f_d (q.q_d) q), '
                  'along_link (-f_d q) or desired (-f_d q_d: keeps the tension stiffness, '
                  'docs/decisions.md)', roles=(AGENT,),
                  choices=('projected', 'along_link', 'desired')),
        ParamSpec(f'{g}.ff3.mode', 'analytic', 'AMFC-3 dx_d source: none | analytic | levant '
                  '| filtered (errata 9)', roles=(AGENT,), choices=ff_modes),
        ParamSpec(f'{g}.ff4_angle.mode', 'levant', 'AMFC-4 angle-channel dx_d source',
                  roles=(AGENT,), choices=ff_modes[:1] + ff_modes[2:]),
        ParamSpec(f'{g}.ff4_rate.mode', 'none', 'AMFC-4 rate-channel dx_d source',
                  roles=(AGENT,), choices=ff_modes[:1] + ff_modes[2:]),
    ]
    for ff in ('ff3', 'ff4_angle', 'ff4_rate'):
        specs += [
            ParamSpec(f'{g}.{ff}.k1', 10.0, f'{ff} Levant gain k1 [unit^0.5/s]', 1e-12, None,
                      roles=(AGENT,)),
            ParamSpec(f'{g}.{ff}.k2', 1.0, f'{ff} Levant gain k2 [unit/s^2]', 1e-12, None,
                      roles=(AGENT,)),
            ParamSpec(f'{g}.{ff}.eps', 0.01, f'{ff} Levant boundary layer eps of sat(s/eps) '
                      '[unit]', 1e-12, None, roles=(AGENT,)),
            ParamSpec(f'{g}.{ff}.tau', 0.02, f'{ff} filtered-derivative time constant [s]',
                      1e-12, None, roles=(AGENT,)),
        ]
    specs += [
        ParamSpec(f'{g}.weight_ff', tracking, 'own-weight feed-forward: each agent '
                  'estimates its weight (and the take-over thrust) onboard from its '
                  'perpendicular Newton law (least squares) and adds it to its force; '
                  'tracking: on (docs/decisions.md section 12)', roles=(AGENT,)),
        ParamSpec(f'{g}.weight_ff_tau', 0.5, 'forgetting time constant of the own-weight '
                  'estimate [s]', 1e-3, None, roles=(AGENT,)),
        ParamSpec(f'{g}.weight_ff_accel', True, 'the own-weight feed-forward also carries '
                  'the drone\'s own inertia as it moves with the payload, u += m_hat ddp_o '
                  '(docs/decisions.md section 12)', roles=(AGENT,)),
        ParamSpec(f'{g}.weight_ff_turn', tracking, 'the own-weight feed-forward also '
                  'carries the drone\'s own inertia as it turns with the payload, u += m_hat '
                  '(dw x r_i + w x (w x r_i)), r_i = R_o rho_i - l q_i, from the transmitted '
                  'payload rates (docs/decisions.md section 12, "Yaw")', roles=(AGENT,)),
        ParamSpec(f'{g}.amfc3_norm_kg', 1.0 if tracking else 0.0, 'with weight_ff: scale '
                  'the AMFC-3 output by m_hat / this mass, so the link loop (input gain '
                  '1/(m l)) has the gain of this drone whatever the own mass; tracking: 1 kg, '
                  'the paper\'s drone (docs/decisions.md section 12) [kg]; 0 = off (B = I)', 0.0,
                  None, roles=(AGENT,)),
        ParamSpec(f'{g}.kf.sigma_acc_model', 0.0, 'link KF extra process noise std '
                  '[m/s^2]', 0.0, None, roles=(AGENT,)),
        ParamSpec(f'{g}.kf.sigma_rate_init', 0.005 if tracking else 0.05, 'link KF initial '
                  'std of dq [1/s]; tracking: 0.005, the take-over is at rest (0.05 let the '
                  'first second\'s noisy link rates kick the payload yaw to 0.02 rad, '
                  'docs/decisions.md section 12)', 1e-12, None, roles=(AGENT,)),
    ]
    # tracking, section 12: lateral Q of AMFC-1 0.25 (was 1). With the drones carrying their
    # own weight and inertia the payload answers X^d fully (was m_o / (m_o + sum m_i)) and
    # q_i^d turns further per unit of force, so the velocity loop's x/y gain (Lemma-1:
    # ~3.5 at Q = 1, ~2.2 at Q = 0.25) is brought back to what it had on the old plant; at
    # Q = 1 the payload-translation / link-swing mode of slow (inertia x2) drones grew.
    q1 = [0.25, 0.25, 1.0] if tracking else [1.0] * 3
    specs += _amfc(f'{g}.amfc1', 3, q1, [1] * 3, [1e3] * 3, [1e3] * 3, 1.0, 1.0, (CTRL,))
    specs += _amfc(f'{g}.amfc2', 3, [1] * 3, [1] * 3, [1e3] * 3, [1e3] * 3, 1.0, 1e-3, (CTRL,))
    # tracking: projection A_hat_yaw <= 1.5 in AMFC-2 (with k_a_yaw = 3). The yaw actuator
    # (drones moving sideways) has a gain ~0.06-0.1 at 1 rad/s and reaches -180 deg at
    # ~14 rad/s; with beta2 = 1e-3 the yaw A_hat drifts up on every oscillation
    # (P sigma (sigma - x) > 0) and the rate gain ~ 1 + 1.5 A_hat passes that phase
    # crossover (1.5 kg / J x2 drones diverged at 11.3 s; docs/decisions.md section 8).
    # section 12: with weight_ff 0.5 (was 1.5), since the commanded link forces drop to the
    # payload's share (without weight_ff use 1.5: 1.5 kg / J x2 yaw 0.095 rad with 0.5).
    specs += [ParamSpec(f'{g}.amfc2.a_hat_max', [0.0, 0.0, 0.5] if tracking else [0.0] * 3,
                        'AMFC-2 projection bound of A_hat per channel (roll, pitch, yaw), '
                        '0 = none [-]', 0.0, None, roles=(CTRL,))]
    # tracking: beta2 = 100 (strong A_hat leakage) in AMFC-3 and AMFC-4 bounds the A_hat
    # drift of Lemma-1 (equilibrium nu = P sigma (sigma - x) / beta2): AMFC-3 carries the
    # drone weight's perpendicular part with a persistent sigma (A_hat grew to ~2, heavy
    # drones diverged), AMFC-4's rate channels turn it into a cubic gain that breaks the
    # 5 ms discrete loop on light, low-inertia drones (docs/decisions.md section 7).
    a_beta2 = 100.0 if tracking else 1.0
    specs += _amfc(f'{g}.amfc3', 3, [1] * 3, [1] * 3, [0.01] * 3, [0.01] * 3, 1.0, a_beta2,
                   (AGENT,))
    specs += _amfc(f'{g}.amfc4', 6, [1] * 6, [1] * 6, [1, 1, 1, 1e3, 1e3, 1e3],
                   [1, 1, 1, 1e3, 1e3, 1e3], 1.0, a_beta2, (AGENT,))
    return specs


def _baseline_gains() -> list:
    """``gains.baseline.*``: the model-based scheme of refs [8], [9] (docs/comparison.md).

    Tuning (nominal case only, then left alone): the payload loops have the closed-loop
    poles of the ``tracking`` cascade linearised (P gain 1 around an AMFC velocity loop of
    gain ~2: ``s^2 + 2 s + 2``, w_n 1.4 rad/s, damping 0.71; yaw with ``k_a_yaw = 3``:
    ``s^2 + 2 s + 6``); each inner loop is about four times faster than the loop it serves,
    damping 0.7, and the drone attitude about three times below the motors' bandwidth
    (1 / 30 ms): drone attitude w_n 12 rad/s, links w_n 3 rad/s. (The first tuning, for ideal
    actuators, had 25 and 6 rad/s; with the rotor model it fell at start-up,
    docs/comparison.md.)
    """
    g = 'gains.baseline'
    return [
        ParamSpec(f'{g}.reference_hold_s', 2.0, 'hold the reference start point for this '
                  'long [s] (as tracking)', 0.0, None, roles=(CTRL,)),
        ParamSpec(f'{g}.reference_blend_s', 6.0, 'smooth (C2) start over this long [s] (as '
                  'tracking)', 0.0, None, roles=(CTRL,)),
        ParamSpec(f'{g}.reference_blend_order', 2, 'continuity of the smooth start: 2 (C2) '
                  'or 4 (C4) [-] (the reference of before issue 12)', roles=(CTRL,),
                  choices=(2, 4)),
        ParamSpec(f'{g}.attitude_blend_s', 0.0, 'shape the attitude reference over this '
                  'long [s]; 0: a step at t = 0 (the reference of before issue 12)', 0.0, None,
                  roles=(CTRL,)),
        ParamSpec(f'{g}.kp_pos', 2.0, 'payload position P gain [1/s^2]', 0.0, None,
                  roles=(CTRL,)),
        ParamSpec(f'{g}.kd_pos', 2.0, 'payload position D gain [1/s]', 0.0, None,
                  roles=(CTRL,)),
        ParamSpec(f'{g}.kp_att', [2.0, 2.0, 6.0], 'payload attitude P gain on the SO(3) '
                  'error e_R (roll, pitch, yaw) [1/s^2]', 0.0, None, roles=(CTRL,)),
        ParamSpec(f'{g}.kd_att', [2.0, 2.0, 2.0], 'payload attitude D gain on omega_o '
                  '(roll, pitch, yaw) [1/s]', 0.0, None, roles=(CTRL,)),
        ParamSpec(f'{g}.link_rate_tau', 0.05, 'low-pass time constant of the published '
                  'dq_i^d [s] (as tracking)', 1e-9, None, roles=(CTRL,)),
        ParamSpec(f'{g}.k_q', 9.0, 'link direction P gain [1/s^2] (w_n 3 rad/s)', 0.0, None,
                  roles=(AGENT,)),
        ParamSpec(f'{g}.k_w', 4.2, 'link rate D gain [1/s] (damping 0.7)', 0.0, None,
                  roles=(AGENT,)),
        ParamSpec(f'{g}.k_r', 144.0, 'drone attitude P gain on e_R (geometric, SO(3)) '
                  '[1/s^2] (w_n 12 rad/s)', 0.0, None, roles=(AGENT,)),
        ParamSpec(f'{g}.k_omega', 16.8, 'drone body-rate D gain [1/s] (damping 0.7)', 0.0,
                  None, roles=(AGENT,)),
        ParamSpec(f'{g}.assumed_drone_mass', list(DRONE_MASS_NOMINAL), 'the baseline\'s '
                  'model of the masses of drones 1..4 [kg] (nominal; NOT the simulator\'s '
                  'drones.mass: a mistuned model when they differ)', 1e-6, None,
                  roles=(AGENT,)),
        ParamSpec(f'{g}.assumed_drone_inertia_diag', list(DRONE_INERTIA_NOMINAL),
                  'the baseline\'s model of every drone\'s inertia diagonal in '
                  'base_link_frd [kg m^2] (nominal; not drones.inertia_*)', 1e-9, None,
                  roles=(AGENT,)),
        ParamSpec(f'{g}.kf.sigma_acc_model', 0.0, 'link KF extra process noise std '
                  '[m/s^2] (as tracking)', 0.0, None, roles=(AGENT,)),
        ParamSpec(f'{g}.kf.sigma_rate_init', 0.05, 'link KF initial std of dq [1/s] (as '
                  'tracking)', 1e-12, None, roles=(AGENT,)),
    ]


SCHEMA_LIST = [
    # Run
    ParamSpec('rate_hz', 200.0, 'control rate of the lockstep graph [Hz]', 1.0, 5000.0,
              read_only=True),
    ParamSpec('duration_s', 60.0, 'flight duration [s] (sim time)', 0.0, None, roles=(SIM,)),
    ParamSpec('seed', 0, 'seed of the one noise generator of the simulator', 0, None,
              roles=(SIM,)),
    ParamSpec('controller', 'tracking', 'controller configuration: paper | tracking | '
              'baseline (model-based PD + pseudo-inverse of refs [8], [9], docs/comparison.md; '
              'the simulator only records it)', choices=CONTROLLERS),
    # Physics (the simulator's truth; the controller is told the payload's values)
    ParamSpec('gravity', 9.81, 'gravity g_e [m/s^2] (NED: +z is down)', 0.0, None,
              read_only=True),
    ParamSpec('payload.mass', 5.0, 'payload mass m_o [kg]', 1e-6, None, read_only=True,
              roles=(SIM, CTRL)),
    ParamSpec('payload.inertia_diag', [0.83, 0.83, 0.83],
              'payload inertia J_o diagonal in payload_frd [kg m^2]', 1e-9, None,
              read_only=True, roles=(SIM, CTRL)),
    ParamSpec('payload.joint_offset_x', 1.0, 'd1: joints of links 1, 2 at [+-d1, 0, 0] in '
              'payload_frd [m]', 1e-6, None, read_only=True),
    ParamSpec('payload.joint_offset_y', 1.0, 'd2: joints of links 3, 4 at [0, +-d2, 0] in '
              'payload_frd [m]', 1e-6, None, read_only=True),
    ParamSpec('link.length', 2.0, 'length l of every rigid link [m]', 1e-6, None,
              read_only=True),
    ParamSpec('drones.mass', list(DRONE_MASS_NOMINAL), 'mass m_i of drones 1..4 [kg] (sim only)',
              1e-6, None, read_only=True, roles=(SIM,)),
    ParamSpec('drones.inertia_diag', list(DRONE_INERTIA_NOMINAL),
              'drone inertia J_i diagonal in base_link_frd [kg m^2] (sim only)', 1e-9, None,
              read_only=True, roles=(SIM,)),
    ParamSpec('drones.inertia_scale', [1.0, 1.0, 1.0, 1.0],
              'per-drone factor on drones.inertia_diag [-] (sim only)', 1e-6, None,
              read_only=True, roles=(SIM,)),
    # Actuators (payload_sim/actuators.py, payload_common/rotors.py): four rotors per drone.
    # Known to the simulator (the vehicle) and to each agent (its flight controller knows
    # its motors; not the mass or inertia). Sizing: docs/decisions.md, "Actuators".
    ParamSpec('actuators.enabled', True, 'rotor model on: mixer with saturation and motor '
              'lag (false: ideal actuators, the commands act unchanged, and the agents '
              'do not limit them)', read_only=True, roles=(SIM, AGENT)),
    ParamSpec('actuators.layout', 'x', 'rotor layout: x (rotors at 45 deg) or plus (on the '
              'body axes)', read_only=True, roles=(SIM, AGENT), choices=('x', 'plus')),
    ParamSpec('actuators.arm_length', 0.45, 'distance from the drone centre to each rotor '
              'axis [m]', 1e-3, 10.0, read_only=True, roles=(SIM, AGENT)),
    ParamSpec('actuators.yaw_torque_coefficient', 0.016, 'rotor drag torque per unit '
              'thrust k_m [m]', 1e-6, 1.0, read_only=True, roles=(SIM, AGENT)),
    ParamSpec('actuators.rotor_thrust_max', [12.5, 12.5, 12.5, 12.5], 'largest thrust of '
              'one rotor of drones 1..4 [N] (the smallest is 0)', 1e-3, None,
              read_only=True, roles=(SIM, AGENT)),
    ParamSpec('actuators.motor_time_constant', 0.03, 'first-order time constant of the '
              'rotor thrust [s] (0: instantaneous)', 0.0, 1.0, read_only=True,
              roles=(SIM, AGENT)),
    # Formation (Lemma-3, Remark 2)
    ParamSpec('formation.r_x', 3.0, 'desired x-distance r_x^d of drones 1-2 in payload_frd [m] '
              '(the simulator starts in this formation)', 1e-6, None, roles=(SIM, CTRL)),
    ParamSpec('formation.r_y', 3.0, 'desired y-distance r_y^d of drones 3-4 in payload_frd [m]',
              1e-6, None, roles=(SIM, CTRL)),
    # Reference trajectory of the payload, world_ned: per axis a sum of sinusoids
    # offset + sum_j amplitude_j sin(omega_j t + phase_j), after a hold and a smooth start.
    ParamSpec('reference.x.amplitude', [1.2], 'x: sinusoid amplitudes [m]', roles=(CTRL,)),
    ParamSpec('reference.x.omega', [0.2 * math.pi], 'x: angular frequencies [rad/s]',
              roles=(CTRL,)),
    ParamSpec('reference.x.phase', [0.0], 'x: phases [rad]', roles=(CTRL,)),
    ParamSpec('reference.x.offset', 0.0, 'x: offset [m]', roles=(CTRL,)),
    ParamSpec('reference.y.amplitude', [4.2], 'y: sinusoid amplitudes [m]', roles=(CTRL,)),
    ParamSpec('reference.y.omega', [0.1 * math.pi], 'y: angular frequencies [rad/s]',
              roles=(CTRL,)),
    ParamSpec('reference.y.phase', [0.5 * math.pi], 'y: phases [rad] (cos = sin + pi/2)',
              roles=(CTRL,)),
    ParamSpec('reference.y.offset', 0.0, 'y: offset [m]', roles=(CTRL,)),
    ParamSpec('reference.z.amplitude', [0.0], 'z: sinusoid amplitudes [m]', roles=(CTRL,)),
    ParamSpec('reference.z.omega', [0.0], 'z: angular frequencies [rad/s]', roles=(CTRL,)),
    ParamSpec('reference.z.phase', [0.0], 'z: phases [rad]', roles=(CTRL,)),
    ParamSpec('reference.z.offset', -0.5, 'z: offset [m] (NED: negative is up)',
              roles=(CTRL,)),
    ParamSpec('reference.yaw', 0.0, 'desired payload yaw [rad] (roll, pitch are zero)',
              roles=(CTRL,)),
    # Initial condition (the simulator starts at rest in the desired formation here)
    ParamSpec('initial.position', [0.0, 4.2, -0.5], 'initial payload position, world_ned [m]',
              roles=(SIM,)),
    # Sensors (Sec. IV; errata 11: sigma is a standard deviation per axis)
    ParamSpec('noise.rel_position_std', 0.01, 'relative position noise std per axis [m]',
              0.0, None),
    ParamSpec('noise.rel_acceleration_std', 0.01,
              'relative acceleration noise std per axis [m/s^2]', 0.0, None),
    ParamSpec('noise.payload_position_std', 0.0, 'payload position noise std [m]', 0.0, None,
              roles=(SIM,)),
    ParamSpec('noise.payload_velocity_std', 0.0, 'payload velocity noise std [m/s]', 0.0, None,
              roles=(SIM,)),
    ParamSpec('noise.payload_angular_velocity_std', 0.0,
              'payload angular velocity noise std [rad/s]', 0.0, None, roles=(SIM,)),
    ParamSpec('noise.payload_angular_acceleration_std', 0.0,
              'payload angular acceleration noise std [rad/s^2]', 0.0, None, roles=(SIM,)),
    ParamSpec('noise.payload_attitude_std', 0.0, 'payload attitude noise std (body rotation '
              'vector) [rad]', 0.0, None, roles=(SIM,)),
    ParamSpec('noise.payload_acceleration_std', 0.0, 'payload acceleration noise std '
              '[m/s^2]', 0.0, None, roles=(SIM,)),
    ParamSpec('noise.drone_attitude_std', 0.0, 'drone attitude noise std (body rotation '
              'vector) [rad]', 0.0, None, roles=(SIM,)),
    ParamSpec('noise.drone_angular_velocity_std', 0.0, 'drone body-rate noise std [rad/s]',
              0.0, None, roles=(SIM,)),
    # Simulator
    ParamSpec('sim.substeps', 1, 'integrator sub-steps per control period [-]', 1, 1000,
              roles=(SIM,)),
    ParamSpec('sim.backend', 'compiled', 'the per-step maths of the simulator (eq. 1 and its '
              'RK4 step, the sensors, the rotor model): compiled (numba kernels of '
              'payload_sim/kernels.py, compiled ahead at set-up) or reference (the readable '
              'numpy forms of dynamics.py, sensors.py, actuators.py that the docs cite); the '
              'two agree to round-off (1e-12 on every state over a 60 s flight, tested)',
              read_only=True, roles=(SIM,), choices=BACKENDS),
    ParamSpec('control.backend', 'compiled', 'the per-step maths of the payload controller '
              'and the drone agents (paper, tracking): compiled (numba kernels of '
              'payload_controller/control_kernels.py and drone_agent/agent_kernels.py, '
              'compiled ahead at set-up) or reference (the readable forms of '
              'payload_control.py, pinv.py, agent_control.py, link_kf.py that the docs cite); '
              'the two agree to round-off (tested); the baseline has one form',
              read_only=True, roles=(CTRL, AGENT), choices=BACKENDS),
    ParamSpec('sim.command_timeout_s', 2.0, 'wall time to wait for the four commands of a '
              'step before reporting a timeout [s]', 0.01, None, roles=(SIM,)),
    ParamSpec('sim.clock_period_steps', 10, 'publish /clock every this many steps (and at the '
              'last step); 10 is 20 Hz of sim time at 200 Hz. Lockstep nodes use the stamps '
              'of their inputs, so only ROS time (logs, stamps of side topics, bag times) '
              'moves in these increments [steps]', 1, 10000, roles=(SIM,)),
    ParamSpec('sim.max_timeouts', 3, 'consecutive timeouts after which the simulator gives '
              'up and finishes with an error [-]', 1, None, roles=(SIM,)),
    # Real-time mode (./fly --timing realtime, docs/realtime.md)
    ParamSpec('timing', 'lockstep', 'lockstep: every node computes step k once all its inputs '
              'stamped k are there (deterministic); realtime: the simulator ticks at the wall '
              'clock pace of rate_hz and never waits, every node computes on its own trigger '
              'with the newest inputs it has', choices=TIMINGS),
    ParamSpec('sim.command_hold_s', 0.05, 'real time: a drone command older than this is '
              'held as it is by the drone\'s own flight controller (counted as a fallback) [s]',
              0.001, 10.0, roles=(SIM,)),
    ParamSpec('sim.failsafe_level_s', 0.5, 'real time: a drone command older than this makes '
              'the drone\'s own flight controller level its attitude and keep its last thrust '
              '(Crazyflie: 0.5 s) [s]; >= sim.command_hold_s', 0.001, 60.0, roles=(SIM,)),
    ParamSpec('sim.realtime_factor', 1.0, 'real time: sim time per wall time; 1 is the '
              'vehicles\' pace, below 1 a slowed clock for a machine that cannot keep rate_hz '
              '(a test aid: the wall-time figures are then not those of the vehicles; scale '
              'radio.deadline_s with it) [-]', 0.01, 1.0, roles=(SIM,)),
    ParamSpec('sim.failsafe_level_bandwidth', 8.0, 'bandwidth w_n of the flight '
              'controller\'s levelling attitude loop (critically damped) [rad/s]', 0.1, 100.0,
              roles=(SIM,)),
    ParamSpec('agent.max_input_age_s', 1.0, 'real time: a radio input older than one period '
              'is extrapolated with its rates up to this age, then held (last desired link '
              'direction and force) [s]; >= 1 / rate_hz (1 s: all-links outages of 0.3-1 s '
              'fly with it, the hold loses them; docs/realtime.md)', 0.0, 10.0, roles=(AGENT,)),
    ParamSpec('radio.deadline_s', 0.02, 'QoS deadline of the radio topics /drone_<i>/radio '
              '(a few periods); each miss is counted by the controller (offered) and the '
              'agent (requested) [s]', 0.001, 10.0, roles=(CTRL, AGENT)),
    # Visualization (/tf and /viz/scene, payload_common/scene.py)
    ParamSpec('viz.period_steps', 10, 'publish /tf and /viz/scene every this many control '
              'steps; 10 is 20 Hz of sim time at 200 Hz [steps]', 1, 10000, roles=(SIM, CTRL)),
    ParamSpec('viz.trail_s', 10.0, 'length of the payload trail in /viz/scene, and half width '
              'of the reference path window around now [s]', 0.0, 600.0, roles=(SIM, CTRL)),
    ParamSpec('viz.rotor_radius', 0.15, 'drawn rotor disc radius [m] (the rotors are drawn at '
              'actuators.arm_length in actuators.layout)', 1e-3, 10.0,
              roles=(SIM, CTRL)),
    ParamSpec('viz.line_width', 0.03, 'width of the drawn links, arms and paths [m]', 1e-4,
              1.0, roles=(SIM, CTRL)),
] + _gains('paper', False) + _gains('tracking', True) + _baseline_gains()

SCHEMA = {spec.name: spec for spec in SCHEMA_LIST}


def specs_for(role: str) -> list:
    """The parameters a role may read."""
    if role not in ALL:
        raise ValueError(f'unknown role {role!r}, expected one of {ALL}')
    return [s for s in SCHEMA_LIST if role in s.roles]


def defaults(role: str | None = None) -> dict:
    """``{name: default}`` for a role (or all parameters)."""
    specs = SCHEMA_LIST if role is None else specs_for(role)
    return {s.name: s.default for s in specs}


def _flatten(tree: dict, prefix: str = '') -> dict:
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(_flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


_SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def parse_param_text(text: str, node_names=('/**',), source: str = 'parameters') -> dict:
    """Flat ``{dotted name: value}`` of the matching sections of a ROS 2 parameter file's
    text (``node_names=None``: every section), unchecked.

    Parsed with libyaml's scanner where PyYAML has it (``CSafeLoader``: the same safe
    constructors and resolvers, 0.4 s less of ``./fly``'s start-up for the bringup file
    on the project's machine than the pure-Python scanner)."""
    try:
        doc = yaml.load(text, Loader=_SAFE_LOADER) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f'cannot parse {source}: {exc}') from None
    if not isinstance(doc, dict):
        raise ValueError(f'{source}: not a ROS 2 parameter file')
    flat = {}
    for section, body in doc.items():
        if node_names is None or section in node_names or section.lstrip('/') in node_names:
            if not isinstance(body, dict) or 'ros__parameters' not in body:
                raise ValueError(f'{source}: section {section!r} has no ros__parameters')
            flat.update(_flatten(body['ros__parameters']))
    return flat


def read_param_file(path: str | pathlib.Path, node_names=('/**',)) -> dict:
    """Flat ``{dotted name: value}`` of a ROS 2 parameter file's matching sections."""
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f'cannot read parameter file {path}: {exc}') from None
    return parse_param_text(text, node_names, str(path))


def resolve(values: dict, role: str | None = None, strict: bool = True) -> dict:
    """Defaults overlaid with ``values``, each checked against :data:`SCHEMA`.

    Unknown names raise ValueError (a typo must not be ignored) when ``strict``.
    """
    out = defaults(role)
    for name, value in values.items():
        spec = SCHEMA.get(name)
        if spec is None:
            if strict:
                raise ValueError(f'unknown parameter {name!r} (see payload_common.params)')
            continue
        if role is not None and role not in spec.roles:
            continue
        out[name] = spec.check(value)
    return out


def load_files(paths, overrides: dict | None = None, role: str | None = None) -> dict:
    """Read parameter files in order (later ones overlay), then ``overrides``; check all."""
    values = {}
    for path in paths:
        values.update(read_param_file(path))
    values.update(overrides or {})
    return resolve(values, role)


def gains_view(flat: dict) -> dict:
    """The selected controller's gains, ``gains.<controller>.`` stripped from the names."""
    prefix = f'gains.{flat["controller"]}.'
    return {k[len(prefix):]: v for k, v in flat.items() if k.startswith(prefix)}


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return f"'{value}'"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return '[' + ', '.join(repr(float(v)) for v in value) + ']'


def schema_yaml() -> str:
    """The default parameter file, generated from :data:`SCHEMA` (one source of defaults).

    ``payload_bringup/config/payload_transport.yaml`` is this text; a test keeps them equal.
    """
    lines = ['# Parameters of the cooperative payload transport (ROS 2 parameter file).',
             '# Generated from payload_common/params.py by tools/gen_params_yaml.py: edit the',
             '# schema there, not this file. Read by every node (--params-file) and by',
             '# ./fly --mode inprocess. Units and ranges are in the comments.',
             '/**:', '  ros__parameters:']
    opened: list = []
    for spec in SCHEMA_LIST:
        parts = spec.name.split('.')
        groups, leaf = parts[:-1], parts[-1]
        common = 0
        while common < min(len(opened), len(groups)) and opened[common] == groups[common]:
            common += 1
        for depth in range(common, len(groups)):
            lines.append('    ' + '  ' * depth + f'{groups[depth]}:')
        opened = groups
        indent = '    ' + '  ' * len(groups)
        rng = '' if spec.lo is None and spec.hi is None else f'; range {spec.range_text()}'
        ro = '; read-only' if spec.read_only else ''
        roles = ','.join(spec.roles)
        lines.append(f'{indent}# {spec.description}{rng}{ro}; read by {roles}')
        lines.append(f'{indent}{leaf}: {_yaml_value(spec.default)}')
    return '\n'.join(lines) + '\n'


def params_file_text(flat: dict) -> str:
    """Resolved values as one ROS 2 parameter file (``/**``), groups nested by the dots.

    What ``./fly`` passes to every node (``--params-file``) and what the simulator
    publishes on /sim/params, so that a bag says how it was flown.
    """
    tree: dict = {}
    for name, value in flat.items():
        node = tree
        *groups, leaf = name.split('.')
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = list(value) if isinstance(value, (list, tuple)) else value
    return yaml.safe_dump({'/**': {'ros__parameters': tree}}, sort_keys=False)
