"""payload_sim.actuators and its use in the simulator: exact motor lag, what is applied,
switched off = ideal actuators."""
import math

import numpy as np
from payload_common import params as schema
from payload_common import rotors
from payload_sim import actuators, compiled, dynamics, simulator
import pytest

# the step function of each sim.backend (simulator.advance integrates with it)
BACKEND_STEP = {'reference': dynamics.step, 'compiled': compiled.step}


def _cfg(tau=0.03, f_max=12.5, enabled=True):
    geo = rotors.RotorGeometry(layout='x', arm_length=0.45, yaw_coefficient=0.016,
                               thrust_max=f_max)
    return actuators.ActuatorConfig(enabled=enabled, geometry=(geo,) * 4, time_constant=tau)


def test_motor_lag_is_exact_first_order_and_applied_is_the_period_mean():
    cfg = _cfg(tau=0.03)
    f0 = np.full((4, 4), 5.0)
    thrust = np.full(4, 30.0)                       # each rotor to 7.5 N
    torque = np.zeros((4, 3))
    dt = 0.005
    nxt, applied = actuators.step(cfg, f0, thrust, torque, dt)
    # fine explicit integration of tau df/dt = f_cmd - f, and the mean over the period
    n = 20000
    h = dt / n
    f, acc = 5.0, 0.0
    for _ in range(n):
        acc += (f + 0.5 * h * (7.5 - f) / 0.03) * h
        f += h * (7.5 - f) / 0.03
    np.testing.assert_allclose(nxt, f, rtol=1e-6)
    np.testing.assert_allclose(applied.thrust, 4 * acc / dt, rtol=1e-6)
    assert not applied.saturated.any()


def test_zero_time_constant_delivers_the_allocation_at_once():
    cfg = _cfg(tau=0.0)
    nxt, applied = actuators.step(cfg, np.full((4, 4), 5.0), np.full(4, 22.0),
                                  np.tile([0.3, -0.2, 0.01], (4, 1)), 0.005)
    np.testing.assert_allclose(applied.thrust, 22.0)
    np.testing.assert_allclose(applied.torque_body, np.tile([0.3, -0.2, 0.01], (4, 1)),
                               atol=1e-12)
    for i in range(4):
        np.testing.assert_allclose(cfg.geometry[i].wrench(nxt[i])[1], [0.3, -0.2, 0.01],
                                   atol=1e-12)


def test_saturated_command_is_cut_and_flagged():
    cfg = _cfg(tau=0.0)
    _, applied = actuators.step(cfg, np.full((4, 4), 5.0), np.full(4, 22.0),
                                np.tile([0.0, 0.0, 35.0], (4, 1)), 0.005)
    assert applied.saturated[:, 3].all() and not applied.saturated[:, :3].any()
    assert np.all(applied.torque_body[:, 2] < 0.36)


def _flat_on():
    flat = schema.defaults(schema.SIM)
    flat['actuators.enabled'] = True
    return flat


def test_hover_that_does_not_fit_the_rotors_is_a_clear_error():
    flat = _flat_on()
    flat['actuators.rotor_thrust_max'] = [3.0] * 4
    with pytest.raises(ValueError, match='rotor_thrust_max'):
        simulator.start(simulator.build(flat))


@pytest.mark.parametrize('backend', sorted(BACKEND_STEP))
def test_simulator_starts_with_hover_rotors_and_integrates_the_applied_wrench(backend):
    flat = _flat_on()
    flat['sim.backend'] = backend
    cfg = simulator.build(flat)
    run = simulator.start(cfg)
    hover = dynamics.hover_inputs(cfg.system, run.state)
    np.testing.assert_allclose(run.rotor_thrust.sum(axis=1), hover.thrust, rtol=1e-12)
    torque = np.tile([2.0, 0.0, 0.0], (4, 1))
    nxt = simulator.advance(cfg, run, hover.thrust, torque)
    # the dynamics saw the lagged torque, not the command
    decay = math.exp(-cfg.dt / 0.03)
    mean_w = 0.03 / cfg.dt * (1.0 - decay)
    np.testing.assert_allclose(nxt.applied.torque_body[:, 0], 2.0 * (1.0 - mean_w), rtol=1e-9)
    _, acc_ref = BACKEND_STEP[backend](cfg.system, run.state, nxt.applied.thrust,
                                       nxt.applied.torque_body, cfg.dt, cfg.substeps)
    np.testing.assert_array_equal(nxt.acc.domega_drone, acc_ref.domega_drone)


@pytest.mark.parametrize('backend', sorted(BACKEND_STEP))
def test_switched_off_is_the_ideal_simulator_bit_for_bit(backend):
    """Bit for bit the backend's own step (the two backends agree to round-off:
    test_compiled.py)."""
    flat = schema.defaults(schema.SIM)
    flat['actuators.enabled'] = False
    flat['sim.backend'] = backend
    cfg = simulator.build(flat)
    run = simulator.start(cfg)
    assert run.rotor_thrust is None
    rng = np.random.default_rng(3)
    thrust = 22.0 + rng.normal(size=4)
    torque = rng.normal(size=(4, 3))
    nxt = simulator.advance(cfg, run, thrust, torque)
    state, acc = BACKEND_STEP[backend](cfg.system, run.state, thrust, torque, cfg.dt,
                                       cfg.substeps)
    np.testing.assert_array_equal(nxt.applied.thrust, thrust)
    np.testing.assert_array_equal(nxt.applied.torque_body, torque)
    assert not nxt.applied.saturated.any()
    np.testing.assert_array_equal(nxt.state.pos_world, state.pos_world)
    np.testing.assert_array_equal(nxt.state.omega_drone, state.omega_drone)


def test_non_finite_command_is_rejected_before_the_mixer():
    cfg = simulator.build(_flat_on())
    run = simulator.start(cfg)
    with pytest.raises(ValueError, match='thrust must be finite'):
        simulator.advance(cfg, run, [float('nan'), 1.0, 1.0, 1.0], np.zeros((4, 3)))
