"""Tests of the drone agent core: link loop, AMFC-3 sign, eq. (4)-(5), AMFC-4."""
import dataclasses
import math
import pathlib

from drone_agent import agent_control as ac
from drone_agent import config as agent_config
import numpy as np
from payload_common import amfc
from payload_common import params as schema
from payload_common.so3 import euler_zyx_to_rot, exp_so3, rot_to_euler_zyx
import pytest

E3 = np.array([0.0, 0.0, 1.0])
G_NED = 9.81 * E3
L = 2.0
RHO = np.array([1.0, 0.0, 0.0])
Q_DES_1 = np.array([-0.25, 0.0, math.sqrt(1.0 - 0.25 ** 2)])  # drone 1, r_x = 3 m (Sec. IV)


def _cfg(**kw):
    """Drone 1 with the schema's 'paper' gains (drone_agent.config.build) and ideal
    actuators (the control law itself; the rotor limits are tested with ``rotors=``)."""
    cfg, _ = agent_config.build({**schema.defaults(), 'controller': 'paper',
                                 'actuators.enabled': False}, 1)
    assert cfg.link_length == L and np.array_equal(cfg.rho_payload, RHO)
    return dataclasses.replace(cfg, **kw)


def _ff(mode):
    return dataclasses.replace(_cfg().ff4_angle, mode=mode)


def _inputs(**kw):
    base = dict(rel_pos_world=RHO - L * E3, rel_acc_world=np.zeros(3),
                R_world_payload=np.eye(3), omega_payload_frd=np.zeros(3),
                domega_payload_frd=np.zeros(3), R_world_drone=np.eye(3),
                omega_drone_frd=np.zeros(3), q_des_world=E3, dq_des_world=np.zeros(3),
                force_des=12.0)
    base.update(kw)
    return ac.AgentInputs(**base)


# --- eq. (5), errata 2 -----------------------------------------------------------------------

def test_eq5_is_exact_inverse_of_thrust_direction():
    rng = np.random.default_rng(0)
    for _ in range(200):
        phi, theta = rng.uniform(-1.2, 1.2, size=2)
        thrust = rng.uniform(0.5, 40.0)
        u = -thrust * euler_zyx_to_rot([phi, theta, 0.0]) @ E3
        t_out, phi_d = ac.thrust_to_attitude(u)
        assert t_out == pytest.approx(thrust, rel=1e-13)
        np.testing.assert_allclose(phi_d, [phi, theta, 0.0], rtol=0.0, atol=1e-12)
        # the printed theta_d = arctan(u(1)/u(3)) is the same (u(3) < 0: thrust up in NED)
        assert math.atan(u[0] / u[2]) == pytest.approx(theta, abs=1e-12)


def test_eq5_printed_roll_arctan_is_not_exact():
    """Errata 2: the paper's arctan(u(2)/T) differs from the exact arcsin at larger tilts."""
    u = -10.0 * euler_zyx_to_rot([0.5, 0.2, 0.0]) @ E3
    assert abs(math.atan(u[1] / 10.0) - 0.5) > 0.02
    assert ac.thrust_to_attitude(u)[1][0] == pytest.approx(0.5, abs=1e-12)


def test_eq5_zero_force_gives_level_attitude():
    thrust, phi_d = ac.thrust_to_attitude(np.zeros(3))
    assert thrust == 0.0
    np.testing.assert_array_equal(phi_d, np.zeros(3))


# --- eq. (4): parallel force sign from eq. (1) and mu_i = -f_i q_i ----------------------------

def test_parallel_force_at_hover_points_up_with_tension_f_des():
    u_par = ac.parallel_force(E3, E3, 12.0)
    np.testing.assert_allclose(u_par, [0.0, 0.0, -12.0])
    # tension of a massless drone on the link: f = -q^T u (drone Newton law, link force +f q)
    assert -E3 @ u_par == pytest.approx(12.0)
    thrust, phi_d = ac.thrust_to_attitude(u_par)
    assert thrust == pytest.approx(12.0)
    np.testing.assert_allclose(phi_d, np.zeros(3), atol=1e-15)


def test_parallel_force_modes():
    q = np.array([math.sin(math.pi / 3), 0.0, math.cos(math.pi / 3)])
    np.testing.assert_allclose(ac.parallel_force(q, E3, 10.0, 'projected'), -5.0 * q)
    np.testing.assert_allclose(ac.parallel_force(q, E3, 10.0, 'along_link'), -10.0 * q)
    # never pushes on the link when it is more than 90 deg off its set-point
    np.testing.assert_array_equal(ac.parallel_force(q, -E3, 10.0, 'projected'), np.zeros(3))
    with pytest.raises(ValueError, match='mode'):
        ac.parallel_force(q, E3, 10.0, 'sideways')


# --- link loop -------------------------------------------------------------------------------

def test_link_rate_reference_is_tangent_and_zero_on_target():
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.normal(size=3)
        q /= np.linalg.norm(q)
        q_des = rng.normal(size=3)
        q_des /= np.linalg.norm(q_des)
        ref = ac.link_rate_reference(q, q_des, rng.normal(size=3), 10.0)
        assert abs(q @ ref) < 1e-12
    np.testing.assert_allclose(ac.link_rate_reference(E3, E3, np.zeros(3), 10.0), 0.0)
    # small error: dq_ref = k_q (q_des - q) to first order
    q_des = np.array([0.01, 0.0, 1.0]) / np.linalg.norm([0.01, 0.0, 1.0])
    np.testing.assert_allclose(ac.link_rate_reference(E3, q_des, np.zeros(3), 10.0),
                               [0.1, 0.0, 0.0], rtol=1e-3)


def test_analytic_feed_forward_is_derivative_of_rate_reference():
    """Exact when q_des moves with the constant rate dq_des (d(dq_des)/dt = 0)."""
    dq_des = np.array([0.02, -0.05, 0.01])

    def q_des_of(t):
        return Q_DES_1 + dq_des * t

    def q_of(t):
        a = 0.2 + 0.1 * math.sin(1.5 * t)
        b = 0.4 * t
        return np.array([math.sin(a) * math.cos(b), math.sin(a) * math.sin(b), math.cos(a)])

    def ref(t):
        return ac.link_rate_reference(q_of(t), q_des_of(t), dq_des, 10.0)

    h = 1e-5
    for t in (0.1, 0.8, 2.3):
        dq = (q_of(t + h) - q_of(t - h)) / (2.0 * h)
        fd = (ref(t + h) - ref(t - h)) / (2.0 * h)
        an = ac.link_rate_reference_derivative(q_of(t), dq, q_des_of(t), dq_des, 10.0)
        np.testing.assert_allclose(an, fd, rtol=0.0, atol=1e-7)


# --- AMFC-3 output sign, errata 5 ------------------------------------------------------------

def test_corrected_eq1_link_line_matches_newton_law():
    """Errata 1 (link line, -G) against a point-mass drone on a massless rigid link.

    Newton: m ddp_i = m G + u + f q with p_i = p_J - l q, so the tangential part of
    ddq = (ddp_J - ddp_i) / l is (I - q q^T)(ddp_J - G - u / m) / l, the radial part
    -|dq|^2 q. Eq. (1): dw = (1/l) q x (ddp_J - G) - 1/(m l) q x u_perp, w = q x dq,
    ddq = dw x q + w x (w x q). It fixes ddq = -u_perp / (m l) + ..., hence errata 5.
    """
    rng = np.random.default_rng(7)
    m = 1.3
    for _ in range(10):
        q = rng.normal(size=3)
        q /= np.linalg.norm(q)
        dq = rng.normal(size=3)
        dq -= (q @ dq) * q
        acc_joint = rng.normal(size=3)
        u = rng.normal(size=3) * 10.0
        proj = np.eye(3) - np.outer(q, q)
        ddq_newton = proj @ (acc_joint - G_NED - u / m) / L - (dq @ dq) * q
        w = np.cross(q, dq)
        for sign_g, expect in ((-1.0, True), (+1.0, False)):
            dw = (np.cross(q, acc_joint + sign_g * G_NED) / L
                  - np.cross(q, proj @ u) / (m * L))
            ddq_eq1 = np.cross(dw, q) + np.cross(w, np.cross(w, q))
            assert np.allclose(ddq_eq1, ddq_newton, rtol=0.0, atol=1e-12) == expect


def _pendulum_run(sign, t_end=5.0, dt=0.005):
    """Drone on a link over a fixed joint, linearised about q = e3 (corrected eq. 1).

    delta = q(1:2): dd(delta) = (g/l) delta - u_perp(1:2) / (m l), m = 1 kg. The agent's link
    loop and AMFC-3 (Table I) act on exact q, dq; u_perp = sign * (I - q q^T) N.
    """
    m = 1.0
    cfg3 = _cfg().amfc3
    st = amfc.initial_state(cfg3)
    delta = np.array([0.05, -0.03])
    ddelta = np.zeros(2)
    peak = 0.0
    for _ in range(int(t_end / dt)):
        q = np.array([delta[0], delta[1], 1.0])
        q /= np.linalg.norm(q)
        dq = np.array([ddelta[0], ddelta[1], 0.0])
        dq_ref = ac.link_rate_reference(q, E3, np.zeros(3), 10.0)
        ff = ac.link_rate_reference_derivative(q, dq, E3, np.zeros(3), 10.0)
        st, n_i = amfc.step(cfg3, st, dq, dq_ref, ff, dt)
        u_perp = -sign * ac.perpendicular_force(q, n_i)  # sign=-1: the module's law
        acc = (9.81 / L) * delta - u_perp[:2] / (m * L)
        ddelta = ddelta + dt * acc
        delta = delta + dt * ddelta
        peak = max(peak, float(np.linalg.norm(delta)))
        if peak > 10.0:
            break
    return float(np.linalg.norm(delta)), peak


def test_perpendicular_force_is_minus_projected_n():
    n_i = np.array([1.0, 2.0, 3.0])
    q = np.array([0.0, 0.6, 0.8])
    u_perp = ac.perpendicular_force(q, n_i)
    np.testing.assert_allclose(u_perp, -(np.eye(3) - np.outer(q, q)) @ n_i, atol=1e-15)


def test_u_perp_minus_n_converges_plus_n_diverges():
    final, _ = _pendulum_run(sign=-1, t_end=8.0)
    assert final < 1e-3  # from 0.058
    final_plus, peak_plus = _pendulum_run(sign=+1, t_end=1.0)
    assert peak_plus > 1.0


# --- AMFC-4, errata 8 ------------------------------------------------------------------------

def test_amfc4_split_equals_one_six_channel_amfc():
    cfg = _cfg(ff4_angle=_ff('none'))
    st = ac.initial_state(cfg)
    rng = np.random.default_rng(4)
    st6 = amfc.initial_state(cfg.amfc4)
    for k in range(30):
        r_drone = exp_so3(0.2 * rng.normal(size=3))
        omega = rng.normal(size=3)
        inp = _inputs(R_world_drone=r_drone, omega_drone_frd=omega, q_des_world=Q_DES_1,
                      rel_pos_world=RHO - L * E3 + 0.01 * rng.normal(size=3))
        st, out = ac.step(cfg, st, inp, 0.005)
        x = np.concatenate([rot_to_euler_zyx(r_drone), omega])
        # the angle outputs do not depend on the rate references (diagonal gains) ...
        _, u_probe = amfc.step(cfg.amfc4, st6, x, np.concatenate([out.Phi_d, np.zeros(3)]),
                               np.zeros(6), 0.005)
        # ... so feed them back as x_d(4:6), as errata 8 prescribes
        st6, u6 = amfc.step(cfg.amfc4, st6, x, np.concatenate([out.Phi_d, u_probe[:3]]),
                            np.zeros(6), 0.005)
        np.testing.assert_allclose(u6[3:], out.torque_body, rtol=1e-12, atol=1e-12)
        for name in ('p', 'a_hat', 'g_hat', 'zeta'):
            np.testing.assert_allclose(
                getattr(st6, name),
                np.concatenate([getattr(st.amfc4_angle, name), getattr(st.amfc4_rate, name)]),
                rtol=1e-12, atol=1e-12)


def test_paper_gains_that_fly_are_table_one():
    """Drone 1 configured from the shipped yaml ('paper' gains) has Table I's gains."""
    yaml = (pathlib.Path(__file__).resolve().parents[2] / 'payload_bringup' / 'config'
            / 'payload_transport.yaml')
    cfg, _ = agent_config.build(schema.load_files([yaml], {'controller': 'paper'}), 1)
    assert cfg.k_q == 10.0
    np.testing.assert_array_equal(cfg.amfc3.gamma1, [0.01] * 3)
    np.testing.assert_array_equal(cfg.amfc3.q, [1.0] * 3)
    np.testing.assert_array_equal(cfg.amfc4.gamma2, [1.0, 1.0, 1.0, 1e3, 1e3, 1e3])
    np.testing.assert_array_equal(cfg.amfc4_rate.gamma1, [1e3] * 3)
    assert cfg.amfc4.beta1 == cfg.amfc4.beta2 == 1.0
    assert cfg.link_length == L
    np.testing.assert_array_equal(cfg.rho_payload, RHO)


# --- feed-forward differentiators ------------------------------------------------------------

@pytest.mark.parametrize('mode, tol', [('levant', 0.02), ('filtered', 0.02)])
def test_differentiators_track_a_slow_sine(mode, tol):
    ffc = _ff(mode)
    st = ac.initial_diff_state()
    dt = 0.005
    errs = []
    for k in range(int(12.0 / dt)):
        t = k * dt
        f = np.array([math.sin(0.5 * t), 0.3 * math.cos(0.5 * t), 0.1 * t])
        st, d = ac.differentiate(ffc, st, f, dt)
        if k == 0:
            np.testing.assert_array_equal(d, np.zeros(3))
        if t > 4.0:
            errs.append(d - [0.5 * math.cos(0.5 * t), -0.15 * math.sin(0.5 * t), 0.1])
    assert np.max(np.abs(errs)) < tol


def test_differentiator_none_is_zero():
    st, d = ac.differentiate(_ff('none'), ac.initial_diff_state(),
                             np.ones(3), 0.005)
    np.testing.assert_array_equal(d, np.zeros(3))


# --- a tiny closed loop: drone on a link over a fixed joint ----------------------------------

def test_closed_loop_link_over_fixed_joint_converges():
    """Full agent step on a local plant (not the project simulator).

    The joint is fixed (payload held, R_o = I), the drone is a point mass m = 1 kg with
    J = diag(0.08, 0.08, 0.14) on a 2 m link; thrust acts along its actual body -z. The
    agent sees noisy relative measurements (0.01 m, 0.01 m/s^2) and its IMU only. Start
    upright, set-point tilted 14.5 deg (drone 1, r_x = 3 m).
    """
    rng = np.random.default_rng(5)
    cfg = _cfg()
    m = 1.0
    inertia = np.diag([0.08, 0.08, 0.14])
    dt, sub = 0.005, 5
    h = dt / sub
    q, dq = E3.copy(), np.zeros(3)
    r_drone, omega = np.eye(3), np.zeros(3)
    st = ac.initial_state(cfg)
    force = -12.0 * E3

    def ddq_of(q, dq, force):
        a = (m * G_NED + force) / (m * L)
        return -(a - (q @ a) * q) - (dq @ dq) * q

    errs, torque_max = [], 0.0
    for _ in range(int(12.0 / dt)):
        inp = _inputs(rel_pos_world=RHO - L * q + rng.normal(scale=0.01, size=3),
                      rel_acc_world=-L * ddq_of(q, dq, force) + rng.normal(scale=0.01, size=3),
                      R_world_drone=r_drone, omega_drone_frd=omega, q_des_world=Q_DES_1)
        st, out = ac.step(cfg, st, inp, dt)
        torque_max = max(torque_max, float(np.max(np.abs(out.torque_body))))
        assert abs(np.linalg.norm(out.q_hat) - 1.0) < 1e-12
        for _ in range(sub):
            force = -out.thrust * (r_drone @ E3)
            dq = dq + h * ddq_of(q, dq, force)
            q = q + h * dq
            q /= np.linalg.norm(q)
            dq = dq - (q @ dq) * q
            omega = omega + h * np.linalg.solve(
                inertia, out.torque_body - np.cross(omega, inertia @ omega))
            r_drone = r_drone @ exp_so3(h * omega)
        errs.append(np.linalg.norm(q - Q_DES_1))
    assert np.mean(errs[-200:]) < 0.01
    assert torque_max < 20.0


# --- validation ------------------------------------------------------------------------------

@pytest.mark.parametrize('name', [n for n, _ in ac._INPUT_SHAPES])
def test_non_finite_inputs_raise(name):
    good = _inputs()
    bad = np.array(getattr(good, name), dtype=float)
    bad.flat[0] = float('nan')
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(good, **{name: bad})
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(good, **{name: np.zeros(7)})


@pytest.mark.parametrize('kw, match', [
    ({'force_des': float('inf')}, 'force_des'),
    ({'force_des': -1.0}, 'force_des'),
    ({'force_des': 'ten'}, 'force_des'),
    ({'q_des_world': np.zeros(3)}, 'q_des_world'),
])
def test_bad_inputs_raise(kw, match):
    with pytest.raises(ValueError, match=match):
        _inputs(**kw)


def test_bad_dt_raises():
    cfg = _cfg()
    with pytest.raises(ValueError, match='dt'):
        ac.step(cfg, ac.initial_state(cfg), _inputs(), 0.0)
    with pytest.raises(ValueError, match='dt'):
        ac.step(cfg, ac.initial_state(cfg), _inputs(), float('nan'))


@pytest.mark.parametrize('kw, match', [
    ({'k_q': 0.0}, 'k_q'),
    ({'k_q': float('nan')}, 'k_q'),
    ({'amfc3': amfc.AmfcConfig.uniform(6)}, 'amfc3'),
    ({'amfc4': amfc.AmfcConfig.uniform(3)}, 'amfc4'),
    ({'ff4_angle': 'analytic'}, 'ff4_angle'),
    ({'ff4_rate': 'levant'}, 'ff4_rate'),
    ({'u_par_mode': 'push'}, 'u_par_mode'),
    ({'kf': None}, 'kf'),
])
def test_bad_config_raises(kw, match):
    with pytest.raises(ValueError, match=match):
        if kw.get('ff4_angle') == 'analytic':
            kw = {'ff4_angle': _ff('analytic')}
        _cfg(**kw)


@pytest.mark.parametrize('kw, match', [
    ({'mode': 'magic'}, 'mode'), ({'k1': 0.0}, 'k1'), ({'k2': -1.0}, 'k2'),
    ({'eps': float('nan')}, 'eps'), ({'tau': 0.0}, 'tau'),
])
def test_bad_feed_forward_config_raises(kw, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(_cfg().ff4_angle, **kw)


def test_parallel_force_desired_mode_pulls_along_q_des():
    """u_par_mode='desired': -f_d q_des, equal to the other modes on the set-point, and
    off the set-point its part perpendicular to q restores q towards q_des (decisions.md)."""
    q_des = np.array([-0.25, 0.0, math.sqrt(1 - 0.25 ** 2)])
    np.testing.assert_allclose(ac.parallel_force(q_des, q_des, 12.0, 'desired'), -12.0 * q_des)
    for mode in ('projected', 'along_link'):
        np.testing.assert_allclose(ac.parallel_force(q_des, q_des, 12.0, mode),
                                   ac.parallel_force(q_des, q_des, 12.0, 'desired'))
    d = np.array([0.0, 0.02, 0.0])
    q = (q_des + d) / np.linalg.norm(q_des + d)
    u = ac.parallel_force(q, q_des, 12.0, 'desired')
    u_perp = u - (u @ q) * q
    # ddq = -u_perp / (m l) must point from q back towards q_des (negative along d)
    assert (-u_perp) @ d < 0.0
    np.testing.assert_allclose(-u_perp / 12.0, -(q - q_des) + ((q - q_des) @ q) * q,
                               atol=1e-3)


# --- actuator limits and anti-windup (step 7) ------------------------------------------------

def _rotors():
    from payload_common.rotors import RotorGeometry
    return RotorGeometry(layout='x', arm_length=0.45, yaw_coefficient=0.016, thrust_max=12.5)


def test_agent_commands_within_its_rotor_limits_and_holds_the_saturated_rate_channel():
    from payload_common.rotors import allocate
    cfg_free = _cfg(u_par_mode='desired')
    cfg_lim = _cfg(u_par_mode='desired', rotors=_rotors())
    # a large yaw error of the drone: the rate loop asks for far more yaw torque than the
    # rotors' drag can give
    inp = _inputs(R_world_drone=euler_zyx_to_rot([0.0, 0.0, 0.8]))
    s_free, out_free = ac.step(cfg_free, ac.initial_state(cfg_free), inp, 0.005)
    s_lim, out_lim = ac.step(cfg_lim, ac.initial_state(cfg_lim), inp, 0.005)
    alloc = allocate(_rotors(), out_free.thrust, out_free.torque_body)
    assert alloc.saturated[3] and out_lim.saturated[3]
    assert out_lim.thrust == pytest.approx(alloc.thrust)
    np.testing.assert_allclose(out_lim.torque_body, alloc.torque)
    assert abs(out_lim.torque_body[2]) < abs(out_free.torque_body[2])
    # yaw rate channel held (its integrators stay at the initial zeros), roll/pitch free
    assert s_lim.amfc4_rate.zeta[2] == 0.0 and s_free.amfc4_rate.zeta[2] != 0.0
    assert s_lim.amfc4_rate.g_hat[2] == 0.0
    assert s_lim.amfc4_angle.zeta[2] == 0.0 and s_free.amfc4_angle.zeta[2] != 0.0
    np.testing.assert_array_equal(s_lim.amfc4_rate.zeta[:2], s_free.amfc4_rate.zeta[:2])
    np.testing.assert_array_equal(s_lim.amfc3.zeta, s_free.amfc3.zeta)


def test_agent_without_saturation_is_unchanged_by_its_limits():
    cfg_free = _cfg(u_par_mode='desired')
    cfg_lim = _cfg(u_par_mode='desired', rotors=_rotors())
    inp = _inputs(R_world_drone=euler_zyx_to_rot([0.01, -0.02, 0.0]))
    s_free, out_free = ac.step(cfg_free, ac.initial_state(cfg_free), inp, 0.005)
    s_lim, out_lim = ac.step(cfg_lim, ac.initial_state(cfg_lim), inp, 0.005)
    assert out_lim.saturated == (False,) * 4
    assert out_lim.thrust == out_free.thrust
    np.testing.assert_array_equal(out_lim.torque_body, out_free.torque_body)
    np.testing.assert_array_equal(s_lim.amfc4_rate.zeta, s_free.amfc4_rate.zeta)


# --- own-weight feed-forward (step 8) --------------------------------------------------------

def test_weight_estimate_recovers_the_mass_from_the_perpendicular_newton_law():
    """Synthetic data that obey P u = m P (ddp_i - G) with m = 1.37 kg: the least squares
    recovers m; the unknown tension along the link does not enter."""
    wcfg = ac.WeightConfig(tau=0.5, motor_time_constant=0.0, gravity=9.81, inertia=True,
                           mass_norm=0.0, turn=False)
    state = ac.WeightState()
    rng = np.random.default_rng(4)
    m_true = 1.37
    q = Q_DES_1
    for _ in range(40):
        thrust = rng.uniform(15.0, 30.0)
        rot = euler_zyx_to_rot(rng.uniform(-0.3, 0.3, size=3))
        state = ac.weight_command(wcfg, state, thrust, 0.005)
        u = -thrust * rot[:, 2]
        tension = rng.uniform(5.0, 20.0)        # anything: the link force is along q
        acc = (u + tension * q) / m_true + G_NED
        state = ac.weight_step(wcfg, state, q, rot, acc, 0.005)
    assert state.mass == pytest.approx(m_true, rel=1e-9)


def test_weight_thrust_prediction_is_the_motor_lag_of_the_simulator():
    """The agent's prediction of the delivered collective, known part + coef T_0, equals
    payload_sim.actuators' first-order motors (mean over the period) started at T_0, for
    a thrust step, whatever T_0."""
    tm, dt = 0.03, 0.005
    wcfg = ac.WeightConfig(tau=0.5, motor_time_constant=tm, gravity=9.81, inertia=True,
                           mass_norm=0.0, turn=False)
    decay = math.exp(-dt / tm)
    mean_w = tm / dt * (1.0 - decay)
    for t0 in (0.0, 18.0, 31.0):
        state = ac.weight_command(wcfg, ac.WeightState(), 20.0, dt)
        assert state.thrust_est + state.coef * t0 == pytest.approx(20.0 + mean_w * (t0 - 20.0))
        end = 20.0 + decay * (t0 - 20.0)
        state = ac.weight_command(wcfg, state, 24.0, dt)
        assert state.thrust_est + state.coef * t0 == pytest.approx(24.0 + mean_w * (end - 24.0))
        assert state.thrust_end + state.coef_end * t0 == pytest.approx(
            24.0 + decay * (end - 24.0))


def test_weight_estimate_recovers_mass_and_unknown_take_over_thrust():
    """Bumpless take-over (step 8): the motors start at the hover collective T_0 the agent
    is not told; the 2x2 least squares recovers m and T_0 from step 0's hover sample and
    the first commands (noise-free: exactly), where taking the first command as
    delivered at once (the former estimate) is 25 % low."""
    tm, dt, m_true, t0 = 0.03, 0.005, 0.81, 17.0
    wcfg = ac.WeightConfig(tau=0.5, motor_time_constant=tm, gravity=9.81, inertia=True,
                           mass_norm=0.0, turn=False)
    q = Q_DES_1
    rot = euler_zyx_to_rot(np.array([0.0, -0.25, 0.0]))
    decay = math.exp(-dt / tm)
    mean_w = tm / dt * (1.0 - decay)
    state, motor, delivered = ac.WeightState(), t0, t0
    for k, cmd in enumerate((9.2, 13.0, 15.5, 16.4)):
        tension = 7.0 + k                       # anything: the link force is along q
        acc = (-delivered * rot[:, 2] + tension * q) / m_true + G_NED
        state = ac.weight_step(wcfg, state, q, rot, acc, dt)
        if k >= 1:
            assert state.mass == pytest.approx(m_true, rel=1e-9)
            assert state.thrust0 == pytest.approx(t0, rel=1e-9)
        state = ac.weight_command(wcfg, state, cmd, dt)
        delivered = cmd + mean_w * (motor - cmd)
        motor = cmd + decay * (motor - cmd)
    g = q * float(q @ rot[:, 2]) - rot[:, 2]
    acc1 = (-(9.2 + mean_w * (t0 - 9.2)) * rot[:, 2] + 7.0 * q) / m_true + G_NED
    p1 = acc1 - G_NED - float(q @ (acc1 - G_NED)) * q
    old = 9.2 * float(g @ p1) / float(p1 @ p1)      # first command taken as delivered
    assert old < 0.75 * m_true


def test_weight_feed_forward_adds_the_estimated_weight_to_the_force():
    cfg_off = _cfg(u_par_mode='desired')
    cfg_on = _cfg(u_par_mode='desired', weight=ac.WeightConfig(tau=0.5, motor_time_constant=0.0,
                                                               gravity=9.81, inertia=True,
                                                               mass_norm=0.0, turn=False))
    st = ac.initial_state(cfg_on)
    st = dataclasses.replace(st, weight=ac.WeightState(mass=1.2))
    inp = _inputs()
    _, out_off = ac.step(cfg_off, ac.initial_state(cfg_off), inp, 0.005)
    _, out_on = ac.step(cfg_on, st, inp, 0.005)        # no payload acceleration: kept
    np.testing.assert_allclose(out_on.u_world - out_off.u_world, [0.0, 0.0, -1.2 * 9.81],
                               atol=1e-12)
    assert out_on.mass_est == 1.2


def test_amfc3_output_scaled_by_the_onboard_mass_estimate():
    """Section 12 (step 9): ``u_perp = -(m_hat / m_n) P_q N``; m_n = 0 or no estimate yet
    (m_hat = 0): unscaled (B = I)."""
    q_des = (E3 + 0.2 * np.array([1.0, 0.0, 0.0])) / math.sqrt(1.04)
    inp = _inputs(q_des_world=q_des, dq_des_world=np.array([0.3, 0.0, 0.0]))

    def u_world(norm, mass):
        w = ac.WeightConfig(tau=0.5, motor_time_constant=0.0, gravity=9.81, inertia=True,
                            mass_norm=norm, turn=False)
        cfg = _cfg(u_par_mode='desired', weight=w)
        st = dataclasses.replace(ac.initial_state(cfg), weight=ac.WeightState(mass=mass))
        return ac.step(cfg, st, inp, 0.005)[1]

    out0 = u_world(0.0, 1.5)
    d1 = u_world(1.0, 1.5).u_world - out0.u_world     # (1.5 - 1) u_perp
    d05 = u_world(0.5, 1.5).u_world - out0.u_world    # (3 - 1) u_perp
    q = out0.q_hat
    assert np.linalg.norm(d1) > 1e-3
    np.testing.assert_allclose(d05, 4.0 * d1, rtol=1e-9, atol=1e-12)
    assert abs(float(d1 @ q)) < 1e-9                    # perpendicular to the link
    np.testing.assert_array_equal(u_world(1.0, 0.0).u_world, u_world(0.0, 0.0).u_world)
    with pytest.raises(ValueError, match='mass_norm'):
        ac.WeightConfig(tau=0.5, motor_time_constant=0.0, gravity=9.81, inertia=True,
                        mass_norm=-1.0, turn=False)


# --- own rotational inertia (step 10) ------------------------------------------------------

def _turn_case():
    """A tilted, turning payload (roll, pitch and yaw rates and accelerations), drone 1 on a
    tilted link, and the agent's force with the turn term on and off (same m_hat)."""
    r_o = euler_zyx_to_rot(np.array([0.05, -0.04, 0.3]))
    w_b, dw_b = np.array([0.1, -0.2, 0.5]), np.array([-0.3, 0.4, 1.2])
    q_world = Q_DES_1 / np.linalg.norm(Q_DES_1)
    inp = _inputs(rel_pos_world=r_o @ RHO - L * q_world, R_world_payload=r_o,
                  omega_payload_frd=w_b, domega_payload_frd=dw_b, q_des_world=q_world,
                  acc_payload_world=np.zeros(3))

    def out(turn):
        w = ac.WeightConfig(tau=0.5, motor_time_constant=0.0, gravity=9.81, inertia=True,
                            mass_norm=0.0, turn=turn)
        cfg = _cfg(u_par_mode='desired', weight=w)
        # the estimate as if converged (a large forgetting sum: one sample barely moves it)
        st = dataclasses.replace(ac.initial_state(cfg), weight=ac.WeightState(
            mass=1.3, s_pp=1e12, s_py=1.3e12, coef=0.0, coef_end=0.0))
        return ac.step(cfg, st, inp, 0.005)[1]

    return r_o, w_b, dw_b, out(False), out(True)


def test_turn_feed_forward_is_m_hat_times_the_rigid_turn_acceleration_term_by_term():
    """Step 10: ``u_on - u_off = m_hat (dw x r + w x (w x r))``, ``w = R_o w_o``,
    ``dw = R_o dw_o``, ``r = R_o rho - l q`` with the agent's own link estimate ``q``."""
    r_o, w_b, dw_b, off, on = _turn_case()
    m_hat = on.mass_est
    assert m_hat == pytest.approx(1.3, rel=1e-6)
    q = on.q_hat
    np.testing.assert_array_equal(q, off.q_hat)
    w, dw = r_o @ w_b, r_o @ dw_b
    r = r_o @ RHO - L * q
    tangential = np.cross(dw, r)
    centripetal = np.cross(w, np.cross(w, r))
    np.testing.assert_allclose(on.u_world - off.u_world, m_hat * (tangential + centripetal),
                               rtol=1e-9, atol=1e-12)


def test_turn_feed_forward_is_the_force_that_turns_the_drone_with_the_payload():
    """Independent of the formula: the added force is m_hat times the second time
    derivative of the drone's position ``R(t) R_o^T (p_i - p_o)`` as the payload turns
    (central difference). Fails with the sign flipped, without ``- l q`` in ``r_i`` (the
    drone taken at its joint), or with the body rates not rotated into world_ned."""
    r_o, w_b, dw_b, off, on = _turn_case()
    rel = r_o @ RHO - L * on.q_hat                     # p_i - p_o, eq. (25)

    def pos(t):
        return r_o @ exp_so3(w_b * t + 0.5 * dw_b * t * t) @ r_o.T @ rel

    h = 1e-4
    acc = (pos(h) - 2.0 * pos(0.0) + pos(-h)) / (h * h)
    delta = on.u_world - off.u_world
    np.testing.assert_allclose(delta, on.mass_est * acc, atol=2e-5)
    # the wrong variants are far from it
    joint_only = r_o @ exp_so3(w_b * h + 0.5 * dw_b * h * h) @ RHO
    acc_joint = (joint_only - 2.0 * r_o @ RHO
                 + r_o @ exp_so3(-w_b * h + 0.5 * dw_b * h * h) @ RHO) / (h * h)
    assert np.linalg.norm(on.mass_est * acc_joint - delta) > 0.5
    assert np.linalg.norm(-delta - on.mass_est * acc) > 1.0


# --- joining a flight under way (step 8) -----------------------------------------------------

def test_take_over_mass_recovers_the_mass_that_puts_the_force_on_the_thrust_axis():
    """u + m a along b = -R e3 for m = 1.37 kg: take_over_mass returns m (to rounding); a
    level drone (b along a) tells nothing: 0; a negative solution is clipped to 0."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        u = np.array([rng.uniform(2.0, 5.0), rng.uniform(-5.0, 5.0), rng.uniform(-15.0, -8.0)])
        a = np.array([0.3, -0.2, -9.81]) + 0.1 * rng.normal(size=3)
        b = u + 1.37 * a
        b = b / np.linalg.norm(b)
        z = -b                                    # body z axis of a drone thrusting along b
        x = np.cross([0.0, 1.0, 0.0], z)
        x /= np.linalg.norm(x)
        rot = np.column_stack([x, np.cross(z, x), z])
        assert ac.take_over_mass(u.tolist(), a.tolist(), rot, 9.81) == pytest.approx(
            1.37, rel=1e-9)
    level = np.eye(3)                             # b = -e3, a vertical: P_b a = 0
    assert ac.take_over_mass([2.0, 0.0, -12.0], [0.0, 0.0, -9.81], level, 9.81) == 0.0
    tilted = exp_so3(np.array([0.2, 0.0, 0.0]))
    b = -tilted[:, 2]
    a = np.array([0.0, 0.0, -9.81])
    u_wrong = (20.0 * b + 2.0 * (a - (a @ b) * b)).tolist()     # m = -2 would fit it
    assert ac.take_over_mass(u_wrong, [0.0, 0.0, -9.81], tilted, 9.81) == 0.0


def _tracking_cfg():
    cfg, _ = agent_config.build({**schema.defaults(), 'controller': 'tracking',
                                 'actuators.enabled': False}, 1)
    assert cfg.weight is not None
    return cfg


def test_a_joining_agent_takes_its_first_weight_from_the_attitude_and_a_start_does_not():
    """The first command of a joining agent (initial_state(joining=True)) carries the m_hat
    that puts u on the drone's current thrust axis, so its attitude set-point is where the
    drone already points; a start (joining=False, as in lockstep) keeps m_hat = 0 as before;
    the flag is gone after the first step and the second step is the least squares'."""
    cfg = _tracking_cfg()
    b0 = np.array([3.0, 0.0, -21.4]) / np.linalg.norm([3.0, 0.0, -21.4])  # link pull + weight
    z = -b0
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    rot = np.column_stack([x, np.cross(z, x), z])
    inp = _inputs(R_world_drone=rot, q_des_world=Q_DES_1, rel_pos_world=RHO - L * Q_DES_1,
                  acc_payload_world=np.zeros(3))
    st_start, out_start = ac.step(cfg, ac.initial_state(cfg), inp, 0.005)
    st_join, out_join = ac.step(cfg, ac.initial_state(cfg, joining=True), inp, 0.005)
    assert out_start.mass_est == 0.0
    assert 0.5 < out_join.mass_est < 2.0
    b = -rot[:, 2]
    a = np.array([0.0, 0.0, -9.81])               # no payload acceleration, no turn

    def perp(v):
        return v - (v @ b) * b
    # least squares perpendicular to b: the residual is orthogonal to P_b a, and small
    assert abs(perp(out_join.u_world) @ perp(a)) <= 1e-9 * np.linalg.norm(perp(a)) * 30.0
    assert np.linalg.norm(perp(out_join.u_world)) < 0.1 * np.linalg.norm(perp(out_start.u_world))
    assert not st_join.weight.joining and not st_start.weight.joining
    st2, _ = ac.step(cfg, st_join, inp, 0.005)
    assert st2.weight.s_py != 0.0                 # the first command's known part came in
