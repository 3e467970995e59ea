"""Tests of the drones' own flight-controller fallbacks (payload_sim.flight_controller)."""
import numpy as np
from payload_common import params as schema
from payload_common.so3 import euler_zyx_to_rot, exp_so3, rot_to_euler_zyx
from payload_sim import dynamics as dyn
from payload_sim import flight_controller as fc
from payload_sim import simulator
import pytest

CFG = fc.FlightControllerConfig(command_hold_s=0.05, failsafe_level_s=0.5,
                                level_bandwidth=8.0)
J = np.diag([0.08, 0.08, 0.14])


def test_config_checks():
    with pytest.raises(ValueError, match='must be >= command_hold_s'):
        fc.FlightControllerConfig(command_hold_s=0.5, failsafe_level_s=0.1,
                                  level_bandwidth=8.0)
    with pytest.raises(ValueError, match='level_bandwidth'):
        fc.FlightControllerConfig(command_hold_s=0.05, failsafe_level_s=0.5,
                                  level_bandwidth=0.0)


def test_mode_boundaries():
    assert fc.mode_for_age(CFG, 0.0) == fc.OFFBOARD
    assert fc.mode_for_age(CFG, 0.05) == fc.OFFBOARD
    assert fc.mode_for_age(CFG, 0.0500001) == fc.HOLD
    assert fc.mode_for_age(CFG, 0.5) == fc.HOLD
    assert fc.mode_for_age(CFG, 0.5000001) == fc.LEVEL


def _held(stamps_s, thrust=(10.0, 11.0, 12.0, 13.0)):
    return [fc.HeldCommand(int(round(s * 1e9)), thrust[i], np.array([0.1, -0.2, 0.3]) * (i + 1))
            for i, s in enumerate(stamps_s)]


def test_apply_holds_then_levels_and_keeps_the_thrust():
    inertia = np.array([J] * 4)
    rot = np.array([euler_zyx_to_rot(np.array([0.2, -0.1, 0.7]))] * 4)
    omega = np.tile([0.3, -0.1, 0.2], (4, 1))
    held = _held([1.0, 0.98, 0.7, 0.2])
    thrust, torque, modes, ages = fc.apply(CFG, inertia, rot, omega, held, int(1.0e9))
    assert modes == (fc.OFFBOARD, fc.OFFBOARD, fc.HOLD, fc.LEVEL)
    np.testing.assert_allclose(ages, [0.0, 0.02, 0.3, 0.8], atol=1e-12)
    np.testing.assert_array_equal(thrust, [10.0, 11.0, 12.0, 13.0])
    for i in range(3):
        np.testing.assert_array_equal(torque[i], held[i].torque_body)
    np.testing.assert_allclose(torque[3], fc.level_torque(CFG, J, rot[3], omega[3]))
    assert not np.allclose(torque[3], held[3].torque_body)


def test_level_torque_is_zero_when_level_and_still():
    rot = euler_zyx_to_rot(np.array([0.0, 0.0, 1.2]))
    np.testing.assert_allclose(fc.level_torque(CFG, J, rot, np.zeros(3)), 0.0, atol=1e-15)


def test_level_loop_levels_a_free_rigid_body_and_keeps_its_heading():
    """Rigid-body attitude (Euler's equations) under the levelling torque alone."""
    rot = euler_zyx_to_rot(np.array([0.4, -0.3, 0.9]))
    omega = np.array([0.5, -0.4, 0.0])
    dt = 0.001
    for _ in range(2000):  # 2 s, critically damped at 8 rad/s
        tau = fc.level_torque(CFG, J, rot, omega)
        omega = omega + dt * np.linalg.solve(J, tau - np.cross(omega, J @ omega))
        rot = rot @ exp_so3(dt * omega)
    phi, theta, psi = rot_to_euler_zyx(rot)
    assert abs(phi) < 1e-3 and abs(theta) < 1e-3
    assert np.linalg.norm(omega) < 1e-2
    # the heading is not commanded: it only moves through the roll/pitch coupling
    assert abs(psi - 0.9) < 0.2


def test_counts_ticks_and_events():
    c = fc.Counts()
    seq = [(0, 0, 0, 0), (1, 0, 0, 0), (1, 2, 0, 0), (2, 2, 0, 1), (0, 2, 0, 1)]
    prev = (0, 0, 0, 0)
    for modes in seq:
        c = fc.count(c, prev, modes)
        prev = modes
    assert c.hold_ticks == (2, 0, 0, 2)
    assert c.level_ticks == (1, 3, 0, 0)
    assert c.hold_events == (1, 0, 0, 1)
    assert c.level_events == (1, 1, 0, 0)


def test_simulated_drone_levels_with_its_last_thrust_when_commands_stop():
    """In the simulator: the start hover held, then levelling; the drones end up level
    (their pull on the links is then vertical) and the system stays finite."""
    cfg = simulator.build(schema.defaults(schema.SIM))
    run = simulator.start(cfg)
    hover = dyn.hover_inputs(cfg.system, run.state)
    held = [fc.HeldCommand(0, float(hover.thrust[i]), np.zeros(3)) for i in range(4)]
    tilt0 = np.abs(rot_to_euler_zyx(run.state.R_world_drone)[:, :2]).max()
    assert tilt0 > 0.05  # the hover has tilted drones
    modes_seen = set()
    for _ in range(int(1.5 / cfg.dt)):
        st = run.state
        thrust, torque, modes, _ = fc.apply(CFG, cfg.system.drone_inertia, st.R_world_drone,
                                            st.omega_drone, held, run.t_ns(cfg))
        modes_seen.update(modes)
        np.testing.assert_array_equal(thrust, hover.thrust)
        run = simulator.advance(cfg, run, thrust, torque)
    assert modes_seen == {fc.OFFBOARD, fc.HOLD, fc.LEVEL}
    tilt = np.abs(rot_to_euler_zyx(run.state.R_world_drone)[:, :2]).max()
    assert tilt < 0.1 * tilt0


def test_build_from_parameters():
    cfg = fc.build(schema.defaults(schema.SIM))
    assert (cfg.command_hold_s, cfg.failsafe_level_s, cfg.level_bandwidth) == (0.05, 0.5, 8.0)
    with pytest.raises(ValueError, match='must be >= command_hold_s'):
        fc.build({'sim.command_hold_s': 1.0, 'sim.failsafe_level_s': 0.5})
