"""Tests of payload_sim.sensors: ground truth at zero noise, statistics, determinism."""
import dataclasses

import numpy as np
from payload_common import params as schema
from payload_common import so3
from payload_sim import dynamics as dyn
from payload_sim import sensors
from payload_sim import simulator
import pytest


def paper_params():
    """The simulated system as it flies: Sec. IV values of the schema (simulator.build)."""
    return simulator.build(schema.defaults(schema.SIM)).system


def _sensor_cfg(**overrides):
    """The sensors as they fly (schema defaults, simulator.build) with ``overrides``."""
    return dataclasses.replace(simulator.build(schema.defaults(schema.SIM)).sensors,
                               **overrides)


@pytest.fixture(name='truth')
def fixture_truth():
    rng = np.random.default_rng(10)
    params = paper_params()
    q = dyn.formation_link_directions(params, 3.0, 3.0)
    w = 0.3 * rng.normal(size=(4, 3))
    state = dyn.initial_state(
        params, [1.0, 2.0, -0.5], q, R_world_payload=so3.exp_so3([0.05, -0.02, 0.3]),
        vel_world=[0.5, -0.1, 0.0], omega_payload=[0.1, 0.2, -0.1], w_link_world=w,
        R_world_drone=np.stack([so3.exp_so3(rng.normal(size=3) * 0.2) for _ in range(4)]),
        omega_drone=rng.normal(size=(4, 3)))
    thrust = np.full(4, 22.0)
    torque = 0.01 * rng.normal(size=(4, 3))
    state, acc = dyn.step(params, state, thrust, torque, 0.005)
    return params, state, acc


def zero_config():
    return _sensor_cfg(sigma_rel_pos=0.0, sigma_rel_acc=0.0)


def test_zero_noise_equals_ground_truth(truth):
    params, state, acc = truth
    m = sensors.measure(zero_config(), params, state, acc, np.random.default_rng(0))
    p_d = dyn.drone_positions(params, state)
    kin = dyn.drone_kinematics(params, state, acc)
    np.testing.assert_allclose(m.relative.pos_rel_world, p_d - state.pos_world, atol=1e-14)
    np.testing.assert_allclose(m.relative.acc_rel_world,
                               kin.acc_world - acc.acc_payload_world, atol=1e-12)
    np.testing.assert_array_equal(m.payload.pos_world, state.pos_world)
    np.testing.assert_array_equal(m.payload.vel_world, state.vel_world)
    np.testing.assert_array_equal(m.payload.R_world_payload, state.R_world_payload)
    np.testing.assert_allclose(so3.quat_to_rot(m.payload.quat_world_payload),
                               state.R_world_payload, atol=1e-14)
    np.testing.assert_array_equal(m.payload.acc_world, acc.acc_payload_world)
    np.testing.assert_array_equal(m.payload.omega_body, state.omega_payload)
    np.testing.assert_array_equal(m.payload.domega_body, acc.domega_payload)
    np.testing.assert_array_equal(m.drones.R_world_drone, state.R_world_drone)
    np.testing.assert_allclose(so3.quat_to_rot(m.drones.quat_world_drone),
                               state.R_world_drone, atol=1e-14)
    np.testing.assert_array_equal(m.drones.omega_body, state.omega_drone)
    # the KF measurement of eq. (26) is recovered exactly
    y_ob = (-m.relative.pos_rel_world
            + params.joint_offsets_payload @ state.R_world_payload.T) / params.link_length
    np.testing.assert_allclose(y_ob, state.q_link_world, atol=1e-14)


def test_noise_statistics(truth):
    params, state, acc = truth
    cfg = _sensor_cfg(sigma_rel_pos=0.01, sigma_rel_acc=0.02, sigma_payload_pos=0.03,
                      sigma_payload_vel=0.04, sigma_payload_att=0.005,
                      sigma_payload_acc=0.06, sigma_payload_omega=0.07,
                      sigma_payload_domega=0.08, sigma_drone_att=0.009,
                      sigma_drone_omega=0.1)
    rng = np.random.default_rng(42)
    n = 4000
    err = {k: [] for k in ('rp', 'ra', 'pp', 'pv', 'pa', 'pacc', 'pw', 'pdw', 'da', 'dw')}
    kin = dyn.drone_kinematics(params, state, acc)
    for _ in range(n):
        m = sensors.measure(cfg, params, state, acc, rng)
        err['rp'].append(m.relative.pos_rel_world - (kin.pos_world - state.pos_world))
        err['ra'].append(m.relative.acc_rel_world - (kin.acc_world - acc.acc_payload_world))
        err['pp'].append(m.payload.pos_world - state.pos_world)
        err['pv'].append(m.payload.vel_world - state.vel_world)
        d_rot = state.R_world_payload.T @ m.payload.R_world_payload
        err['pa'].append(so3.vee(d_rot - d_rot.T) / 2.0)   # small-angle rotation vector
        err['pacc'].append(m.payload.acc_world - acc.acc_payload_world)
        err['pw'].append(m.payload.omega_body - state.omega_payload)
        err['pdw'].append(m.payload.domega_body - acc.domega_payload)
        d_rot = np.swapaxes(state.R_world_drone, 1, 2) @ m.drones.R_world_drone
        err['da'].append(so3.vee(d_rot - np.swapaxes(d_rot, 1, 2)) / 2.0)
        err['dw'].append(m.drones.omega_body - state.omega_drone)
    expected = {'rp': 0.01, 'ra': 0.02, 'pp': 0.03, 'pv': 0.04, 'pa': 0.005, 'pacc': 0.06,
                'pw': 0.07, 'pdw': 0.08, 'da': 0.009, 'dw': 0.1}
    for key, sigma in expected.items():
        e = np.array(err[key]).reshape(n, -1)
        # per-axis std within 5 % (4000 samples: 1-sigma sampling error of the std ~1.1 %)
        np.testing.assert_allclose(e.std(axis=0), sigma, rtol=0.05, err_msg=key)
        # unbiased: |mean| below 4 standard errors
        assert np.all(np.abs(e.mean(axis=0)) < 4.0 * sigma / np.sqrt(n)), key
    # channels are independent (no shared samples between relative position and acceleration)
    rp = np.array(err['rp']).reshape(n, -1)[:, 0]
    ra = np.array(err['ra']).reshape(n, -1)[:, 0]
    assert abs(np.corrcoef(rp, ra)[0, 1]) < 0.1


def test_default_config_is_paper_sec_iv():
    cfg = _sensor_cfg()
    assert cfg.sigma_rel_pos == 0.01 and cfg.sigma_rel_acc == 0.01
    assert cfg.sigma_payload_pos == 0.0 and cfg.sigma_drone_omega == 0.0


def test_same_seed_identical_and_fixed_draw_count(truth):
    params, state, acc = truth
    cfg = _sensor_cfg(sigma_payload_att=0.01, sigma_drone_att=0.01)

    def run(seed, config):
        rng = np.random.default_rng(seed)
        out = [sensors.measure(config, params, state, acc, rng) for _ in range(5)]
        return out, rng

    a, rng_a = run(7, cfg)
    b, _ = run(7, cfg)
    for ma, mb in zip(a, b):
        for x, y in ((ma.relative.pos_rel_world, mb.relative.pos_rel_world),
                     (ma.relative.acc_rel_world, mb.relative.acc_rel_world),
                     (ma.payload.quat_world_payload, mb.payload.quat_world_payload),
                     (ma.drones.quat_world_drone, mb.drones.quat_world_drone)):
            np.testing.assert_array_equal(x, y)
    c, _ = run(8, cfg)
    assert not np.array_equal(a[0].relative.pos_rel_world, c[0].relative.pos_rel_world)
    # the stream advances by N_NOISE per call whatever the configuration
    _d, rng_d = run(7, zero_config())
    ref = np.random.default_rng(7)
    ref.standard_normal(5 * sensors.N_NOISE)
    assert rng_a.standard_normal() == rng_d.standard_normal() == ref.standard_normal()
    # changing one channel's deviation leaves the others' noise unchanged
    e, _ = run(7, _sensor_cfg(sigma_payload_att=0.01, sigma_drone_att=0.01, sigma_rel_acc=0.5))
    np.testing.assert_array_equal(a[3].relative.pos_rel_world, e[3].relative.pos_rel_world)


@pytest.mark.parametrize('kwargs', [{'sigma_rel_pos': -0.1}, {'sigma_rel_acc': np.nan},
                                    {'sigma_drone_att': np.inf}, {'sigma_payload_vel': 'x'}])
def test_config_validation(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        _sensor_cfg(**kwargs)
