"""Tests of payload_sim.dynamics: eq. (1) vs free-body Newton-Euler, energy, statics."""
import dataclasses

import numpy as np
from payload_common import geometry
from payload_common import params as schema
from payload_common import so3
from payload_sim import dynamics as dyn
from payload_sim import simulator
import pytest


def paper_params():
    """The simulated system as it flies: Sec. IV values of the schema (simulator.build)."""
    return simulator.build(schema.defaults(schema.SIM)).system


def random_params(rng: np.random.Generator) -> dyn.SystemParams:
    """Unequal masses, full (non-diagonal) SPD inertias, irregular joint layout."""
    def spd(scale):
        a = rng.normal(size=(3, 3))
        return scale * (a @ a.T + 3.0 * np.eye(3))

    return dyn.SystemParams(
        payload_mass=rng.uniform(2.0, 8.0),
        payload_inertia=spd(0.3),
        joint_offsets_payload=rng.uniform(-1.5, 1.5, size=(4, 3)),
        link_length=rng.uniform(1.0, 3.0),
        drone_mass=rng.uniform(0.5, 2.0, size=4),
        drone_inertia=np.stack([spd(0.03) for _ in range(4)]),
        gravity=9.81)


def random_rotation(rng: np.random.Generator, scale: float = np.pi) -> np.ndarray:
    return so3.exp_so3(rng.uniform(-scale, scale, size=3))


def random_state(rng: np.random.Generator, vel_scale: float = 1.0) -> dyn.SystemState:
    q = rng.normal(size=(4, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    w = vel_scale * rng.normal(size=(4, 3))
    w -= (w * q).sum(axis=1)[:, None] * q
    return dyn.SystemState(
        pos_world=rng.normal(size=3),
        vel_world=vel_scale * rng.normal(size=3),
        R_world_payload=random_rotation(rng),
        omega_payload=vel_scale * rng.normal(size=3),
        q_link_world=q, w_link_world=w,
        R_world_drone=np.stack([random_rotation(rng) for _ in range(4)]),
        omega_drone=vel_scale * rng.normal(size=(4, 3)))


def newton_euler(params: dyn.SystemParams, state: dyn.SystemState, thrust, torque):
    """Independent formulation: free bodies + link tensions as unknown constraint forces.

    Unknowns z = [a_o (3) world, alpha (3) payload body, a_i (4x3) world, f (4)].
    Payload: m_o a_o = m_o G - sum f_i q_i;  J alpha + w x J w = sum rho_i x R^T (-f_i q_i).
    Drone i (point mass): m_i a_i = u_i + m_i G + f_i q_i, u_i = -T_i R_i e3.
    Link i: |p_joint_i - p_i|^2 = l^2 differentiated twice.
    Drone attitude: J_i dW_i = tau_i - W_i x J_i W_i.
    """
    m_o = params.payload_mass
    j_o = params.payload_inertia
    grav = np.array([0.0, 0.0, params.gravity])
    r_o = state.R_world_payload
    om = state.omega_payload
    l_len = params.link_length
    n = 22
    a = np.zeros((n, n))
    b = np.zeros(n)
    # payload translation
    a[0:3, 0:3] = m_o * np.eye(3)
    for i in range(4):
        a[0:3, 18 + i] = state.q_link_world[i]
    b[0:3] = m_o * grav
    # payload rotation (body)
    a[3:6, 3:6] = j_o
    for i in range(4):
        a[3:6, 18 + i] = np.cross(params.joint_offsets_payload[i],
                                  r_o.T @ state.q_link_world[i])
    b[3:6] = -np.cross(om, j_o @ om)
    p_drone = []
    v_drone = []
    for i in range(4):
        rho = params.joint_offsets_payload[i]
        q = state.q_link_world[i]
        m_i = params.drone_mass[i]
        u = -thrust[i] * state.R_world_drone[i][:, 2]
        # drone translation
        rows = slice(6 + 3 * i, 9 + 3 * i)
        a[rows, 6 + 3 * i:9 + 3 * i] = m_i * np.eye(3)
        a[rows, 18 + i] = -q
        b[rows] = u + m_i * grav
        # geometry from eq. (25) and its derivative
        p_joint = state.pos_world + r_o @ rho
        v_joint = state.vel_world + r_o @ np.cross(om, rho)
        p_i = p_joint - l_len * q
        v_i = v_joint - l_len * np.cross(state.w_link_world[i], q)
        p_drone.append(p_i)
        v_drone.append(v_i)
        d = p_joint - p_i
        dv = v_joint - v_i
        # d . (a_joint - a_i) + |dv|^2 = 0, a_joint = a_o + R (alpha x rho) + R (w x (w x rho))
        row = 18 + i
        a[row, 0:3] = d
        # d . R (alpha x rho) = (R^T d) . (alpha x rho) = alpha . (rho x R^T d)
        a[row, 3:6] = np.cross(rho, r_o.T @ d)
        a[row, 6 + 3 * i:9 + 3 * i] = -d
        b[row] = -dv @ dv - d @ (r_o @ np.cross(om, np.cross(om, rho)))
    z = np.linalg.solve(a, b)
    acc_o = z[0:3]
    alpha = z[3:6]
    acc_d = z[6:18].reshape(4, 3)
    tension = z[18:22]
    dw = np.zeros((4, 3))
    for i in range(4):
        rho = params.joint_offsets_payload[i]
        a_joint = acc_o + r_o @ np.cross(alpha, rho) + r_o @ np.cross(om, np.cross(om, rho))
        ddq = (a_joint - acc_d[i]) / l_len
        dw[i] = np.cross(state.q_link_world[i], ddq)
    dom_d = np.zeros((4, 3))
    for i in range(4):
        j_i = params.drone_inertia[i]
        w_i = state.omega_drone[i]
        dom_d[i] = np.linalg.solve(j_i, torque[i] - np.cross(w_i, j_i @ w_i))
    return {'acc_o': acc_o, 'alpha': alpha, 'acc_d': acc_d, 'tension': tension, 'dw': dw,
            'dom_d': dom_d, 'p_d': np.array(p_drone), 'v_d': np.array(v_drone)}


def test_eq1_matches_newton_euler_on_random_states():
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(50):
        params = random_params(rng)
        state = random_state(rng, vel_scale=rng.uniform(0.1, 3.0))
        thrust = rng.uniform(0.0, 40.0, size=4)
        torque = rng.normal(size=(4, 3))
        acc = dyn.accelerations(params, state, thrust, torque)
        ref = newton_euler(params, state, thrust, torque)
        pairs = [(acc.acc_payload_world, ref['acc_o']), (acc.domega_payload, ref['alpha']),
                 (acc.dw_link_world, ref['dw']), (acc.domega_drone, ref['dom_d']),
                 (acc.acc_drone_world, ref['acc_d']), (acc.tension_link, ref['tension']),
                 (acc.pos_drone_world, ref['p_d']), (acc.vel_drone_world, ref['v_d'])]
        for mine, theirs in pairs:
            scale = max(1.0, np.abs(theirs).max())
            err = np.abs(mine - theirs).max() / scale
            worst = max(worst, err)
            assert err < 1e-9
        # link angular acceleration stays normal to the link
        assert np.abs((acc.dw_link_world * state.q_link_world).sum(axis=1)).max() < 1e-9
    assert worst > 0.0  # the comparison is not vacuous


def test_printed_plus_g_sign_is_rejected_by_newton_euler():
    """Errata item 1: the printed '+G' in the link line disagrees with the free bodies."""
    rng = np.random.default_rng(1)
    params = paper_params()
    state = random_state(rng, 0.5)
    thrust = np.full(4, 20.0)
    torque = np.zeros((4, 3))
    acc = dyn.accelerations(params, state, thrust, torque)
    grav = np.array([0.0, 0.0, params.gravity])
    # printed version: dw = (1/l) q x (ddp_o + G - ...) = corrected + (2/l) q x G
    printed = acc.dw_link_world + 2.0 / params.link_length * np.cross(state.q_link_world, grav)
    ref = newton_euler(params, state, thrust, torque)['dw']
    assert np.abs(acc.dw_link_world - ref).max() < 1e-9
    assert np.abs(printed - ref).max() > 1.0


def test_ddq_matches_eq28():
    """eq. (28): ddq_i = (ddp_o - ddp_i)/l + R_o w^x w^x rho_i / l + R_o dw^x rho_i / l."""
    rng = np.random.default_rng(2)
    params = random_params(rng)
    state = random_state(rng)
    acc = dyn.accelerations(params, state, rng.uniform(5, 30, 4), rng.normal(size=(4, 3)))
    r_o = state.R_world_payload
    om = state.omega_payload
    rho = params.joint_offsets_payload
    rhs = ((acc.acc_payload_world - acc.acc_drone_world)
           + np.cross(om, np.cross(om, rho)) @ r_o.T
           + np.cross(acc.domega_payload, rho) @ r_o.T) / params.link_length
    np.testing.assert_allclose(acc.ddq_link_world, rhs, atol=1e-10)
    kin = dyn.drone_kinematics(params, state, acc)
    np.testing.assert_allclose(kin.acc_world, acc.acc_drone_world, atol=1e-10)
    np.testing.assert_allclose(kin.pos_world, dyn.drone_positions(params, state), atol=1e-12)


def internal_kinetic_energy(params, state):
    """Kinetic energy in the centre-of-mass frame [J] (conserved separately in free fall)."""
    kin = dyn.drone_kinematics(params, state)
    m_all = np.concatenate(([params.payload_mass], params.drone_mass))
    v_all = np.vstack((state.vel_world, kin.vel_world))
    v_cm = (m_all[:, None] * v_all).sum(axis=0) / m_all.sum()
    ke = 0.5 * (m_all * ((v_all - v_cm) ** 2).sum(axis=1)).sum()
    ke += 0.5 * state.omega_payload @ params.payload_inertia @ state.omega_payload
    ke += 0.5 * sum(w @ j @ w for w, j in zip(state.omega_drone, params.drone_inertia))
    return ke


def test_energy_conserved_free_fall_10s():
    rng = np.random.default_rng(3)
    params = random_params(rng)
    state = random_state(rng, vel_scale=1.0)
    zero_t = np.zeros(4)
    zero_tau = np.zeros((4, 3))
    e0 = dyn.total_energy(params, state)
    scale = internal_kinetic_energy(params, state)   # energy of the non-trivial motion
    assert scale > 1.0
    dt = 0.005
    worst = 0.0
    for _ in range(2000):
        state, _acc = dyn.step(params, state, zero_t, zero_tau, dt, substeps=4)
        worst = max(worst, abs(dyn.total_energy(params, state) - e0))
    assert worst / scale < 1e-8
    assert worst / max(abs(e0), scale) < 1e-8


def test_work_energy_balance_constant_inputs():
    """dE/dt = sum u_i . v_i + sum tau_i . Omega_i (the only non-conservative inputs)."""
    rng = np.random.default_rng(4)
    params = paper_params()
    q = dyn.formation_link_directions(params, 3.0, 3.0)
    hover = dyn.hover_inputs(params, dyn.initial_state(params, [0.0, 0.0, -1.0], q))
    state = hover.state
    thrust = hover.thrust * rng.uniform(1.0, 1.1, size=4)
    torque = 0.01 * rng.normal(size=(4, 3))

    def power(st):
        u = -thrust[:, None] * st.R_world_drone[:, :, 2]
        v_d = dyn.drone_kinematics(params, st).vel_world
        return (u * v_d).sum() + (torque * st.omega_drone).sum()

    dt = 0.0025
    n_steps = 800   # 2 s, even for Simpson's rule
    e0 = dyn.total_energy(params, state)
    pw = [power(state)]
    for _ in range(n_steps):
        state, _acc = dyn.step(params, state, thrust, torque, dt)
        pw.append(power(state))
    pw = np.array(pw)
    work = dt / 3.0 * (pw[0] + pw[-1] + 4.0 * pw[1:-1:2].sum() + 2.0 * pw[2:-1:2].sum())
    delta_e = dyn.total_energy(params, state) - e0
    assert abs(work) > 10.0  # the inputs do real work
    assert abs(delta_e - work) < 1e-7 * abs(work)


@pytest.mark.parametrize('yaw', [0.0, 0.7])
def test_hover_inputs_hold_static_equilibrium(yaw):
    params = paper_params()
    r_o = so3.euler_zyx_to_rot([0.0, 0.0, yaw])
    q = dyn.formation_link_directions(params, 3.0, 3.0, r_o)
    state0 = dyn.initial_state(params, [1.0, -2.0, -0.5], q, R_world_payload=r_o)
    hover = dyn.hover_inputs(params, state0)
    # total thrust balances total weight along z
    total_weight = (params.payload_mass + params.drone_mass.sum()) * params.gravity
    assert abs(-hover.force_drone_world[:, 2].sum() - total_weight) < 1e-10
    acc = dyn.accelerations(params, hover.state, hover.thrust, hover.torque_body)
    for arr in (acc.acc_payload_world, acc.domega_payload, acc.dw_link_world, acc.domega_drone):
        assert np.abs(arr).max() < 1e-12
    np.testing.assert_allclose(acc.tension_link, hover.tension_link, atol=1e-10)
    # drone body -z is along u_i
    z_b = hover.state.R_world_drone[:, :, 2]
    np.testing.assert_allclose(-hover.thrust[:, None] * z_b, hover.force_drone_world,
                               atol=1e-12)
    state = hover.state
    for _ in range(800):   # 4 s
        state, acc = dyn.step(params, state, hover.thrust, hover.torque_body, 0.005)
    assert np.abs(state.pos_world - state0.pos_world).max() < 1e-9
    assert np.abs(state.q_link_world - q).max() < 1e-9
    assert np.abs(acc.acc_payload_world).max() < 1e-9


def test_hover_inputs_vertical_links_min_norm_equal_share():
    params = paper_params()
    state = dyn.initial_state(params, [0.0, 0.0, 0.0], np.tile([0.0, 0.0, 1.0], (4, 1)))
    hover = dyn.hover_inputs(params, state)
    np.testing.assert_allclose(hover.tension_link, params.payload_mass * params.gravity / 4)
    np.testing.assert_allclose(hover.thrust, (1.0 + 5.0 / 4.0) * params.gravity)


def test_hover_inputs_rejects_infeasible_or_moving():
    params = paper_params()
    q = np.tile([0.3, 0.0, 1.0], (4, 1))   # every link leans the same way: net side force
    with pytest.raises(ValueError, match='static equilibrium'):
        dyn.hover_inputs(params, dyn.initial_state(params, np.zeros(3), q))
    q = dyn.formation_link_directions(params, 3.0, 3.0)
    moving = dyn.initial_state(params, np.zeros(3), q, vel_world=[0.1, 0.0, 0.0])
    with pytest.raises(ValueError, match='at rest'):
        dyn.hover_inputs(params, moving)


def test_invariants_after_long_run():
    rng = np.random.default_rng(5)
    params = paper_params()
    state = random_state(rng, vel_scale=1.5)
    thrust = rng.uniform(5.0, 25.0, size=4)
    torque = 0.05 * rng.normal(size=(4, 3))
    for _ in range(4000):   # 20 s
        state, _acc = dyn.step(params, state, thrust, torque, 0.005)
    assert np.abs(np.linalg.norm(state.q_link_world, axis=1) - 1.0).max() < 1e-12
    assert np.abs((state.q_link_world * state.w_link_world).sum(axis=1)).max() < 1e-12
    rots = np.concatenate((state.R_world_payload[None], state.R_world_drone))
    assert np.abs(np.swapaxes(rots, 1, 2) @ rots - np.eye(3)).max() < 1e-12
    assert np.all(np.linalg.det(rots) > 0.0)


def test_step_returns_accelerations_at_new_state():
    rng = np.random.default_rng(6)
    params = random_params(rng)
    state = random_state(rng)
    thrust = rng.uniform(5.0, 25.0, size=4)
    torque = rng.normal(size=(4, 3))
    new_state, acc = dyn.step(params, state, thrust, torque, 0.005)
    ref = dyn.accelerations(params, new_state, thrust, torque)
    np.testing.assert_array_equal(acc.acc_payload_world, ref.acc_payload_world)
    np.testing.assert_array_equal(acc.dw_link_world, ref.dw_link_world)
    # the input state is untouched and outputs are read-only
    assert not new_state.pos_world.flags.writeable
    assert not acc.acc_drone_world.flags.writeable


def test_rk4_converges_fourth_order():
    rng = np.random.default_rng(7)
    params = paper_params()
    state0 = random_state(rng, vel_scale=1.0)
    thrust = np.full(4, 20.0)
    torque = np.zeros((4, 3))

    def run(substeps):
        st = state0
        for _ in range(40):   # 0.2 s
            st, _ = dyn.step(params, st, thrust, torque, 0.005, substeps=substeps)
        return np.concatenate((st.pos_world, st.q_link_world.ravel()))

    ref = run(32)
    err1 = np.abs(run(1) - ref).max()
    err2 = np.abs(run(2) - ref).max()
    assert 10.0 < err1 / err2 < 22.0   # ~16 for a 4th-order method


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_non_finite_inputs_raise(bad):
    params = paper_params()
    state = dyn.initial_state(params, np.zeros(3), dyn.formation_link_directions(params, 3, 3))
    thrust = np.full(4, 20.0)
    torque = np.zeros((4, 3))
    t_bad = thrust.copy()
    t_bad[2] = bad
    with pytest.raises(ValueError, match='thrust must be finite'):
        dyn.step(params, state, t_bad, torque, 0.005)
    tau_bad = torque.copy()
    tau_bad[1, 0] = bad
    with pytest.raises(ValueError, match='torque_body must be finite'):
        dyn.step(params, state, thrust, tau_bad, 0.005)
    with pytest.raises(ValueError, match='thrust must be finite'):
        dyn.accelerations(params, state, t_bad, torque)
    with pytest.raises(ValueError, match='dt'):
        dyn.step(params, state, thrust, torque, bad)
    with pytest.raises(ValueError, match='pos_world'):
        dyn.initial_state(params, [0.0, bad, 0.0], dyn.formation_link_directions(params, 3, 3))


def test_bad_shapes_and_params_raise():
    params = paper_params()
    state = dyn.initial_state(params, np.zeros(3), dyn.formation_link_directions(params, 3, 3))
    with pytest.raises(ValueError, match='thrust'):
        dyn.step(params, state, np.zeros(3), np.zeros((4, 3)), 0.005)
    with pytest.raises(ValueError, match='substeps'):
        dyn.step(params, state, np.zeros(4), np.zeros((4, 3)), 0.005, substeps=0)
    with pytest.raises(ValueError, match='payload_mass'):
        dataclasses.replace(params, payload_mass=-1.0)
    with pytest.raises(ValueError, match='drone_mass'):
        dataclasses.replace(params, drone_mass=np.zeros(4))
    with pytest.raises(ValueError, match='payload_inertia'):
        dataclasses.replace(params, payload_inertia=np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match='link_length'):
        dataclasses.replace(params, link_length=0.0)
    with pytest.raises(ValueError, match='drone_inertia'):
        dataclasses.replace(params, drone_inertia=np.tile(np.diag([0.1, np.nan, 0.1]),
                                                          (4, 1, 1)))
    with pytest.raises(ValueError, match='joint_offsets_payload'):
        dyn.SystemParams(5.0, np.eye(3), np.zeros((3, 3)), 2.0, np.ones(4),
                         np.tile(np.eye(3), (4, 1, 1)), 9.81)
    with pytest.raises(ValueError, match='q_link_world'):
        dyn.SystemState(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3),
                        np.full((4, 3), 0.3), np.zeros((4, 3)), np.tile(np.eye(3), (4, 1, 1)),
                        np.zeros((4, 3)))
    with pytest.raises(ValueError, match='R_world_drone'):
        dyn.SystemState(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3),
                        np.tile([0.0, 0.0, 1.0], (4, 1)), np.zeros((4, 3)),
                        np.tile(2.0 * np.eye(3), (4, 1, 1)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match='unreachable'):
        dyn.formation_link_directions(params, 7.0, 3.0)


def test_formation_geometry():
    params = paper_params()
    r_o = so3.euler_zyx_to_rot([0.0, 0.0, 0.4])
    q = dyn.formation_link_directions(params, 3.0, 2.5, r_o)
    state = dyn.initial_state(params, [0.5, 0.2, -3.0], q, R_world_payload=r_o)
    p_b = (dyn.drone_positions(params, state) - state.pos_world) @ r_o   # payload frame
    assert abs((p_b[0] - p_b[1])[0] - 3.0) < 1e-12
    assert abs((p_b[2] - p_b[3])[1] - 2.5) < 1e-12
    assert np.all(p_b[:, 2] < 0.0)   # drones above the payload (NED)


@pytest.mark.parametrize('noise', [1e-9, 1e-4])
def test_projection_matches_so3_orthonormalize(noise):
    """Newton-Schulz step (small drift) and SVD fallback (large drift) both give the polar
    factor of so3.orthonormalize; q and w are re-projected."""
    rng = np.random.default_rng(8)
    state = random_state(rng)
    y = state._packed.copy()
    y += noise * rng.normal(size=y.shape)
    rot_before = y[30:75].reshape(5, 3, 3).copy()
    dyn._project(y)
    rot = y[30:75].reshape(5, 3, 3)
    np.testing.assert_allclose(rot, so3.orthonormalize(rot_before), rtol=0.0, atol=1e-14)
    assert np.abs(np.swapaxes(rot, 1, 2) @ rot - np.eye(3)).max() < 1e-14
    q = y[6:18].reshape(4, 3)
    w = y[18:30].reshape(4, 3)
    assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() < 1e-15
    assert np.abs((q * w).sum(axis=1)).max() < 1e-14


def test_step_reusing_kept_geometry_equals_fresh_state():
    """step() keeps the input-independent part of eq. (1) on the state it returns and the
    next step's first RK4 stage reuses it: same result as from an identical new state."""
    params = paper_params()
    q0 = dyn.formation_link_directions(params, 3.0, 3.0)
    hover = dyn.hover_inputs(params, dyn.initial_state(params, [0.0, 0.0, -0.5], q0))
    rng = np.random.default_rng(5)
    state = hover.state
    for _ in range(20):
        thrust = hover.thrust * (1.0 + 0.05 * rng.normal(size=4))
        torque = 0.05 * rng.normal(size=(4, 3))
        fresh = dyn.SystemState(state.pos_world, state.vel_world, state.R_world_payload,
                                state.omega_payload, state.q_link_world, state.w_link_world,
                                state.R_world_drone, state.omega_drone)
        new_state, acc = dyn.step(params, state, thrust, torque, 0.005)
        ref_state, ref_acc = dyn.step(params, fresh, thrust, torque, 0.005)
        np.testing.assert_array_equal(new_state._packed, ref_state._packed)
        np.testing.assert_array_equal(acc.acc_drone_world, ref_acc.acc_drone_world)
        np.testing.assert_array_equal(acc.tension_link, ref_acc.tension_link)
        # and accelerations() at the new state under the same inputs agree with step's
        again = dyn.accelerations(params, new_state, thrust, torque)
        np.testing.assert_allclose(again.acc_payload_world, acc.acc_payload_world,
                                   rtol=0.0, atol=1e-12)
        state = new_state


def test_cholesky_solve_matches_lu():
    params = paper_params()
    rng = np.random.default_rng(6)
    q = dyn.formation_link_directions(params, 3.0, 3.0) + 0.1 * rng.normal(size=(4, 3))
    state = dyn.initial_state(params, [0.0, 0.0, 0.0], q, w_link_world=rng.normal(size=(4, 3)),
                              omega_payload=rng.normal(size=3))
    geo = dyn._geometry(params, state._packed)
    for _ in range(10):
        rhs = rng.normal(size=6) * 50.0
        np.testing.assert_allclose(dyn._solve_spd(geo, rhs), np.linalg.solve(geo[13], rhs),
                                   rtol=1e-12, atol=1e-12)
    assert geo[14] is not None     # factor kept after the first solve


@pytest.mark.parametrize('seed', range(5))
def test_fused_kinematics_equal_payload_common_geometry(seed):
    """The fused eq. (25)/(27) path inside the integrator equals payload_common.geometry."""
    rng = np.random.default_rng(100 + seed)
    params = random_params(rng)
    state = random_state(rng)
    acc = dyn.accelerations(params, state, rng.uniform(5, 30, 4), rng.normal(size=(4, 3)))
    rho, l_len, r_o = params.joint_offsets_payload, params.link_length, state.R_world_payload
    q, w = state.q_link_world, state.w_link_world
    np.testing.assert_allclose(acc.dq_link_world, geometry.link_rate(w, q), rtol=0, atol=1e-14)
    np.testing.assert_allclose(acc.ddq_link_world,
                               geometry.link_acceleration(q, w, acc.dw_link_world),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        acc.pos_drone_world, geometry.drone_positions(state.pos_world, r_o, rho, l_len, q),
        rtol=0, atol=1e-14)
    np.testing.assert_allclose(
        acc.vel_drone_world,
        geometry.drone_velocities(state.vel_world, r_o, state.omega_payload, rho, l_len,
                                  geometry.link_rate(w, q)), rtol=0, atol=1e-13)
    np.testing.assert_allclose(
        acc.acc_drone_world,
        geometry.drone_accelerations(acc.acc_payload_world, r_o, state.omega_payload,
                                     acc.domega_payload, rho, l_len, acc.ddq_link_world),
        rtol=0, atol=1e-11)


def test_the_lapack_of_the_solve_is_scipys_without_importing_scipy_linalg():
    """_lapack loads scipy's LAPACK extension alone (start-up), and it is the one whose
    functions scipy.linalg.lapack gives when imported later."""
    import subprocess
    import sys
    code = ('import sys; from payload_sim import dynamics as d; m = d._lapack(); '
            'assert m.__name__ == "scipy.linalg._flapack", m.__name__; '
            'assert "scipy.linalg" not in sys.modules, "scipy.linalg imported"; '
            'from scipy.linalg import lapack; '
            'assert lapack.dposv is m.dposv and lapack.dpotrs is m.dpotrs; print("ok")')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr
