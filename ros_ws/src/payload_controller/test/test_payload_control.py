"""Tests of the payload controller core (payload_controller.payload_control)."""
import dataclasses
import math
import pathlib

import numpy as np
from payload_common import amfc
from payload_common import params as schema
from payload_common import reference
from payload_common import so3
from payload_controller import config as ctrl_config
from payload_controller import payload_control as pc
import pytest

YAML = (pathlib.Path(__file__).resolve().parents[2] / 'payload_bringup' / 'config'
        / 'payload_transport.yaml')


def paper_config(**overrides):
    """The 'paper' configuration as it flies (schema defaults, payload_controller.config)."""
    cfg, _ = ctrl_config.build({**schema.defaults(), 'controller': 'paper'})
    return dataclasses.replace(cfg, **overrides)


def tracking_config(**overrides):
    """The 'tracking' configuration as it flies."""
    cfg, _ = ctrl_config.build({**schema.defaults(), 'controller': 'tracking'})
    return dataclasses.replace(cfg, **overrides)


# The plant of these tests is the payload with an unmodelled extra mass (the drones' mass
# that nobody carries): the 'tracking' controller as it was before the agents carried
# their own weight and inertia (docs/decisions.md section 12): c_a = 1, AMFC-1 Q = 1,
# k_a_yaw = 3, AMFC-2 yaw bound 1.5.
PRE_S12 = {'gains.tracking.acc_ff_gain': 1.0, 'gains.tracking.amfc1.q': [1.0] * 3,
           'gains.tracking.k_a_yaw': 3.0, 'gains.tracking.amfc2.a_hat_max': [0.0, 0.0, 1.5]}


def tracking_unweighted_config(**overrides):
    """'tracking' for a plant whose extra (drone) mass nobody carries (:data:`PRE_S12`)."""
    cfg, _ = ctrl_config.build({**schema.defaults(), 'controller': 'tracking', **PRE_S12})
    return dataclasses.replace(cfg, **overrides)


def _meas(pos, vel=(0.0, 0.0, 0.0), r=np.eye(3), omega=(0.0, 0.0, 0.0)):
    return pc.PayloadMeasurement(pos_world=np.array(pos, dtype=float),
                                 vel_world=np.array(vel, dtype=float),
                                 quat_world_payload=so3.rot_to_quat(r),
                                 omega_body=np.array(omega, dtype=float))


def _fly(cfg, t_end, dt=0.005, extra_mass=0.0, dist=(0.0, 0.0, 0.0), p0=None, r0=None,
         lag=0.0):
    """Payload-only plant driven by ideal links that realise the PINV forces mu_i^d.

    ``extra_mass`` [kg] is accelerated by the link forces but carries its own weight: the
    errata-14 model of the drones (m_o + sum m_i) a = sum mu + m_o G. ``lag`` [s] is a
    first-order lag between commanded and applied link forces. ``dist`` [N] is an unknown
    constant force (world_ned). Semi-implicit Euler at the control period.
    """
    pcfg = cfg.pinv
    m_eff = pcfg.mass + extra_mass
    weight = np.array([0.0, 0.0, pcfg.gravity * pcfg.mass])
    dist = np.asarray(dist, dtype=float)
    skews = [so3.skew(rho) for rho in pcfg.rho_body]
    st = pc.initial_state(cfg)
    p = reference.sample(cfg.reference, 0.0).pos_world if p0 is None else np.array(p0)
    v = np.zeros(3)
    r = np.eye(3) if r0 is None else r0
    w = np.zeros(3)
    mu_app = None
    log = []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        st, out = pc.step(cfg, st, _meas(p, v, r, w), t, dt)
        mu_cmd = out.pinv.mu_world
        mu_app = mu_cmd if (mu_app is None or lag == 0.0) else (
            mu_app + (dt / lag) * (mu_cmd - mu_app))
        mu_body = mu_app @ r
        tau = sum(s @ m for s, m in zip(skews, mu_body))
        v = v + dt * (mu_app.sum(axis=0) + weight + dist) / m_eff
        p = p + dt * v
        w = w + dt * (pcfg.inertia_inv @ (tau - np.cross(w, pcfg.inertia @ w)))
        r = r @ so3.exp_so3(w * dt)
        log.append((t, p, out, st))
        if not (np.all(np.isfinite(p)) and np.linalg.norm(p) < 1e3):
            break
    return log


def _pos_errors(log, t_from):
    return np.array([np.linalg.norm(p - out.ref.pos_world) for t, p, out, _ in log
                     if t >= t_from])


def test_at_rest_exact_weight_compensation_holds_payload():
    cfg = tracking_config()
    start = reference.sample(cfg.reference, 0.0).pos_world
    st = pc.initial_state(cfg)
    for k in range(3):  # inside the hold: zero errors, zero reference rates
        st, out = pc.step(cfg, st, _meas(start), 0.005 * k, 0.005)
        np.testing.assert_allclose(out.accel_des, 0.0, atol=1e-15)
        mu = np.array([-link.force_des * link.q_des_world for link in out.links])
        m_g = cfg.pinv.mass * cfg.pinv.gravity
        np.testing.assert_allclose(mu.sum(axis=0), [0.0, 0.0, -m_g], atol=1e-12)
        torque = sum(np.cross(rho, m) for rho, m in zip(cfg.pinv.rho_body, mu))
        np.testing.assert_allclose(torque, 0.0, atol=1e-12)
        np.testing.assert_allclose(mu[:, 2], -m_g / 4.0, atol=1e-12)


def test_outputs_contract_and_link_setpoints():
    cfg = paper_config()
    st, out = pc.step(cfg, pc.initial_state(cfg), _meas([0.1, 4.0, -0.4], [0.2, 0, 0]),
                      0.0, 0.005)
    assert len(out.links) == 4
    for link in out.links:
        assert isinstance(link, pc.LinkSetpoint)
        assert link.q_des_world.shape == (3,) and link.dq_des_world.shape == (3,)
        assert isinstance(link.force_des, float) and link.force_des > 0.0
        assert np.linalg.norm(link.q_des_world) == pytest.approx(1.0, abs=1e-14)
        assert link.q_des_world[2] > 0.0  # drone above its joint (NED: q points down)
        np.testing.assert_array_equal(link.dq_des_world, 0.0)
    assert out.accel_des.shape == (6,)
    with pytest.raises(Exception):
        out.links[0].force_des = 1.0


def test_non_finite_pinv_output_is_an_error_not_a_nan_set_point(monkeypatch):
    """A PINV result with a NaN (a formation separation without solution after a large
    disturbance: the k of erratum 6) raises ValueError naming it, so the node rejects the
    sample and keeps its state instead of radioing NaN set-points."""
    from payload_controller import pinv
    cfg = tracking_config()
    st0 = pc.initial_state(cfg)
    meas = _meas([0.3, 4.0, -0.6], [0.1, -0.1, 0.05])
    good = pinv.solve

    def nan_k(*args, **kw):
        res = good(*args, **kw)
        return dataclasses.replace(res, force=np.full(4, math.nan),
                                   k=np.array([math.nan, 0.0]))
    monkeypatch.setattr(pinv, 'solve', nan_k)
    with pytest.raises(ValueError, match='non-finite link set-points'):
        pc.step(cfg, st0, meas, 3.0, 0.005)
    monkeypatch.setattr(pinv, 'solve', good)
    _st, out = pc.step(cfg, st0, meas, 3.0, 0.005)
    assert all(math.isfinite(link.force_des) for link in out.links)


def test_step_is_pure_and_deterministic():
    cfg = tracking_config()
    st0 = pc.initial_state(cfg)
    meas = _meas([0.3, 4.0, -0.6], [0.1, -0.1, 0.05], so3.euler_zyx_to_rot([0.02, -0.01, 0.1]),
                 [0.01, 0.02, -0.03])
    copies = [a.copy() for a in (meas.pos_world, meas.vel_world, st0.amfc1.g_hat)]
    st1, out1 = pc.step(cfg, st0, meas, 3.0, 0.005)
    st2, out2 = pc.step(cfg, st0, meas, 3.0, 0.005)
    np.testing.assert_array_equal(out1.accel_des, out2.accel_des)
    np.testing.assert_array_equal(st1.amfc1.g_hat, st2.amfc1.g_hat)
    for before, after in zip(copies, (meas.pos_world, meas.vel_world, st0.amfc1.g_hat)):
        np.testing.assert_array_equal(before, after)


def test_paper_gains_that_fly_are_table1_with_errata7_swap():
    """The controller configuration built from the shipped yaml ('paper') is Table I."""
    cfg, _ = ctrl_config.build(schema.load_files([YAML], {'controller': 'paper'}))
    assert cfg.k_a_yaw is None and cfg.amfc2.a_hat_max is None
    assert (cfg.k_p, cfg.k_a) == (1.0, 1.0)
    for a in (cfg.amfc1, cfg.amfc2):
        np.testing.assert_array_equal(a.q, 1.0)
        np.testing.assert_array_equal(a.r, 1.0)
        np.testing.assert_array_equal(a.gamma1, 1e3)
        np.testing.assert_array_equal(a.gamma2, 1e3)
        assert a.beta1 == 1.0
    assert cfg.amfc1.beta2 == 1.0 and cfg.amfc2.beta2 == 1e-3
    assert cfg.vel_ff_gain == 0.0 and cfg.acc_ff_gain == 0.0
    assert cfg.reference.hold_time == 0.0
    trk, _ = ctrl_config.build(schema.load_files([YAML], {'controller': 'tracking'}))
    assert trk.vel_ff_gain == 1.0 and trk.acc_ff_gain == 0.0   # the agents carry the rest
    assert trk.reference.hold_time > 0.0 and trk.reference.blend_time > 0.0


@pytest.mark.parametrize('kwargs, name', [
    (dict(k_p=0.0), 'k_p'), (dict(k_a=-1.0), 'k_a'), (dict(vel_ff_gain=-1.0), 'vel_ff_gain'),
    (dict(dxd_source='euler'), 'dxd_source'), (dict(link_rate_tau=0.0), 'link_rate_tau'),
    (dict(amfc1=amfc.AmfcConfig.uniform(2)), 'amfc1'), (dict(pinv=None), 'pinv'),
    (dict(link_rate_ff=1), 'link_rate_ff'),
])
def test_config_validation(kwargs, name):
    with pytest.raises(ValueError, match=name):
        paper_config(**kwargs)


def test_measurement_and_dt_validation():
    with pytest.raises(ValueError, match='quat_world_payload'):
        pc.PayloadMeasurement(pos_world=np.zeros(3), vel_world=np.zeros(3),
                              quat_world_payload=np.zeros(3), omega_body=np.zeros(3))
    cfg = paper_config()
    with pytest.raises(ValueError, match='dt'):
        pc.step(cfg, pc.initial_state(cfg), _meas([0, 4.2, -0.5]), 0.0, 0.0)


def test_hover_rejects_unknown_force_and_offset():
    cfg = paper_config(reference=reference.ReferenceConfig.hover((0.0, 0.0, -1.0)))
    log = _fly(cfg, 25.0, p0=[0.3, -0.2, -0.8], dist=(1.0, -1.0, 5.0), extra_mass=4.0)
    assert log[-1][0] == pytest.approx(25.0 - 0.005)
    assert _pos_errors(log, 24.0).max() < 0.01


def test_attitude_loop_restores_level_payload():
    cfg = paper_config(reference=reference.ReferenceConfig.hover((0.0, 0.0, -1.0)))
    log = _fly(cfg, 15.0, r0=so3.euler_zyx_to_rot([0.1, -0.08, 0.2]))
    euler_end = log[-1][2].euler
    assert np.max(np.abs(euler_end)) < 2e-3
    assert np.max(np.abs(log[0][2].euler)) == pytest.approx(0.2)


def test_erratum12_paper_design_lags_tracking_config_tracks():
    paper = _pos_errors(_fly(paper_config(), 30.0, extra_mass=4.0), 15.0)
    tracking = _pos_errors(_fly(tracking_unweighted_config(), 30.0, extra_mass=4.0), 15.0)
    carried = _pos_errors(_fly(tracking_config(), 30.0), 15.0)   # section 12: no extra mass
    assert carried.max() < 0.03
    # k_p = 1 with no feed-forward is a first-order lag: about 1.4 m behind (measured).
    assert paper.max() > 1.0
    assert tracking.max() < 0.03


def test_erratum14_acceleration_feedforward_closes_most_of_the_error():
    """With the drones' mass accelerated too (9 kg vs 5 kg), velocity FF alone is not enough.

    Measured: about 6.9 cm with velocity FF only, 1.6 cm with acceleration FF added.
    """
    vel_only = _pos_errors(_fly(tracking_unweighted_config(acc_ff_gain=0.0), 30.0,
                                extra_mass=4.0), 15.0)
    both = _pos_errors(_fly(tracking_unweighted_config(), 30.0, extra_mass=4.0), 15.0)
    assert vel_only.max() > 0.04
    assert both.max() < 0.5 * vel_only.max()


def test_erratum7_literal_table1_beta2_diverges_with_force_lag():
    """Table I as printed (AMFC-1 beta2 = 1e-3) blows A_hat and P up; the swap does not.

    With ideal instantaneous links it stays bounded, with a 0.1 s force lag (the drones
    and links are not instantaneous) it diverges in under 2 s (measured 1.8 s).
    """
    literal = amfc.AmfcConfig.uniform(3, q=1.0, r=1.0, gamma1=1e3, gamma2=1e3, beta1=1.0,
                                      beta2=1e-3)
    log = _fly(paper_config(amfc1=literal), 4.0, extra_mass=4.0, lag=0.1)
    assert log[-1][0] < 2.5
    log_ok = _fly(paper_config(), 10.0, extra_mass=4.0, lag=0.1)
    assert log_ok[-1][0] == pytest.approx(10.0 - 0.005)
    assert np.max(np.abs(log_ok[-1][3].amfc1.a_hat)) < 1.0
    assert np.max(log_ok[-1][3].amfc1.p) < 2.0


def test_levant_dxd_source_flies_like_analytic():
    levant = _pos_errors(_fly(tracking_unweighted_config(dxd_source='levant'), 20.0,
                              extra_mass=4.0), 12.0)
    analytic = _pos_errors(_fly(tracking_unweighted_config(), 20.0, extra_mass=4.0), 12.0)
    assert levant.max() < 0.03
    assert abs(levant.max() - analytic.max()) < 0.01


def test_link_rate_feedforward_is_derivative_of_q_des():
    cfg = tracking_config(link_rate_ff=True, link_rate_tau=0.005)
    log = _fly(cfg, 12.0, extra_mass=4.0)
    dt = 0.005
    for k in (1500, 2000):
        q_prev = np.array([lk.q_des_world for lk in log[k - 1][2].links])
        q_next = np.array([lk.q_des_world for lk in log[k + 1][2].links])
        dq = np.array([lk.dq_des_world for lk in log[k][2].links])
        q_now = np.array([lk.q_des_world for lk in log[k][2].links])
        np.testing.assert_allclose(np.einsum('ij,ij->i', dq, q_now), 0.0, atol=1e-12)
        central = (q_next - q_prev) / (2 * dt)
        assert np.max(np.abs(dq - central)) < 0.2 * np.max(np.abs(central)) + 1e-4
        assert np.max(np.abs(central)) > 1e-3


def test_erratum13_unknown_weight_sags_then_recovers():
    """An unmodelled weight (the drones', 4 x 1 kg) makes the payload sag until it adapts.

    Measured: 0.27 m peak sag at 0.9 s, back to within 1 um by 20 s.
    """
    cfg = paper_config(reference=reference.ReferenceConfig.hover((0.0, 0.0, -1.0)))
    log = _fly(cfg, 20.0, dist=(0.0, 0.0, 4.0 * 9.81))
    sag = np.array([p[2] + 1.0 for _, p, _, _ in log])
    assert sag.max() > 0.1
    assert abs(sag[-1]) < 1e-3


def test_amfc2_yaw_projection_parameter_reaches_the_core():
    """gains.<cfg>.amfc2.a_hat_max: 0 = no bound; tracking bounds only the yaw A_hat."""
    import pathlib
    from payload_common import params
    from payload_controller import config as ctrl_config
    yaml = (pathlib.Path(__file__).resolve().parents[2] / 'payload_bringup' / 'config'
            / 'payload_transport.yaml')
    trk, _ = ctrl_config.build(params.load_files([yaml], {'controller': 'tracking'}))
    pap, _ = ctrl_config.build(params.load_files([yaml], {'controller': 'paper'}))
    assert pap.amfc2.a_hat_max is None and pap.amfc1.a_hat_max is None
    assert trk.amfc1.a_hat_max is None
    np.testing.assert_array_equal(trk.amfc2.a_hat_max, [math.inf, math.inf, 0.5])
    assert (trk.k_a, trk.k_a_yaw, pap.k_a_yaw) == (1.0, 1.0, None)


def test_k_a_yaw_scales_only_the_yaw_set_point_and_its_derivative():
    """k_a_yaw: omega^d_z = k_a_yaw wrap(psi_d - psi) and its chain-rule dx_d; None = k_a."""
    base = paper_config(reference=reference.ReferenceConfig.hover((0.0, 0.0, -1.0)))
    yaw3 = paper_config(reference=base.reference, k_a_yaw=3.0)
    same = paper_config(reference=base.reference, k_a_yaw=1.0)
    quat = so3.rot_to_quat(so3.euler_zyx_to_rot(np.array([0.02, -0.01, 0.05])))
    meas = pc.PayloadMeasurement(pos_world=[0.0, 0.0, -1.0], vel_world=np.zeros(3),
                                 quat_world_payload=quat, omega_body=[0.01, 0.02, -0.03])
    _, o1 = pc.step(base, pc.initial_state(base), meas, 0.0, 0.005)
    _, o3 = pc.step(yaw3, pc.initial_state(yaw3), meas, 0.0, 0.005)
    _, o1b = pc.step(same, pc.initial_state(same), meas, 0.0, 0.005)
    np.testing.assert_array_equal(o1.omega_des_body[:2], o3.omega_des_body[:2])
    assert o3.omega_des_body[2] == pytest.approx(3.0 * o1.omega_des_body[2], rel=1e-12)
    np.testing.assert_array_equal(o1.accel_des[3:5], o3.accel_des[3:5])
    assert o3.accel_des[5] != o1.accel_des[5]
    np.testing.assert_array_equal(o1.accel_des, o1b.accel_des)
    with pytest.raises(ValueError, match='k_a_yaw'):
        paper_config(k_a_yaw=-1.0)
