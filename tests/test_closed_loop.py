"""Closed-loop flights of the full scheme (in-process cores, no ROS graph).

The unmarked tests fly short pieces of the paper's Sec. IV scenario (seed 0) and assert
bounds consistent with the 60 s targets (docs/decisions.md, "Measured metrics"); the
``slow`` ones fly longer and check the settled-window targets themselves.

The key regression: with the literal eq. (2) ``u_par`` along the *actual* link
(``u_par_mode='projected'``) the scheme diverges within a few seconds (paper gains: ~2 s);
with ``'desired'`` (the default) it flies (docs/decisions.md, "u_par").

Section 7 of docs/decisions.md (``tracking``: A_hat leakage ``beta2 = 100`` in AMFC-3/4 and
the link-rate feed-forward) has its own regressions: heavy drones (1.5 kg, diverged at
10.7 s), light low-inertia drones (0.7 kg, J x0.5, diverged at 0.13 s), the bounded AMFC-3
``A_hat`` and the published ``dq_i^d``. Section 8 (yaw: ``k_a_yaw = 3``, AMFC-2 yaw
``A_hat <= 1.5``): 1.5 kg drones with inertia x2 (diverged at 11.3 s). Those causes are
shown with the configuration of that time (:data:`BEFORE_S12`: ideal actuators, no own-weight
feed-forward); section 12 (rotor limits and motor lag on, C4 start, shaped attitude, the
agents' own-weight and inertia feed-forward) has the start-up sag, the torque after the
start and the onboard mass estimate.
"""
import pathlib

import numpy as np
import pytest

from payload_bringup import inprocess, metrics
from payload_common import params, so3

YAML = (pathlib.Path(__file__).resolve().parents[1]
        / 'ros_ws/src/payload_bringup/config/payload_transport.yaml')


# The paper's analysis has ideal actuators; its gains do not stand the 30 ms motors
# (test_paper_gains_with_the_rotor_model_diverge), so the paper runs switch the rotor model off.
IDEAL = {'actuators.enabled': False}

# tracking as it was before docs/decisions.md section 12 (the causes of sections 7 and 8)
BEFORE_S12 = {'actuators.enabled': False, 'gains.tracking.weight_ff': False,
              'gains.tracking.acc_ff_gain': 1.0, 'gains.tracking.k_a_yaw': 3.0,
              'gains.tracking.amfc2.a_hat_max': [0.0, 0.0, 1.5],
              'gains.tracking.amfc1.q': [1.0] * 3, 'gains.tracking.kf.sigma_rate_init': 0.05,
              'gains.tracking.reference_blend_order': 2, 'gains.tracking.attitude_blend_s': 0.0}

HEAVY_SLOW = {'drones.mass': [1.5] * 4, 'drones.inertia_scale': [2.0] * 4}

# the tracking defaults at the merge of section 12 (own-weight feed-forward off, rotor model,
# C4 start and shaped attitude on)
NO_WEIGHT_FF = {'gains.tracking.weight_ff': False, 'gains.tracking.acc_ff_gain': 1.0,
                'gains.tracking.k_a_yaw': 3.0, 'gains.tracking.amfc2.a_hat_max': [0.0, 0.0, 1.5],
                'gains.tracking.amfc1.q': [1.0] * 3, 'gains.tracking.kf.sigma_rate_init': 0.05}
# weight_ff as it was at that merge (on by --set): none of the section-12 loop fixes
MERGE_WEIGHT_FF = {'gains.tracking.amfc3_norm_kg': 0.0, 'gains.tracking.k_a_yaw': 3.0,
                   'gains.tracking.amfc1.q': [1.0] * 3, 'gains.tracking.kf.sigma_rate_init': 0.05,
                   'gains.tracking.weight_ff_turn': False}


def _flat(ctrl: str, duration: float, **over):
    return params.load_files([YAML], {'controller': ctrl, 'duration_s': duration, 'seed': 0,
                                      **over})


def _fly(ctrl: str, duration: float, **over):
    return inprocess.run(_flat(ctrl, duration, **over))


def _metrics(log, t_from: float):
    s = metrics.FlightSeries(
        t=log.t, pos_world=log.pos, att_payload=log.quat, pos_ref_world=log.ref_pos,
        pos_drone_world=log.drone_pos, q1_world=log.q[:, 0], q1_est_world=log.q_hat[:, 0],
        q1_des_world=log.q_des[:, 0], dq1_world=log.dq[:, 0], dq1_est_world=log.dq_hat[:, 0],
        thrust=log.thrust, torque_body=log.torque_body)
    return metrics.compute_metrics(s, t_from=t_from)


def test_paper_configuration_flies_and_holds_formation():
    """paper gains, 10 s, ideal actuators (:data:`IDEAL`): no divergence (it used to diverge
    at ~2 s); after the start-up sag (errata 13) the formation, attitude and observer are
    within the 60 s targets."""
    log = _fly('paper', 10.0, **IDEAL)
    assert log.failure == ''
    m = _metrics(log, t_from=5.0)
    assert max(m.euler_max_abs) <= 0.025
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.1
    assert m.q1_err_rms <= 1e-3


def test_tracking_configuration_converges():
    """tracking gains, 14 s (the reference starts moving after the 2 s hold and is on the
    trajectory from 8 s): bounded tracking error, attitude and formation; inside the rotor
    limits after the first second, and the end of the C4 blend (8 s) does not show in the
    torques (it was a 6 N m spike with the C2 blend)."""
    log = _fly('tracking', 14.0)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert m.pos_err_max <= 0.02
    assert max(m.euler_max_abs) <= 0.02       # 0.0171 rad (pitch) at 10-14 s, measured
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.015
    assert m.q1_err_rms <= 1e-3
    after = log.t >= 1.0
    assert not np.any(log.cmd_saturated[after]) and np.nansum(log.saturated[after]) == 0
    assert np.max(np.abs(log.torque_body[after])) <= 0.5


def _cores_after(seconds: float, **over):
    """Fly the cores for ``seconds``; return them (agent states included) at the end."""
    from drone_agent import agent_control
    from payload_bringup.inprocess import agent_inputs, build, controller_inputs
    from payload_controller import payload_control
    from payload_sim import simulator
    cores = build(_flat('tracking', seconds, **over))
    for _ in range(cores.sim_cfg.n_steps):
        meas = simulator.measure(cores.sim_cfg, cores.sim)
        t = cores.sim.t_ns(cores.sim_cfg) * 1e-9
        cores.ctrl_state, out = payload_control.step(
            cores.ctrl_cfg, cores.ctrl_state, controller_inputs(meas), t, cores.dt)
        cmds = []
        for i in range(4):
            cores.agent_states[i], o = agent_control.step(
                cores.agent_cfgs[i], cores.agent_states[i],
                agent_inputs(meas, out.links[i], i), cores.dt)
            cmds.append(o)
        cores.sim = simulator.advance(cores.sim_cfg, cores.sim,
                                      np.array([o.thrust for o in cmds]),
                                      np.array([o.torque_body for o in cmds]))
    return cores


def test_each_agent_estimates_its_own_unknown_mass_onboard():
    """Section 12: drones of four different masses (not told to anyone but the simulator);
    after one second each agent's least-squares weight estimate is within 2 % of its mass."""
    masses = [0.7, 1.5, 1.0, 1.3]
    cores = _cores_after(1.0, **{'drones.mass': masses})
    est = [s.weight.mass for s in cores.agent_states]
    np.testing.assert_allclose(est, masses, rtol=0.02)


def test_start_up_sag_is_the_unknown_drone_weight():
    """Section 12: the start-up sag (26 cm, errata 13) is the drones' weight, which nobody
    carries until AMFC-1 has integrated it; with the onboard weight estimate (weight_ff, the
    default) it stays below 5 cm, without it above 15 cm."""
    def sag(**over):
        log = _fly('tracking', 4.0, **over)
        assert log.failure == ''
        return float(np.max(np.linalg.norm(log.pos - log.ref_pos, axis=1)))
    assert sag() <= 0.05
    assert sag(**NO_WEIGHT_FF) > 0.15


def test_weight_feed_forward_without_the_amfc3_normalisation_loses_heavy_drones():
    """Section 12, mechanism (1): with the own weight carried, the link loop of AMFC-3
    (input gain 1/(m l), B = I in Lemma-1) is too slow on 1.5 kg drones and the payload's
    lateral mode (payload y against the x-pair links' sideways swing, ~5 rad/s) grows: the
    flight diverges before 10 s without amfc3_norm_kg (it was 8.4 s) and flies with it
    (test_tracking_heavy_drones_fly)."""
    log = _fly('tracking', 10.0, **{**MERGE_WEIGHT_FF, 'drones.mass': [1.5] * 4})
    assert log.failure != ''
    assert 5.0 < log.t[-1] < 10.0


def test_weight_feed_forward_with_the_old_yaw_stiffness_loses_slow_drones():
    """Section 12, mechanism (2): with the drones' weight off the PINV's link forces the
    yaw demand turns q_i^d ~1.8x further, so section 8's k_a_yaw = 3 (set for the old,
    weaker yaw actuator) puts the payload-yaw / tangential-link mode (~10 rad/s) of
    inertia-x2 drones past its margin; k_a_yaw = 1.5 flew (test_tracking_heavy_high_inertia_
    drones_fly has today's defaults: k_a_yaw = 1 with the turn feed-forward). Flown as at
    that merge (no weight_ff_turn)."""
    log = _fly('tracking', 10.0, **HEAVY_SLOW, **{**MERGE_WEIGHT_FF,
                                                  'gains.tracking.amfc3_norm_kg': 1.0})
    assert log.failure != ''
    assert log.t[-1] < 10.0


def test_weight_feed_forward_with_the_old_lateral_velocity_gain_loses_slow_drones():
    """Section 12, mechanism (3): with (1) and (2) but AMFC-1's lateral Q = 1, 0.7 kg drones
    with inertia x2 stop in motion (11.3 s): the lateral mode through AMFC-1, whose x/y
    gain the carried drone inertia raised; Q = 0.25 (the default) flies (docs/robustness.md).
    Flown with the yaw as it was then (k_a_yaw = 1.5, no weight_ff_turn)."""
    log = _fly('tracking', 12.0, **{'drones.mass': [0.7] * 4, 'drones.inertia_scale': [2.0] * 4,
                                    'gains.tracking.amfc1.q': [1.0] * 3,
                                    'gains.tracking.k_a_yaw': 1.5,
                                    'gains.tracking.weight_ff_turn': False})
    assert log.failure != ''
    assert 8.0 < log.t[-1] < 12.0


def test_mixed_drones_with_a_light_payload_survive_the_take_over():
    """Section 12, mechanism (4): mix 23 of tools/robustness.py (0.81 / 1.43 / 1.06 /
    1.42 kg, J x 1.81 / 0.54 / 1.31 / 0.56, 3.64 kg payload) stopped at 1.5 s while the
    weight estimates, which took the first command as delivered although the rotors
    still gave the hover thrust, started 25-40 % low; with the take-over thrust estimated
    (bumpless) each estimate is within 2 % after 0.1 s and the start-up stays small."""
    mix = {'drones.mass': [0.808, 1.431, 1.057, 1.417],
           'drones.inertia_scale': [1.806, 0.536, 1.315, 0.557],
           'payload.mass': 3.64, 'payload.inertia_diag': [0.60424] * 3}
    log = _fly('tracking', 3.0, **mix)
    assert log.failure == ''
    link_err = np.linalg.norm(log.q - log.q_des, axis=2)
    assert np.max(link_err) <= 0.05
    cores = _cores_after(0.1, **mix)
    np.testing.assert_allclose([s.weight.mass for s in cores.agent_states],
                               mix['drones.mass'], rtol=0.02)


def test_u_par_along_actual_link_diverges():
    """The literal eq. (2) projection on the actual link loses the tension stiffness of the
    inverted-pendulum links: the paper configuration diverges within 4 s."""
    log = _fly('paper', 4.0, **IDEAL, **{'gains.paper.u_par_mode': 'projected'})
    assert 'diverged' in log.failure


def test_paper_gains_with_the_rotor_model_diverge():
    """docs/decisions.md section 12: Table I's gains with the rotor model (30 ms motors)
    diverge at about 3.3 s: a 6 Hz roll oscillation of drones 1 and 2 grows inside the
    rotor limits until the thrust saturates. The paper's analysis has ideal actuators."""
    log = _fly('paper', 5.0)
    assert log.failure != ''
    assert 2.5 < log.t[-1] < 4.5
    assert not np.any(log.cmd_saturated[(log.t >= 1.0) & (log.t < 3.0)])


def test_tracking_heavy_drones_fly():
    """1.5 kg drones (not told to the controller) used to diverge at 10.7 s: AMFC-3's
    A_hat drifted up while it carried the drones' unknown weight (docs/decisions.md 7)."""
    log = _fly('tracking', 14.0, **{'drones.mass': [1.5] * 4})
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.05
    assert m.pos_err_max <= 0.05


OLD_YAW = {'gains.tracking.k_a_yaw': 0.0, 'gains.tracking.amfc2.a_hat_max': [0.0] * 3}


def test_tracking_heavy_high_inertia_drones_old_yaw_gains_diverge():
    """Cause of docs/decisions.md section 8: with k_a = 1 on yaw and the free A_hat of
    AMFC-2 (beta2 = 1e-3) the yaw A_hat drifts past the margin of the slow yaw actuator of
    1.5 kg / J x2 drones and the flight diverges (at 11.3 s)."""
    log = _fly('tracking', 13.0, **{**BEFORE_S12, **HEAVY_SLOW, **OLD_YAW})
    assert log.failure != ''
    assert 10.0 < log.t[-1] < 13.0


def test_tracking_heavy_high_inertia_drones_fly():
    """1.5 kg drones with inertia x2 (not told to the controller): with the yaw stiffness from
    the angle loop (k_a_yaw, 3 in section 8, 1.5 with the own-weight feed-forward of section
    12) and the AMFC-2 yaw projection they fly past the old divergence (11.3 s) with the
    formation, attitude and tracking targets met (60 s: docs/robustness.md)."""
    log = _fly('tracking', 20.0, **HEAVY_SLOW)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.05
    assert max(m.euler_max_abs) <= 0.02
    assert m.pos_err_max <= 0.05


def test_tracking_light_low_inertia_drones_survive_start_up():
    """0.7 kg drones with half the inertia used to diverge at 0.13 s: the fast A_hat of the
    AMFC-4 rate channels acts as a cubic gain that breaks the 5 ms loop at J x0.5; with
    the leakage beta2 = 100 the start-up torque stays bounded (was 37-40 N m)."""
    log = _fly('tracking', 3.0, **{'drones.mass': [0.7] * 4, 'drones.inertia_scale': [0.5] * 4})
    assert log.failure == ''
    assert np.max(np.abs(log.torque_body)) <= 15.0


def test_tracking_amfc3_a_hat_stays_bounded():
    """The A_hat equilibrium nu = P sigma (sigma - x) / beta2 with the persistent sigma that
    carries the drone weight's perpendicular part: with beta2 = 1 the AMFC-3 A_hat of link 1
    reaches ~0.6 by 12 s (and ~1.8 by 60 s, raising the link-loop gain); beta2 = 100 keeps it
    more than an order of magnitude smaller (measured 0.05 vs 0.63)."""
    def a_hat_after(seconds, **over):
        cores = _cores_after(seconds, **over)
        return float(np.max(np.abs(cores.agent_states[0].amfc3.a_hat)))

    leaky = a_hat_after(12.0, **BEFORE_S12)
    drifting = a_hat_after(12.0, **BEFORE_S12, **{'gains.tracking.amfc3.beta2': 1.0})
    assert drifting > 0.3
    assert leaky < 0.1 * drifting


def test_tracking_publishes_the_link_rate_feed_forward():
    """link_rate_ff (tracking default): dq_i^d is the low-passed (tau = 50 ms) backward
    difference of q_i^d, tangent to it; removing it brings back the link lag: with the C4
    start the x-pair links then oscillate and the flight diverges (at 6.1 s with the turn
    feed-forward of section 12 "Yaw", 9.7 s before it; with the C2 start of before section 12
    it only had the larger error)."""
    log = _fly('tracking', 14.0)
    assert log.failure == ''
    dt = 0.005
    q_des, dq_des = log.q_des, log.dq_des
    np.testing.assert_allclose(np.einsum('kij,kij->ki', q_des, dq_des), 0.0, atol=1e-9)
    alpha = dt / (0.05 + dt)                         # link_rate_tau = 50 ms
    expect = np.zeros_like(dq_des)                   # zeros on the first step
    for k in range(1, len(q_des)):
        f = expect[k - 1] + alpha * ((q_des[k] - q_des[k - 1]) / dt - expect[k - 1])
        expect[k] = f - np.einsum('ij,ij->i', f, q_des[k])[:, None] * q_des[k]
    np.testing.assert_allclose(dq_des, expect, atol=1e-9)
    assert np.max(np.abs(dq_des[log.t >= 10.0])) > 1e-3
    off = _fly('tracking', 14.0, **{'gains.tracking.link_rate_ff': False})
    assert off.failure != '' and 5.0 < off.t[-1] < 8.0


@pytest.mark.slow
def test_paper_configuration_60s_targets():
    log = _fly('paper', 60.0, **IDEAL)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert max(m.euler_max_abs) <= 0.025
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.1
    assert m.q1_err_rms <= 1e-3


@pytest.mark.slow
def test_tracking_configuration_60s_targets():
    """The 60 s targets of issue 12 (rotor model on, own-weight feed-forward on: the
    defaults; docs/decisions.md section 12)."""
    log = _fly('tracking', 60.0)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert m.pos_err_rms <= 0.01
    assert m.pos_err_max <= 0.02
    assert max(m.euler_max_abs_all) <= 0.015
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.015
    assert float(np.max(np.linalg.norm(log.pos - log.ref_pos, axis=1)[log.t < 10.0])) <= 0.05
    after = log.t >= 1.0
    assert not np.any(log.cmd_saturated[after])
    assert np.max(np.abs(log.torque_body[after])) <= 0.5
    assert np.max(np.abs(log.torque_body[log.t >= 10.0])) <= 0.2


def _yaw_step(duration: float, **over):
    log = _fly('tracking', duration, **{'reference.yaw': 0.3, **over})
    assert log.failure == ''
    yaw = so3.rot_to_euler_zyx(so3.quat_to_rot(log.quat))[:, 2]
    return metrics.yaw_response(log.t, yaw, 0.3)


def test_yaw_step_needs_the_drones_turn_carried():
    """docs/decisions.md section 12, "Yaw": the yaw actuator's low-frequency gain was the
    drones' inertia about the payload (sum m_i r_i^2 ~ 9 kg m^2 against J_o = 0.83); with
    each agent carrying its own turn with the payload (weight_ff_turn, the default) the
    0.3 rad yaw step overshoots <= 10 % and is within 0.03 rad from <= 5 s (measured 3.4 %,
    3.3 s); without it (and the k_a_yaw = 1.5 of before) 14.7 % / 6.95 s (20 s flights).
    The 60 s figure: test_tracking_yaw_step_60s_targets."""
    overshoot, settle = _yaw_step(8.0)
    assert overshoot <= 0.10 and settle is not None and settle <= 5.0
    old, _ = _yaw_step(8.0, **{'gains.tracking.weight_ff_turn': False,
                               'gains.tracking.k_a_yaw': 1.5})
    assert old > 0.12


@pytest.mark.slow
def test_tracking_yaw_step_60s_targets():
    """Issue 12: ``--set reference.yaw=0.3``, 60 s: overshoot <= 10 %, within 0.03 rad of the
    set point after 5 s."""
    overshoot, settle = _yaw_step(60.0)
    assert overshoot <= 0.10
    assert settle is not None and settle <= 5.0


@pytest.mark.slow
def test_tracking_without_weight_ff_60s():
    """weight_ff off (the defaults at the merge of section 12): the bounds of before issue 12
    (measured: 1.48 / 2.01 cm, Euler 0.0178 rad, formation 1.13 cm, t >= 10 s)."""
    log = _fly('tracking', 60.0, **NO_WEIGHT_FF)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert m.pos_err_rms <= 0.02
    assert m.pos_err_max <= 0.05
    assert max(m.euler_max_abs) <= 0.02
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.05
    assert np.isfinite(m.torque_abs_max)


# --- the model-based baseline of refs [8], [9] (docs/comparison.md) ---------------------------

def test_baseline_flies_nominal_without_a_formation():
    """baseline, 12 s, nominal drones (its model is right): it tracks, and without a
    formation term its min-norm links turn vertical, so the drones close in from the
    formation's 3 m separations (neighbours 2.1 m apart) towards sqrt(2) m."""
    log = _fly('baseline', 12.0)     # rotor model on (the default; gains retuned for it)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert m.pos_err_max <= 0.03
    assert max(m.euler_max_abs) <= 0.02
    assert m.formation_err_x_max > 0.5 and m.formation_err_y_max > 0.5
    assert 1.2 < m.drone_distance_min < 1.6
    # the paper's scheme keeps them apart
    m_t = _metrics(_fly('tracking', 3.0), t_from=0.0)
    assert m_t.drone_distance_min > 2.0


def test_baseline_with_a_wrong_drone_mass_sags_and_with_the_right_one_does_not():
    """1.5 kg drones, 5 s (the 2 s hold, then the start of the blend): the nominal model
    (1 kg) leaves 4 x 0.5 g of drone weight to the payload PD, which has no integral:
    a steady sag of ~ 4 * 0.5 * 9.81 / (m_o k_p) = 1.96 m; told the true mass it holds."""
    heavy = {'drones.mass': [1.5] * 4}
    wrong = _fly('baseline', 5.0, **heavy)
    right = _fly('baseline', 5.0, **heavy,
                 **{'gains.baseline.assumed_drone_mass': [1.5] * 4})
    assert wrong.failure == '' and right.failure == ''
    sel = wrong.t >= 4.0
    sag_wrong = float(np.mean(wrong.pos[sel, 2] - wrong.ref_pos[sel, 2]))
    sag_right = float(np.max(np.abs(right.pos[sel] - right.ref_pos[sel])))
    assert sag_wrong > 1.0          # NED: +z is down
    assert sag_right < 0.05
