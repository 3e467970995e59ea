"""Tests of the agent's radio-age fallbacks (drone_agent.radio_fallback), no ROS."""
import math

from drone_agent import agent_control as ac
from drone_agent import config as agent_config
from drone_agent import radio_fallback as rf
import numpy as np
from payload_common import params as schema
from payload_common.so3 import exp_so3
import pytest

DT = 0.005
CFG = rf.FallbackConfig(period_s=DT, max_input_age_s=0.1)
L = 2.0
RHO = np.array([1.0, 0.0, 0.0])
E3 = np.array([0.0, 0.0, 1.0])


def _sample(stamp_ns=0, **kw):
    base = dict(stamp_ns=stamp_ns, R_world_payload=exp_so3(np.array([0.05, -0.02, 0.3])),
                omega_payload_frd=np.array([0.1, -0.2, 0.3]),
                domega_payload_frd=np.array([0.0, 0.0, 0.0]),
                q_des_world=np.array([-0.25, 0.0, math.sqrt(1 - 0.25 ** 2)]),
                dq_des_world=np.array([0.3, 0.4, 0.075 / math.sqrt(1 - 0.25 ** 2)]),
                force_des=14.0, acc_payload_world=np.array([0.2, -0.1, 0.05]))
    base.update(kw)
    return rf.RadioSample(**base)


def _ns(s):
    return int(round(s * 1e9))


def test_config_checks():
    with pytest.raises(ValueError, match='at least one control period'):
        rf.FallbackConfig(period_s=0.005, max_input_age_s=0.001)
    with pytest.raises(ValueError, match='max_input_age_s'):
        rf.FallbackConfig(period_s=0.005, max_input_age_s=float('nan'))
    with pytest.raises(ValueError, match='period_s'):
        rf.FallbackConfig(period_s=0.0, max_input_age_s=0.1)


def test_classify_boundaries():
    assert rf.classify(CFG, None) == rf.NONE
    assert rf.classify(CFG, -DT) == rf.FRESH
    assert rf.classify(CFG, 0.0) == rf.FRESH
    assert rf.classify(CFG, DT) == rf.FRESH
    assert rf.classify(CFG, DT + 1e-9) == rf.EXTRAPOLATED
    assert rf.classify(CFG, 0.1) == rf.EXTRAPOLATED
    assert rf.classify(CFG, 0.1 + 1e-9) == rf.HOLD


def test_fresh_sample_is_used_as_it_is():
    s = _sample(stamp_ns=_ns(1.0))
    for age in (0.0, DT):
        case, age_s, f = rf.radio_fields(CFG, s, _ns(1.0 + age))
        assert case == rf.FRESH and age_s == pytest.approx(age, abs=1e-12)
        assert f['R_world_payload'] is s.R_world_payload
        assert f['q_des_world'] is s.q_des_world
        assert f['dq_des_world'] is s.dq_des_world
        assert f['omega_payload_frd'] is s.omega_payload_frd
        assert f['force_des'] == s.force_des
        assert f['acc_payload_world'] is s.acc_payload_world


def test_no_sample_is_none():
    assert rf.radio_fields(CFG, None, 123) == (rf.NONE, None, None)


def test_extrapolated_set_point_follows_its_great_circle_exactly():
    """A set-point turning at a constant rate about a fixed axis is carried forward exactly."""
    axis = np.array([0.3, -0.8, 0.2])
    axis /= np.linalg.norm(axis)
    rate = 0.7  # [rad/s]
    q0 = np.array([-0.25, 0.1, 0.96])
    q0 -= (q0 @ axis) * axis  # on a great circle about axis
    q0 /= np.linalg.norm(q0)

    def q_at(t):
        return exp_so3(rate * t * axis) @ q0

    def dq_at(t):
        return np.cross(rate * axis, q_at(t))

    s = _sample(q_des_world=q_at(0.0), dq_des_world=dq_at(0.0))
    for age in (0.006, 0.03, 0.1):
        case, _, f = rf.radio_fields(CFG, s, _ns(age))
        assert case == rf.EXTRAPOLATED
        np.testing.assert_allclose(f['q_des_world'], q_at(age), atol=1e-12)
        np.testing.assert_allclose(f['dq_des_world'], dq_at(age), atol=1e-12)
        assert f['force_des'] == s.force_des
        assert f['acc_payload_world'] is s.acc_payload_world  # held: no jerk transmitted
        # the stale set-point is worse than the extrapolated one
        assert np.linalg.norm(s.q_des_world - q_at(age)) > 100 * np.linalg.norm(
            f['q_des_world'] - q_at(age))


def test_extrapolated_payload_attitude_is_exact_about_a_fixed_axis():
    """R_o(a) = R_o exp((a w + a^2 dw / 2)^) with dw parallel to w (constant axis)."""
    axis = np.array([0.2, 0.1, 0.97])
    axis /= np.linalg.norm(axis)
    w0, dw0 = 0.4, -1.5
    r0 = exp_so3(np.array([0.02, 0.01, -0.4]))
    s = _sample(R_world_payload=r0, omega_payload_frd=w0 * axis,
                domega_payload_frd=dw0 * axis)
    age = 0.08
    _, _, f = rf.radio_fields(CFG, s, _ns(age))
    angle = w0 * age + 0.5 * dw0 * age ** 2
    np.testing.assert_allclose(f['R_world_payload'], r0 @ exp_so3(angle * axis), atol=1e-12)
    np.testing.assert_allclose(f['omega_payload_frd'], (w0 + dw0 * age) * axis, atol=1e-12)
    np.testing.assert_allclose(f['domega_payload_frd'], dw0 * axis, atol=0)


def test_hold_freezes_the_extrapolation_at_the_limit_with_zero_rates():
    s = _sample()
    at_limit = rf.extrapolate(s, CFG.max_input_age_s)
    for age in (0.1 + 1e-6, 0.5, 30.0):
        case, age_s, f = rf.radio_fields(CFG, s, _ns(age))
        assert case == rf.HOLD and age_s == pytest.approx(age)
        np.testing.assert_allclose(f['R_world_payload'], at_limit['R_world_payload'],
                                   atol=1e-15)
        np.testing.assert_allclose(f['q_des_world'], at_limit['q_des_world'], atol=1e-15)
        assert not f['dq_des_world'].any()
        assert not f['omega_payload_frd'].any() and not f['domega_payload_frd'].any()
        assert not f['acc_payload_world'].any()  # the payload taken as at rest
        assert f['force_des'] == s.force_des
    # continuous in the held quantities at the limit
    _, _, just_before = rf.radio_fields(CFG, s, _ns(0.1))
    np.testing.assert_allclose(just_before['q_des_world'], at_limit['q_des_world'],
                               atol=1e-12)


def test_extrapolated_set_point_stays_unit_and_tangent():
    rng = np.random.default_rng(4)
    for _ in range(50):
        q = rng.normal(size=3)
        s = _sample(q_des_world=q, dq_des_world=rng.normal(size=3))
        f = rf.extrapolate(s, rng.uniform(0.0, 0.5))
        assert np.linalg.norm(f['q_des_world']) == pytest.approx(1.0, abs=1e-12)
        assert abs(f['q_des_world'] @ f['dq_des_world']) < 1e-12


def _agent_cfg():
    return agent_config.build({**schema.defaults(), 'controller': 'paper'}, 1)[0]


def test_fresh_inputs_give_the_same_step_as_direct_inputs():
    """Lockstep: a fresh radio sample changes nothing in the agent's computation."""
    cfg = _agent_cfg()
    s = _sample(R_world_payload=np.eye(3), omega_payload_frd=np.zeros(3))
    onboard = dict(rel_pos_world=RHO - L * E3, rel_acc_world=np.zeros(3),
                   R_world_drone=np.eye(3), omega_drone_frd=np.zeros(3))
    _, _, f = rf.radio_fields(CFG, s, s.stamp_ns)
    _, out_a = ac.step(cfg, ac.initial_state(cfg), ac.AgentInputs(**onboard, **f), DT)
    direct = ac.AgentInputs(**onboard, R_world_payload=s.R_world_payload,
                            omega_payload_frd=s.omega_payload_frd,
                            domega_payload_frd=s.domega_payload_frd,
                            q_des_world=s.q_des_world, dq_des_world=s.dq_des_world,
                            force_des=s.force_des, acc_payload_world=s.acc_payload_world)
    _, out_b = ac.step(cfg, ac.initial_state(cfg), direct, DT)
    assert out_a.thrust == out_b.thrust
    np.testing.assert_array_equal(out_a.torque_body, out_b.torque_body)


def test_filter_runs_without_radio_and_leaves_the_controllers_at_their_initial_values():
    cfg = _agent_cfg()
    st0 = ac.initial_state(cfg)
    q_true = np.array([-0.25, 0.0, math.sqrt(1 - 0.25 ** 2)])
    rel = RHO - L * q_true  # p_i - p_o with a level payload
    st = st0
    for _ in range(20):
        st = rf.filter_only_step(cfg, st, rel, np.zeros(3), DT)
    assert st.kf.initialized and not st0.kf.initialized
    np.testing.assert_allclose(st.kf.q / np.linalg.norm(st.kf.q), q_true, atol=1e-9)
    assert st.amfc3 is st0.amfc3 and st.amfc4_angle is st0.amfc4_angle
    assert st.amfc4_rate is st0.amfc4_rate and st.ff4_angle is st0.ff4_angle


def test_build_from_parameters():
    from payload_common import params as schema
    cfg = rf.build(schema.defaults(schema.AGENT))
    assert cfg.period_s == pytest.approx(0.005) and cfg.max_input_age_s == 1.0
    with pytest.raises(ValueError, match='at least one control period'):
        rf.build({'agent.max_input_age_s': 0.001})
