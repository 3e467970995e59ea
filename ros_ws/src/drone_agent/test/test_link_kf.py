"""Tests of the link Kalman filter (Lemma-4, eqs. 25-30)."""
import dataclasses
import math

from drone_agent import config as agent_config
from drone_agent import link_kf
import numpy as np
from payload_common import params as schema
from payload_common.so3 import exp_so3
import pytest

L = 2.0
RHO = np.array([1.0, 0.0, 0.0])
AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])


def _theta(t):
    """Payload rotation angle about the fixed body axis AXIS [rad]."""
    return 0.08 * math.sin(1.3 * t) + 0.02 * t


def _payload(t):
    """Payload pose and motion: p_o, ddp_o (world_ned), R_o, w_o, dw_o (payload_frd)."""
    p_o = np.array([1.2 * math.sin(0.2 * math.pi * t), 4.2 * math.cos(0.1 * math.pi * t), -0.5])
    a = 0.2 * math.pi
    b = 0.1 * math.pi
    ddp_o = np.array([-1.2 * a * a * math.sin(a * t), -4.2 * b * b * math.cos(b * t), 0.0])
    r_o = exp_so3(_theta(t) * AXIS)
    dth = 0.08 * 1.3 * math.cos(1.3 * t) + 0.02
    ddth = -0.08 * 1.3 * 1.3 * math.sin(1.3 * t)
    return p_o, ddp_o, r_o, dth * AXIS, ddth * AXIS


def _q(t):
    """A smooth unit link vector (drone to joint), world_ned."""
    a = 0.35 + 0.15 * math.sin(2.1 * t)
    b = 0.9 * t + 0.3 * math.cos(1.7 * t)
    return np.array([math.sin(a) * math.cos(b), math.sin(a) * math.sin(b), math.cos(a)])


def _rel_pos(t):
    """p_i - p_o from eq. (25)."""
    _, _, r_o, _, _ = _payload(t)
    return r_o @ RHO - L * _q(t)


def _second_diff(f, t, h=1e-4):
    return (f(t + h) - 2.0 * f(t) + f(t - h)) / (h * h)


def _cfg(**kw):
    """Drone 1's filter as it flies (drone_agent.config.build from the schema)."""
    kf = agent_config.build({**schema.defaults(), 'controller': 'paper'}, 1)[0].kf
    assert kf.link_length == L and np.array_equal(kf.rho_payload, RHO)
    return dataclasses.replace(kf, **kw)


def test_eq26_recovers_q_from_geometry():
    cfg = _cfg()
    for t in (0.0, 0.7, 3.1):
        _, _, r_o, _, _ = _payload(t)
        y = link_kf.measurement_eq26(cfg, _rel_pos(t), r_o)
        np.testing.assert_allclose(y, _q(t), rtol=0.0, atol=1e-14)


def test_eq28_equals_second_derivative_of_q():
    """u_ob built from ddp_i - ddp_o, w_o, dw_o, R_o is ddq (finite differences of eq. 25)."""
    cfg = _cfg()
    for t in (0.2, 1.9, 4.4):
        _, _, r_o, w_o, dw_o = _payload(t)
        rel_acc = _second_diff(_rel_pos, t)
        u = link_kf.input_eq28(cfg, rel_acc, r_o, w_o, dw_o)
        np.testing.assert_allclose(u, _second_diff(_q, t), rtol=0.0, atol=1e-5)
    # and the payload-rotation terms matter (the test can fail): without them it is off
    _, _, r_o, w_o, dw_o = _payload(1.9)
    u0 = link_kf.input_eq28(cfg, _second_diff(_rel_pos, 1.9), r_o, 0.0 * w_o, 0.0 * dw_o)
    assert np.max(np.abs(u0 - _second_diff(_q, 1.9))) > 1e-3


def test_first_call_initialises_from_measurement():
    cfg = _cfg()
    _, _, r_o, w_o, dw_o = _payload(0.0)
    st, est = link_kf.step(cfg, link_kf.initial_state(cfg), _rel_pos(0.0), np.zeros(3), r_o,
                           w_o, dw_o, 0.005)
    assert st.initialized
    np.testing.assert_allclose(st.q, _q(0.0), atol=1e-14)
    np.testing.assert_array_equal(st.dq, np.zeros(3))
    assert st.p_qq == pytest.approx((0.01 / L) ** 2)
    assert st.p_dd == pytest.approx(0.05 ** 2)
    np.testing.assert_allclose(np.linalg.norm(est.q_unit), 1.0, atol=1e-14)


def _random_state(rng):
    return link_kf.LinkKfState(q=rng.normal(size=3), dq=rng.normal(size=3), p_qq=2e-5,
                               p_qd=3e-6, p_dd=4e-3, u_prev=rng.normal(size=3),
                               initialized=True)


def test_step_equals_hand_computed_predict_update():
    """One step against the textbook formulas, written out per axis with 2x2 matrices."""
    rng = np.random.default_rng(1)
    cfg = _cfg(sigma_acc_model=0.05)
    st = _random_state(rng)
    dt = 0.005
    r_o = exp_so3(np.array([0.1, -0.2, 0.05]))
    w_o = np.array([0.2, 0.1, -0.3])
    dw_o = np.array([-0.4, 0.5, 0.1])
    rel_pos = rng.normal(size=3)
    rel_acc = rng.normal(size=3)
    nxt, _ = link_kf.step(cfg, st, rel_pos, rel_acc, r_o, w_o, dw_o, dt)

    f = np.array([[1.0, dt], [0.0, 1.0]])
    b = np.array([dt * dt / 2.0, dt])
    s_u = (0.01 ** 2 + 0.05 ** 2) / L ** 2
    r = (0.01 / L) ** 2
    p0 = np.array([[st.p_qq, st.p_qd], [st.p_qd, st.p_dd]])
    y = (r_o @ RHO - rel_pos) / L
    for ax in range(3):
        x = np.array([st.q[ax], st.dq[ax]])
        x = f @ x + b * st.u_prev[ax]
        p = f @ p0 @ f.T + s_u * np.outer(b, b)
        k = p[:, 0] / (p[0, 0] + r)
        x = x + k * (y[ax] - x[0])
        p = (np.eye(2) - np.outer(k, [1.0, 0.0])) @ p
        assert nxt.q[ax] == pytest.approx(x[0], abs=1e-12)
        assert nxt.dq[ax] == pytest.approx(x[1], abs=1e-12)
        np.testing.assert_allclose([nxt.p_qq, nxt.p_qd, nxt.p_dd],
                                   [p[0, 0], p[0, 1], p[1, 1]], rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(nxt.u_prev,
                               link_kf.input_eq28(cfg, rel_acc, r_o, w_o, dw_o), atol=1e-15)


def test_eq30_matrices_are_exact_discretisation():
    f_d, b_d, c_ob, q_d, r = link_kf.matrices_eq30(_cfg(), 0.01)
    eye = np.eye(3)
    np.testing.assert_allclose(f_d, np.block([[eye, 0.01 * eye], [0 * eye, eye]]), atol=1e-15)
    np.testing.assert_allclose(b_d, np.vstack([0.5e-4 * eye, 0.01 * eye]), atol=1e-15)
    np.testing.assert_array_equal(c_ob, np.hstack([eye, 0 * eye]))
    np.testing.assert_allclose(r, (0.01 / L) ** 2 * eye, rtol=1e-15)
    np.testing.assert_allclose(q_d, (0.01 / L) ** 2 * b_d @ b_d.T, rtol=1e-15)


def test_fast_path_matches_filterpy_to_1e12():
    rng = np.random.default_rng(2)
    cfg = _cfg(sigma_acc_model=0.02)
    st = _random_state(rng)
    x = np.concatenate([st.q, st.dq])
    p = link_kf.covariance_6x6(st)
    u_prev = st.u_prev
    for k in range(200):
        dt = 0.005 * (1.0 + 0.5 * math.sin(k))
        r_o = exp_so3(0.1 * rng.normal(size=3))
        w_o = rng.normal(size=3)
        dw_o = rng.normal(size=3)
        rel_pos = rng.normal(size=3)
        rel_acc = rng.normal(size=3)
        st, _ = link_kf.step(cfg, st, rel_pos, rel_acc, r_o, w_o, dw_o, dt)
        y = link_kf.measurement_eq26(cfg, rel_pos, r_o)
        x, p = link_kf.step_filterpy(cfg, x, p, u_prev, y, dt)
        u_prev = link_kf.input_eq28(cfg, rel_acc, r_o, w_o, dw_o)
        np.testing.assert_allclose(np.concatenate([st.q, st.dq]), x, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(link_kf.covariance_6x6(st), p, rtol=0.0, atol=1e-12)


def test_noisy_link_motion_estimate_beats_raw_measurement():
    """sigma 0.01 m / 0.01 m/s^2 per axis (errata 11): q error RMS well below sigma_pos / l."""
    rng = np.random.default_rng(3)
    cfg = _cfg()
    dt = 0.005
    st = link_kf.initial_state(cfg)
    err_q, err_raw, err_dq = [], [], []
    h = 1e-4
    for k in range(int(20.0 / dt)):
        t = k * dt
        _, _, r_o, w_o, dw_o = _payload(t)
        rel_pos = _rel_pos(t) + rng.normal(scale=0.01, size=3)
        rel_acc = _second_diff(_rel_pos, t) + rng.normal(scale=0.01, size=3)
        st, est = link_kf.step(cfg, st, rel_pos, rel_acc, r_o, w_o, dw_o, dt)
        if t > 3.0:
            q_true = _q(t)
            dq_true = (_q(t + h) - _q(t - h)) / (2.0 * h)
            err_q.append(est.q_unit - q_true)
            err_raw.append(link_kf.measurement_eq26(cfg, rel_pos, r_o) - q_true)
            err_dq.append(est.dq_tangent - dq_true)
    rms_q = math.sqrt(np.mean(np.square(err_q)))
    rms_raw = math.sqrt(np.mean(np.square(err_raw)))
    rms_dq = math.sqrt(np.mean(np.square(err_dq)))
    assert rms_raw == pytest.approx(0.01 / L, rel=0.05)
    assert rms_q < 0.25 * 0.01 / L
    assert rms_dq < 0.01


@pytest.mark.parametrize('kw, match', [
    ({'link_length': 0.0}, 'link_length'),
    ({'sigma_pos': -1.0}, 'sigma_pos'),
    ({'sigma_acc': float('nan')}, 'sigma_acc'),
    ({'sigma_acc_model': -0.1}, 'sigma_acc_model'),
    ({'sigma_rate_init': 0.0}, 'sigma_rate_init'),
    ({'rho_payload': (1.0, 0.0)}, 'rho_payload'),
    ({'rho_payload': (1.0, float('inf'), 0.0)}, 'rho_payload'),
])
def test_config_validation_raises(kw, match):
    with pytest.raises(ValueError, match=match):
        _cfg(**kw)


def test_dt_validation_raises():
    cfg = _cfg()
    _, _, r_o, w_o, dw_o = _payload(0.0)
    st, _ = link_kf.step(cfg, link_kf.initial_state(cfg), _rel_pos(0.0), np.zeros(3), r_o,
                         w_o, dw_o, 0.005)
    with pytest.raises(ValueError, match='dt'):
        link_kf.step(cfg, st, _rel_pos(0.0), np.zeros(3), r_o, w_o, dw_o, 0.0)


def test_finite_offsets_whose_sum_overflows_are_accepted():
    """Every element finite, their sum not (1e308 + 1e308 = inf): still a valid input."""
    rho = (1e308, 1e308, 0.0)
    cfg = link_kf.LinkKfConfig(link_length=L, rho_payload=rho, sigma_pos=0.01, sigma_acc=0.01,
                               sigma_acc_model=0.0, sigma_rate_init=0.05)
    np.testing.assert_array_equal(cfg.rho_payload, rho)
    with pytest.raises(ValueError, match='rho_payload'):
        link_kf.LinkKfConfig(link_length=L, rho_payload=(1e308, float('nan'), 0.0),
                             sigma_pos=0.01, sigma_acc=0.01, sigma_acc_model=0.0,
                             sigma_rate_init=0.05)
