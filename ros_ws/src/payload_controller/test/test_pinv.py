"""Tests of the PINV module (payload_controller.pinv; Definition-2, Lemmas 2-3)."""
import dataclasses
import math

import numpy as np
from payload_common import params as schema
from payload_common import so3
from payload_controller import config as ctrl_config
from payload_controller import pinv
import pytest

FLYING = ctrl_config.build({**schema.defaults(), 'controller': 'paper'})[0].pinv


def _pinv_cfg(**overrides):
    """The controller's PINV configuration as it flies (schema), with ``overrides``."""
    return dataclasses.replace(FLYING, **overrides)


CFG = _pinv_cfg()  # Sec. IV: m_o = 5, J_o = 0.83 I, d1 = d2 = 1, l = 2, r = 3


def test_flying_geometry_is_sec_iv():
    assert (CFG.mass, CFG.d1, CFG.d2, CFG.link_length, CFG.r_x_des, CFG.r_y_des) == (
        5.0, 1.0, 1.0, 2.0, 3.0, 3.0)
    np.testing.assert_array_equal(CFG.inertia, np.diag([0.83] * 3))


def _random_case(rng):
    r = so3.euler_zyx_to_rot(rng.uniform(-0.4, 0.4, 3))
    omega = rng.normal(scale=0.5, size=3)
    accel = np.concatenate([rng.normal(scale=1.0, size=3), rng.normal(scale=0.5, size=3)])
    return r, omega, accel


def _torque_body(cfg, r, mu_world):
    mu_body = mu_world @ r
    return sum(np.cross(rho, m) for rho, m in zip(cfg.rho_body, mu_body))


def test_b_matrix_is_eq10_and_full_rank():
    rng = np.random.default_rng(1)
    r, _, _ = _random_case(rng)
    b = pinv.b_matrix(CFG, r)
    assert b.shape == (6, 12)
    assert np.linalg.matrix_rank(b) == 6
    mu = rng.normal(size=12)
    acc_lin = mu.reshape(4, 3).sum(axis=0) / CFG.mass
    acc_ang = np.linalg.solve(CFG.inertia, _torque_body(CFG, r, mu.reshape(4, 3)))
    np.testing.assert_allclose(b @ mu, np.concatenate([acc_lin, acc_ang]), atol=1e-13)
    assert np.linalg.matrix_rank(pinv.b_ext_matrix(CFG, r)) == 10


def test_min_norm_lemma2_solves_b_mu_equals_z():
    rng = np.random.default_rng(2)
    for _ in range(10):
        r, omega, accel = _random_case(rng)
        res = pinv.solve_min_norm(CFG, r, omega, accel)
        z = accel - pinv.d_vector(CFG, omega)
        np.testing.assert_allclose(pinv.b_matrix(CFG, r) @ res.mu_world.reshape(-1), z,
                                   atol=1e-12)
        np.testing.assert_allclose(res.mu_world, -res.force[:, None] * res.q_des_world,
                                   atol=1e-12)


def test_extended_pinv_rows_hold_to_round_off():
    rng = np.random.default_rng(3)
    for _ in range(20):
        r, omega, accel = _random_case(rng)
        res = pinv.solve(CFG, r, omega, accel)
        z = accel - pinv.d_vector(CFG, omega)
        mu = res.mu_world.reshape(-1)
        np.testing.assert_allclose(pinv.b_matrix(CFG, r) @ mu, z, atol=1e-12)
        mu_o = res.mu_world @ r
        k1, k2 = pinv.formation_k(CFG, CFG.mass * r.T @ z[:3])
        assert mu_o[0, 0] + mu_o[1, 0] == pytest.approx(0.0, abs=1e-12)
        assert mu_o[2, 1] + mu_o[3, 1] == pytest.approx(0.0, abs=1e-12)
        assert mu_o[0, 0] == pytest.approx(k1, abs=1e-12)
        assert mu_o[2, 1] == pytest.approx(k2, abs=1e-12)
        np.testing.assert_allclose(np.linalg.norm(res.q_des_world, axis=1), 1.0, atol=1e-14)


def test_fast_body_form_equals_literal_eq23():
    rng = np.random.default_rng(4)
    for _ in range(20):
        r, omega, accel = _random_case(rng)
        fast = pinv.solve(CFG, r, omega, accel)
        ref = pinv.solve_reference(CFG, r, omega, accel)
        np.testing.assert_allclose(fast.mu_world, ref.mu_world, rtol=0, atol=1e-11)
        np.testing.assert_allclose(fast.k, ref.k, rtol=1e-13)
        np.testing.assert_allclose(fast.q_des_world, ref.q_des_world, atol=1e-12)


def test_hover_formation_geometry_eq16_exact():
    res = pinv.solve(CFG, np.eye(3), np.zeros(3), np.zeros(6))
    m_g = CFG.mass * CFG.gravity
    np.testing.assert_allclose(res.mu_world.sum(axis=0), [0.0, 0.0, -m_g], atol=1e-12)
    np.testing.assert_allclose(_torque_body(CFG, np.eye(3), res.mu_world), 0.0, atol=1e-12)
    np.testing.assert_allclose(res.mu_world[:, 2], -m_g / 4.0, atol=1e-12)
    h1, h2 = CFG.h
    assert h1 == pytest.approx(0.25) and h2 == pytest.approx(0.25)
    # Erratum 3 geometry: q_1^o(1) = -h1, so r_x = 2 d1 - 2 l q_1^o(1) = r_x^d.
    np.testing.assert_allclose(res.q_des_world, CFG.q_nominal_body, atol=1e-14)
    r_x, r_y = pinv.formation_distances(CFG, np.eye(3), res.q_des_world)
    assert r_x == pytest.approx(3.0, abs=1e-13)
    assert r_y == pytest.approx(3.0, abs=1e-13)
    assert res.k[0] > 0.0 and res.k[1] > 0.0


def test_hover_formation_exact_for_tilted_and_yawed_payload():
    r = so3.euler_zyx_to_rot([0.1, -0.05, 0.7])
    res = pinv.solve(CFG, r, np.zeros(3), np.zeros(6))
    r_x, r_y = pinv.formation_distances(CFG, r, res.q_des_world)
    assert r_x == pytest.approx(CFG.r_x_des, abs=1e-12)
    assert r_y == pytest.approx(CFG.r_y_des, abs=1e-12)


def test_erratum3_printed_negative_k_closes_formation():
    res = pinv.solve(CFG, np.eye(3), np.zeros(3), np.zeros(6))
    printed = pinv.solve(CFG, np.eye(3), np.zeros(3), np.zeros(6), k=-res.k)
    h1, h2 = CFG.h
    r_x, r_y = pinv.formation_distances(CFG, np.eye(3), printed.q_des_world)
    assert r_x == pytest.approx(2 * CFG.d1 - 2 * CFG.link_length * h1, abs=1e-12)
    assert r_x == pytest.approx(1.0, abs=1e-12)
    assert r_y == pytest.approx(2 * CFG.d2 - 2 * CFG.link_length * h2, abs=1e-12)


def test_erratum4_h2_uses_rho3_y():
    cfg = _pinv_cfg(d1=1.0, d2=0.5, r_x_des=3.0, r_y_des=2.0)
    assert cfg.h[1] == pytest.approx((2.0 - 2 * 0.5) / (2 * 2.0))
    res = pinv.solve(cfg, np.eye(3), np.zeros(3), np.zeros(6))
    r_x, r_y = pinv.formation_distances(cfg, np.eye(3), res.q_des_world)
    assert (r_x, r_y) == (pytest.approx(3.0, abs=1e-12), pytest.approx(2.0, abs=1e-12))
    # The printed h2 (|rho_3(1)| = 0) would aim at the wrong separation.
    h2_printed = 2.0 / (2 * 2.0)
    assert h2_printed != pytest.approx(cfg.h[1])


def test_formation_below_joint_spacing_has_negative_k():
    cfg = _pinv_cfg(r_x_des=1.5, r_y_des=1.0)
    res = pinv.solve(cfg, np.eye(3), np.zeros(3), np.zeros(6))
    assert res.k[0] < 0.0 and res.k[1] < 0.0
    r_x, r_y = pinv.formation_distances(cfg, np.eye(3), res.q_des_world)
    assert r_x == pytest.approx(1.5, abs=1e-12) and r_y == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize('kwargs, name', [
    (dict(r_x_des=6.0), 'r_x_des'), (dict(r_x_des=0.0), 'r_x_des'),
    (dict(r_y_des=-1.0), 'r_y_des'), (dict(r_y_des=6.5), 'r_y_des'),
    (dict(d1=3.0, r_x_des=1.0), 'r_x_des'), (dict(mass=0.0), 'mass'),
    (dict(link_length=math.nan), 'link_length'), (dict(inertia=(1.0, -1.0, 1.0)), 'inertia'),
])
def test_remark2_and_config_validation(kwargs, name):
    with pytest.raises(ValueError, match=name):
        _pinv_cfg(**kwargs)


def test_remark2_message_names_bound():
    with pytest.raises(ValueError, match=r'Remark-2.*2 \(d \+ l\) = 6'):
        _pinv_cfg(r_x_des=6.0)


def test_zero_force_link_falls_back_to_nominal_direction():
    # Free fall: Z = 0, no link force at all.
    accel = np.array([0.0, 0.0, CFG.gravity, 0.0, 0.0, 0.0])
    res = pinv.solve(CFG, np.eye(3), np.zeros(3), accel)
    np.testing.assert_allclose(res.force, 0.0, atol=1e-12)
    np.testing.assert_allclose(res.q_des_world, CFG.q_nominal_body)


def _residual(cfg, r, omega, accel):
    res = pinv.solve(cfg, r, omega, accel)
    r_x, r_y = pinv.formation_distances(cfg, r, res.q_des_world)
    return max(abs(r_x - cfg.r_x_des), abs(r_y - cfg.r_y_des))


def _sec4_accel(t):
    w1, w2 = 0.2 * math.pi, 0.1 * math.pi
    return np.array([-1.2 * w1 ** 2 * math.sin(w1 * t), -4.2 * w2 ** 2 * math.cos(w2 * t), 0.0])


def test_erratum6_equal_split_exact_without_torque():
    """With no torque demand the min-norm split IS the equal split of eq. (19)."""
    rng = np.random.default_rng(6)
    for t in np.linspace(0.0, 20.0, 101):
        r = so3.euler_zyx_to_rot(rng.uniform(-0.1, 0.1, 3))
        omega = rng.normal(scale=0.3, size=3)  # J_o isotropic: omega x J omega = 0
        accel = np.concatenate([_sec4_accel(t), np.zeros(3)])
        assert _residual(CFG, r, omega, accel) < 1e-12


def test_erratum6_residual_with_angular_demand_and_exact_mode():
    """Erratum 6 measured: an angular-acceleration demand breaks the equal split.

    Measured on the Sec. IV accelerations: about 1e-5 m at 0.1 rad/s^2 per axis and
    2.4e-4 m at 0.5 rad/s^2; formation_mode='exact' removes it to round-off.
    """
    exact = _pinv_cfg(formation_mode='exact')
    worst = {0.1: 0.0, 0.5: 0.0}
    for t in np.linspace(0.0, 20.0, 201):
        for mag in worst:
            for axis in range(3):
                dw = np.zeros(3)
                dw[axis] = mag
                accel = np.concatenate([_sec4_accel(t), dw])
                worst[mag] = max(worst[mag], _residual(CFG, np.eye(3), np.zeros(3), accel))
                assert _residual(exact, np.eye(3), np.zeros(3), accel) < 1e-12
        accel = np.concatenate([_sec4_accel(t), [0.5, 0.5, 0.5]])
        assert _residual(exact, np.eye(3), np.zeros(3), accel) < 1e-12
    assert 1e-6 < worst[0.1] < 2e-5
    assert worst[0.1] < worst[0.5] < 1e-3


def test_exact_mode_keeps_all_eq23_rows_and_equals_paper_at_rest():
    exact = _pinv_cfg(formation_mode='exact')
    rng = np.random.default_rng(7)
    for _ in range(20):
        r, omega, accel = _random_case(rng)
        res = pinv.solve(exact, r, omega, accel)
        z = accel - pinv.d_vector(exact, omega)
        np.testing.assert_allclose(pinv.b_matrix(exact, r) @ res.mu_world.reshape(-1), z,
                                   atol=1e-12)
        mu_o = res.mu_world @ r
        assert mu_o[0, 0] + mu_o[1, 0] == pytest.approx(0.0, abs=1e-12)
        assert mu_o[2, 1] + mu_o[3, 1] == pytest.approx(0.0, abs=1e-12)
        r_x, r_y = pinv.formation_distances(exact, r, res.q_des_world)
        assert r_x == pytest.approx(3.0, abs=1e-12) and r_y == pytest.approx(3.0, abs=1e-12)
    hover_exact = pinv.solve(exact, np.eye(3), np.zeros(3), np.zeros(6))
    hover_paper = pinv.solve(CFG, np.eye(3), np.zeros(3), np.zeros(6))
    np.testing.assert_allclose(hover_exact.k, hover_paper.k, rtol=1e-14)


def test_formation_mode_validated():
    with pytest.raises(ValueError, match='formation_mode'):
        _pinv_cfg(formation_mode='equal')
