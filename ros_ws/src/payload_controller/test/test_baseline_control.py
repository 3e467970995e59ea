"""Tests of the baseline's payload controller (payload_controller.baseline_control), equation
by equation: position PD, attitude PD on SO(3), plain min-norm pseudo-inverse, dq_i^d."""
import dataclasses
import math

import numpy as np
from payload_common import params as schema
from payload_common import reference
from payload_common import so3
from payload_controller import baseline_control as bc
from payload_controller import config as ctrl_config
from payload_controller import payload_control as pc
from payload_controller import pinv
import pytest

DT = 0.005


def _cfg(**overrides):
    cfg, dt = ctrl_config.build({**schema.defaults(), 'controller': 'baseline'})
    assert dt == DT
    return dataclasses.replace(cfg, **overrides)


def _meas(pos, vel=(0.0, 0.0, 0.0), r=np.eye(3), omega=(0.0, 0.0, 0.0)):
    return pc.PayloadMeasurement(pos_world=np.array(pos, dtype=float),
                                 vel_world=np.array(vel, dtype=float),
                                 quat_world_payload=so3.rot_to_quat(r),
                                 omega_body=np.array(omega, dtype=float))


def test_build_selects_the_baseline_and_its_gains():
    cfg = _cfg()
    assert isinstance(cfg, bc.BaselineControlConfig)
    assert ctrl_config.law(cfg) is bc
    paper, _ = ctrl_config.build({**schema.defaults(), 'controller': 'paper',
                                  'control.backend': 'reference'})
    assert ctrl_config.law(paper) is pc
    assert cfg.kp_pos == 2.0 and cfg.kd_pos == 2.0
    np.testing.assert_array_equal(cfg.kp_att, [2.0, 2.0, 6.0])
    flat = {**schema.defaults(), 'controller': 'baseline', 'gains.baseline.kp_pos': 3.5,
            'gains.baseline.kd_att': [1.0, 1.5, 2.5]}
    cfg2, _ = ctrl_config.build(flat)
    assert cfg2.kp_pos == 3.5
    np.testing.assert_array_equal(cfg2.kd_att, [1.0, 1.5, 2.5])


def test_bad_gains_are_rejected():
    with pytest.raises(ValueError, match='kp_pos'):
        _cfg(kp_pos=0.0)
    with pytest.raises(ValueError, match='kd_att'):
        _cfg(kd_att=np.array([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match='kp_att'):
        _cfg(kp_att=np.array([1.0, math.nan, 1.0]))


def test_position_pd_with_acceleration_feed_forward():
    cfg = _cfg()
    t = 20.0
    ref = reference.sample(cfg.reference, t)
    pos = ref.pos_world + np.array([0.1, -0.2, 0.05])
    vel = ref.vel_world + np.array([-0.3, 0.1, 0.2])
    _, out = bc.step(cfg, bc.initial_state(cfg), _meas(pos, vel), t, DT)
    expected = (ref.acc_world + 2.0 * (ref.pos_world - pos) + 2.0 * (ref.vel_world - vel))
    np.testing.assert_allclose(out.accel_des[:3], expected, rtol=0, atol=1e-12)


def test_attitude_pd_on_so3():
    cfg = _cfg()
    r = so3.exp_so3(np.array([0.1, -0.05, 0.2]))
    omega = np.array([0.3, -0.2, 0.1])
    _, out = bc.step(cfg, bc.initial_state(cfg), _meas([0.0, 4.2, -0.5], r=r, omega=omega),
                     0.0, DT)
    e_r = so3.attitude_error(np.eye(3), r)
    np.testing.assert_allclose(out.accel_des[3:], -np.array([2.0, 2.0, 6.0]) * e_r
                               - 2.0 * omega, rtol=0, atol=1e-12)
    # e_R of a rotation by theta about an axis is sin(theta) times the axis
    axis = np.array([0.6, 0.0, 0.8])
    np.testing.assert_allclose(so3.attitude_error(np.eye(3), so3.exp_so3(0.7 * axis)),
                               math.sin(0.7) * axis, atol=1e-12)


def test_links_are_the_plain_min_norm_pseudo_inverse():
    cfg = _cfg()
    r = so3.exp_so3(np.array([0.05, 0.02, -0.1]))
    omega = np.array([0.1, 0.2, -0.1])
    meas = _meas([0.3, 4.0, -0.4], vel=[0.1, 0.0, 0.0], r=r, omega=omega)
    _, out = bc.step(cfg, bc.initial_state(cfg), meas, 12.0, DT)
    # eq. (12) written out: mu = B^T (B B^T)^-1 (X^d - D)
    b = pinv.b_matrix(cfg.pinv, r)
    z = out.accel_des - pinv.d_vector(cfg.pinv, omega)
    mu = (b.T @ np.linalg.solve(b @ b.T, z)).reshape(4, 3)
    np.testing.assert_allclose(out.pinv.mu_world, mu, rtol=0, atol=1e-10)
    for i, link in enumerate(out.links):
        f = np.linalg.norm(mu[i])
        assert link.force_des == pytest.approx(f, rel=1e-12)
        np.testing.assert_allclose(link.q_des_world, -mu[i] / f, atol=1e-12)
    # the wrench is realised: sum mu = m_o (a^d - G)
    np.testing.assert_allclose(mu.sum(axis=0), cfg.pinv.mass * z[:3], atol=1e-9)


def test_hover_links_are_vertical_no_formation_term():
    """At rest on the reference the min-norm forces carry m_o g / 4 each, straight up: the
    baseline's desired links do not spread the drones (the paper's Lemma-3 rows would)."""
    cfg = _cfg()
    ref = reference.sample(cfg.reference, 0.0)
    _, out = bc.step(cfg, bc.initial_state(cfg), _meas(ref.pos_world), 0.0, DT)
    for link in out.links:
        np.testing.assert_allclose(link.q_des_world, [0.0, 0.0, 1.0], atol=1e-12)
        assert link.force_des == pytest.approx(5.0 * 9.81 / 4, rel=1e-12)


def test_link_rate_is_the_filtered_difference():
    cfg = _cfg()
    st = bc.initial_state(cfg)
    st, out0 = bc.step(cfg, st, _meas([0.0, 4.2, -0.5]), 10.0, DT)
    assert all(np.array_equal(link.dq_des_world, np.zeros(3)) for link in out0.links)
    st, out1 = bc.step(cfg, st, _meas([0.05, 4.2, -0.5], vel=[0.2, 0, 0]), 10.0 + DT, DT)
    q0 = np.array([link.q_des_world for link in out0.links])
    q1 = np.array([link.q_des_world for link in out1.links])
    expected = pc.link_rate_update(0.05, q0, q1, np.zeros((4, 3)), DT)
    got = np.array([link.dq_des_world for link in out1.links])
    np.testing.assert_allclose(got, expected, atol=1e-12)
    assert np.abs(got).max() > 0.0
    np.testing.assert_allclose(np.einsum('ij,ij->i', got, q1), 0.0, atol=1e-12)
    # the filter formula: a first-order low-pass of the backward difference, tangent
    raw = (q1 - q0) / DT
    lp = (DT / (0.05 + DT)) * raw
    np.testing.assert_allclose(expected, lp - np.einsum('ij,ij->i', lp, q1)[:, None] * q1,
                               atol=1e-12)
