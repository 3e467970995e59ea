"""Tests of the baseline's drone law (drone_agent.baseline_agent), equation by equation:
link PD, eq. (27) at the joint, drone force from the link force and the assumed weight,
geometric attitude PD on SO(3) with the assumed inertia, thrust on the actual axis."""
import dataclasses
import math

from drone_agent import agent_control as ac
from drone_agent import baseline_agent as ba
from drone_agent import config as agent_config
from drone_agent import link_kf
import numpy as np
from payload_common import geometry
from payload_common import params as schema
from payload_common import so3
import pytest

E3 = np.array([0.0, 0.0, 1.0])
L = 2.0
RHO = np.array([1.0, 0.0, 0.0])
DT = 0.005


def _cfg(index=1, **flat_over):
    cfg, dt = agent_config.build({**schema.defaults(), 'controller': 'baseline',
                                  'actuators.enabled': False, **flat_over}, index)
    assert dt == DT
    return cfg


def _inputs(**kw):
    base = dict(rel_pos_world=RHO - L * E3, rel_acc_world=np.zeros(3),
                R_world_payload=np.eye(3), omega_payload_frd=np.zeros(3),
                domega_payload_frd=np.zeros(3), R_world_drone=np.eye(3),
                omega_drone_frd=np.zeros(3), q_des_world=E3, dq_des_world=np.zeros(3),
                force_des=12.0, acc_payload_world=np.zeros(3))
    base.update(kw)
    return ac.AgentInputs(**base)


def test_build_reads_the_assumed_model_of_its_own_drone():
    cfg = _cfg(3, **{'gains.baseline.assumed_drone_mass': [1.0, 1.1, 1.3, 1.4],
                     'gains.baseline.assumed_drone_inertia_diag': [0.1, 0.2, 0.3]})
    assert isinstance(cfg, ba.BaselineAgentConfig) and agent_config.law(cfg) is ba
    assert cfg.mass == 1.3
    np.testing.assert_array_equal(cfg.inertia, [0.1, 0.2, 0.3])
    nominal = _cfg(2)
    assert nominal.mass == schema.DRONE_MASS_NOMINAL[1]
    np.testing.assert_array_equal(nominal.inertia, schema.DRONE_INERTIA_NOMINAL)
    # the simulator's drones.* never reach it
    other = _cfg(1, **{'drones.mass': [1.5] * 4, 'drones.inertia_scale': [2.0] * 4})
    assert other.mass == 1.0
    np.testing.assert_array_equal(other.inertia, schema.DRONE_INERTIA_NOMINAL)
    paper, _ = agent_config.build({**schema.defaults(), 'controller': 'paper',
                                   'control.backend': 'reference'}, 1)
    assert agent_config.law(paper) is ac


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match='mass'):
        dataclasses.replace(_cfg(), mass=0.0)
    with pytest.raises(ValueError, match='inertia'):
        dataclasses.replace(_cfg(), inertia=np.array([0.1, -0.1, 0.1]))


def test_desired_link_acceleration_is_the_tangent_pd_plus_centripetal():
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.normal(size=3)
        q /= np.linalg.norm(q)
        dq = rng.normal(size=3)
        dq -= (dq @ q) * q
        q_d = rng.normal(size=3)
        q_d /= np.linalg.norm(q_d)
        dq_d = rng.normal(size=3)
        a = ba.desired_link_acceleration(q, dq, q_d, dq_d, 36.0, 8.4)
        p = np.eye(3) - np.outer(q, q)
        np.testing.assert_allclose(a, p @ (36.0 * (q_d - q) + 8.4 * (dq_d - dq))
                                   - (dq @ dq) * q, atol=1e-12)
        # second derivative of |q|^2 = 1: q . ddq = -|dq|^2
        assert q @ a == pytest.approx(-(dq @ dq), abs=1e-12)


def test_drone_force_inverts_the_drone_newton_law():
    """u = m (ddp_d - G) - f_d q_d: with the true mass, m ddp = m G + u + f q gives
    ddp = ddp_d exactly when the tension is f = f_d and q = q_d."""
    cfg = _cfg()
    ddp_d = np.array([0.3, -0.2, 0.5])
    q_d = np.array([0.1, -0.2, 0.9])
    q_d /= np.linalg.norm(q_d)
    u = ba.drone_force(cfg, ddp_d, q_d, 12.0)
    np.testing.assert_allclose(u, 1.0 * (ddp_d - 9.81 * E3) - 12.0 * q_d, atol=1e-12)
    ddp = (1.0 * 9.81 * E3 + u + 12.0 * q_d) / 1.0
    np.testing.assert_allclose(ddp, ddp_d, atol=1e-12)


def test_desired_rotation_points_body_z_against_the_force():
    rng = np.random.default_rng(2)
    for _ in range(50):
        u = rng.normal(size=3) + np.array([0.0, 0.0, -20.0])
        r_d = ba.desired_rotation(u)
        np.testing.assert_allclose(r_d.T @ r_d, np.eye(3), atol=1e-12)
        assert np.linalg.det(r_d) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(r_d[:, 2], -u / np.linalg.norm(u), atol=1e-12)
        # heading psi = 0: b1_d lies in the plane of e1 and b3_d (no yaw)
        assert so3.rot_to_euler_zyx(r_d)[2] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(ba.desired_rotation(np.zeros(3)), np.eye(3), atol=1e-12)


def test_attitude_torque_is_the_geometric_pd_with_the_assumed_inertia():
    cfg = dataclasses.replace(_cfg(), inertia=np.array([0.05, 0.07, 0.2]))
    r_d = so3.exp_so3(np.array([0.1, 0.0, 0.0]))
    r = so3.exp_so3(np.array([0.0, 0.2, 0.05]))
    om = np.array([0.5, -0.3, 0.2])
    tau = ba.attitude_torque(cfg, r_d, r, om)
    j = np.diag([0.05, 0.07, 0.2])
    e_r = 0.5 * so3.vee(r_d.T @ r - r.T @ r_d)
    k_r, k_om = cfg.k_r, cfg.k_omega
    assert (k_r, k_om) == (144.0, 16.8)
    np.testing.assert_allclose(tau, -j @ (k_r * e_r + k_om * om) + np.cross(om, j @ om),
                               atol=1e-12)
    # linearised about R_d with the true inertia = assumed: J dOm = tau - Om x J Om
    # gives dOm = -k_r e_R - k_omega Om, a second-order loop (w_n 12 rad/s, damping 0.7)
    d_om = np.linalg.solve(j, tau - np.cross(om, j @ om))
    np.testing.assert_allclose(d_om, -k_r * e_r - k_om * om, atol=1e-10)


def test_step_composes_the_equations():
    cfg = _cfg(1)
    r_o = so3.exp_so3(np.array([0.02, -0.03, 0.05]))
    w_o = np.array([0.1, -0.05, 0.02])
    dw_o = np.array([0.3, 0.1, -0.2])
    acc_o = np.array([0.2, -0.1, 0.3])
    q_true = np.array([-0.2, 0.1, 0.97])
    q_true /= np.linalg.norm(q_true)
    rel = r_o @ RHO - L * q_true
    r_i = so3.exp_so3(np.array([0.05, 0.02, 0.0]))
    om_i = np.array([0.2, 0.1, -0.1])
    q_d = np.array([-0.25, 0.0, math.sqrt(1 - 0.0625)])
    dq_d = np.array([0.01, 0.02, 0.0])
    inp = _inputs(rel_pos_world=rel, R_world_payload=r_o, omega_payload_frd=w_o,
                  domega_payload_frd=dw_o, acc_payload_world=acc_o, R_world_drone=r_i,
                  omega_drone_frd=om_i, q_des_world=2.0 * q_d, dq_des_world=dq_d,
                  force_des=13.0)
    st, out = ba.step(cfg, ba.initial_state(cfg), inp, DT)
    _, est = link_kf.step(cfg.kf, link_kf.initial_state(cfg.kf), rel, np.zeros(3), r_o, w_o,
                          dw_o, DT)
    np.testing.assert_allclose(out.q_hat, est.q_unit, atol=1e-12)
    ddq_d = ba.desired_link_acceleration(est.q_unit, est.dq_tangent, q_d, dq_d, cfg.k_q,
                                         cfg.k_w)
    ddp_d = geometry.drone_accelerations(acc_o, r_o, w_o, dw_o, RHO, L, ddq_d)
    # eq. (27) written out
    np.testing.assert_allclose(
        ddp_d, acc_o + r_o @ (np.cross(dw_o, RHO) + np.cross(w_o, np.cross(w_o, RHO)))
        - L * ddq_d, atol=1e-12)
    u = 1.0 * (ddp_d - 9.81 * E3) - 13.0 * q_d
    np.testing.assert_allclose(out.u_world, u, atol=1e-12)
    assert out.thrust == pytest.approx(-u @ r_i[:, 2], rel=1e-12)
    r_d = ba.desired_rotation(u)
    np.testing.assert_allclose(out.torque_body, ba.attitude_torque(cfg, r_d, r_i, om_i),
                               atol=1e-12)
    np.testing.assert_allclose(out.Phi_d, so3.rot_to_euler_zyx(r_d), atol=1e-12)
    assert out.saturated == (False, False, False, False)


def test_hover_on_the_set_point_holds_own_weight_and_the_link_force():
    cfg = _cfg()
    _, out = ba.step(cfg, ba.initial_state(cfg), _inputs(), DT)
    # q = q_d = e3, nothing moves: u = -m G - f_d e3, thrust m g + f_d, no torque
    np.testing.assert_allclose(out.u_world, [0.0, 0.0, -9.81 - 12.0], atol=1e-9)
    assert out.thrust == pytest.approx(9.81 + 12.0, rel=1e-9)
    np.testing.assert_allclose(out.torque_body, 0.0, atol=1e-12)


def test_assumed_mass_scales_the_weight_it_compensates():
    light = _cfg(1, **{'gains.baseline.assumed_drone_mass': [0.7, 1, 1, 1]})
    _, out = ba.step(light, ba.initial_state(light), _inputs(), DT)
    assert out.thrust == pytest.approx(0.7 * 9.81 + 12.0, rel=1e-9)


def test_rotor_limits_cut_the_command():
    cfg = _cfg(1, **{'actuators.enabled': True})
    assert cfg.rotors is not None
    _, out = ba.step(cfg, ba.initial_state(cfg), _inputs(force_des=200.0), DT)
    assert out.saturated[0]
    assert out.thrust == pytest.approx(4 * 12.5)


def test_needs_the_payload_acceleration():
    cfg = _cfg()
    with pytest.raises(ValueError, match='acc_payload_world'):
        ba.step(cfg, ba.initial_state(cfg), _inputs(acc_payload_world=None), DT)
    with pytest.raises(ValueError, match='acc_payload_world'):
        _inputs(acc_payload_world=np.array([0.0, math.inf, 0.0]))


def test_paper_and_tracking_agent_configs_hold_no_mass_or_inertia():
    """Even with an assumed mass in the parameters, a paper / tracking agent has none."""
    for ctrl in ('paper', 'tracking'):
        flat = {**schema.defaults(), 'controller': ctrl,
                'gains.baseline.assumed_drone_mass': [9.0, 9.0, 9.0, 9.0]}
        cfg, _ = agent_config.build(flat, 1)
        assert isinstance(cfg, ac.AgentConfig)
        names = {f.name for f in dataclasses.fields(cfg)}
        assert not {n for n in names if 'mass' in n or 'inertia' in n}, names
        assert '9.0' not in repr(cfg)
