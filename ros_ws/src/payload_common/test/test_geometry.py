"""payload_common.geometry: Assumption-1, eqs. (16), (25)-(27), checked by their definitions."""
import numpy as np
from payload_common import geometry as geo
from payload_common import so3
import pytest

RNG = np.random.default_rng(0)
L_LEN = 2.0
RHO = geo.joint_offsets(1.0, 0.7)


def _rot(rng):
    return so3.exp_so3(rng.normal(size=3))


def test_joint_offsets_follow_assumption_1():
    np.testing.assert_array_equal(geo.joint_offsets(1.5, 0.5),
                                  [[1.5, 0, 0], [-1.5, 0, 0], [0, 0.5, 0], [0, -0.5, 0]])
    for i in range(1, 5):
        np.testing.assert_array_equal(geo.joint_offset(1.5, 0.5, i),
                                      geo.joint_offsets(1.5, 0.5)[i - 1])


@pytest.mark.parametrize('index', [0, 5, True, 1.5, '1'])
def test_joint_offset_rejects_a_bad_index(index):
    with pytest.raises(ValueError, match='drone_index'):
        geo.joint_offset(1.0, 1.0, index)


@pytest.mark.parametrize('r_x, r_y', [(3.0, 3.0), (1.2, 2.9), (4.5, 1.0)])
def test_formation_directions_realise_the_separations(r_x, r_y):
    r_o = _rot(RNG)
    q = geo.formation_link_directions(RHO, L_LEN, r_x, r_y, r_o)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    assert np.all((q @ r_o)[:, 2] > 0.0)                 # drones above the payload (NED)
    got = geo.formation_distances(RHO, L_LEN, r_o, q)
    np.testing.assert_allclose(got, (r_x, r_y), atol=1e-13)
    # the same separations from the drone positions of eq. (25)
    p = geo.drone_positions(np.zeros(3), r_o, RHO, L_LEN, q) @ r_o
    np.testing.assert_allclose((p[0, 0] - p[1, 0], p[2, 1] - p[3, 1]), (r_x, r_y), atol=1e-13)
    h1, h2 = geo.formation_h(RHO, L_LEN, r_x, r_y)
    assert h1 == (r_x - 2.0 * 1.0) / (2.0 * L_LEN) and h2 == (r_y - 2.0 * 0.7) / (2.0 * L_LEN)


def test_unreachable_formation_raises():
    with pytest.raises(ValueError, match='unreachable'):
        geo.formation_link_directions(RHO, L_LEN, 2.0 + 2.0 * L_LEN + 0.1, 3.0)


def _trajectory(t):
    """Smooth payload pose and one link direction at time t (for finite differences)."""
    pos = np.array([np.sin(t), 0.5 * t * t, np.cos(2.0 * t)])
    phi = np.array([0.3 * np.sin(t), 0.2 * t, -0.1 * t * t])
    q = np.array([np.sin(0.4 + 0.3 * t), 0.2 * np.cos(t), 1.0])
    return pos, so3.exp_so3(phi), q / np.linalg.norm(q)


def _derivs(f, t, h=1e-4):
    return (f(t + h) - f(t - h)) / (2 * h), (f(t + h) - 2 * f(t) + f(t - h)) / (h * h)


def _omega(s):
    """Payload body rate [rad/s] of the trajectory: ``dR = R w^x``."""
    return so3.vee(_trajectory(s)[1].T @ _derivs(lambda u: _trajectory(u)[1], s, 1e-5)[0])


def _dq(s):
    return _derivs(lambda u: _trajectory(u)[2], s, 1e-5)[0]


def test_velocities_and_accelerations_are_the_derivatives_of_eq25():
    t = 0.7
    rho = RHO[2]
    pos, r_o, q = _trajectory(t)
    vel, acc = _derivs(lambda s: _trajectory(s)[0], t)
    dq, ddq = _derivs(lambda s: _trajectory(s)[2], t)
    omega = _omega(t)
    domega = _derivs(_omega, t)[0]
    w = geo.link_angular_velocity(q, dq)
    np.testing.assert_allclose(geo.link_rate(w, q), dq, atol=1e-7)
    dw = _derivs(lambda s: geo.link_angular_velocity(_trajectory(s)[2], _dq(s)), t)[0]
    np.testing.assert_allclose(geo.link_acceleration(q, w, dw), ddq, atol=1e-5)
    v_num, a_num = _derivs(
        lambda s: geo.drone_positions(_trajectory(s)[0], _trajectory(s)[1], rho, L_LEN,
                                      _trajectory(s)[2]), t)
    v = geo.drone_velocities(vel, r_o, omega, rho, L_LEN, dq)
    np.testing.assert_allclose(v, v_num, atol=1e-7)
    a = geo.drone_accelerations(acc, r_o, omega, domega, rho[None], L_LEN, ddq[None])[0]
    np.testing.assert_allclose(a, a_num, atol=1e-4)
    np.testing.assert_allclose(geo.link_rates(vel, r_o, omega, rho, L_LEN, v), dq, atol=1e-13)


def test_inverses_and_time_series_agree_with_single_poses():
    n = 7
    pos = RNG.normal(size=(n, 3))
    vel = RNG.normal(size=(n, 3))
    rot = np.stack([_rot(RNG) for _ in range(n)])
    omega = RNG.normal(size=(n, 3))
    q = RNG.normal(size=(n, 4, 3))
    q /= np.linalg.norm(q, axis=2, keepdims=True)
    w = RNG.normal(size=(n, 4, 3))
    w -= np.sum(w * q, axis=2, keepdims=True) * q
    dq = geo.link_rate(w, q)
    np.testing.assert_allclose(geo.link_angular_velocity(q, dq), w, atol=1e-14)
    for i in range(4):
        p_i = geo.drone_positions(pos, rot, RHO[i], L_LEN, q[:, i])
        v_i = geo.drone_velocities(vel, rot, omega, RHO[i], L_LEN, dq[:, i])
        for k in range(n):
            np.testing.assert_allclose(
                p_i[k], geo.drone_positions(pos[k], rot[k], RHO, L_LEN, q[k])[i], atol=1e-14)
            np.testing.assert_allclose(
                v_i[k], geo.drone_velocities(vel[k], rot[k], omega[k], RHO, L_LEN, dq[k])[i],
                atol=1e-14)
            y_ob = geo.link_direction_from_relative(p_i[k] - pos[k], rot[k], RHO[i], L_LEN)
            np.testing.assert_allclose(y_ob, q[k, i], atol=1e-14)
        np.testing.assert_allclose(geo.link_directions(pos, rot, RHO[i], L_LEN, p_i), q[:, i],
                                   atol=1e-14)
        np.testing.assert_allclose(geo.link_rates(vel, rot, omega, RHO[i], L_LEN, v_i),
                                   dq[:, i], atol=1e-14)


def test_rigid_turn_acceleration_is_the_second_derivative_of_a_rigidly_turning_drone():
    """``a = dw x r + w x (w x r)``, ``r = R_o rho - l q`` (world): the central second
    difference of ``p(t) = R(t) (rho - l q_body)`` with ``R(t) = R_o exp(w_o t + dw_o t^2/2)``
    (``dR/dt = R w_o^``, ``d2R/dt2 = R (dw_o^ + w_o^ w_o^)`` at t = 0), body rates in
    ``payload_frd``; the link keeps its direction in the payload frame."""
    rng = np.random.default_rng(12)
    for _ in range(20):
        r_o = so3.exp_so3(rng.uniform(-0.6, 0.6, size=3))
        w_b, dw_b = rng.normal(size=3), rng.normal(size=3)
        rho = rng.uniform(-1.0, 1.0, size=3)
        q = rng.normal(size=3)
        q /= np.linalg.norm(q)
        ll = 2.0
        c_body = rho - ll * (r_o.T @ q)

        def pos(t):
            return r_o @ so3.exp_so3(w_b * t + 0.5 * dw_b * t * t) @ c_body

        h = 1e-4
        acc_fd = (pos(h) - 2.0 * pos(0.0) + pos(-h)) / (h * h)
        acc = geo.rigid_turn_acceleration(r_o, w_b, dw_b, rho, ll, q)
        np.testing.assert_allclose(acc, acc_fd, atol=1e-5)
        # the terms one by one, in world_ned
        w, dw = r_o @ w_b, r_o @ dw_b
        r = r_o @ rho - ll * q
        np.testing.assert_allclose(acc, np.cross(dw, r) + np.cross(w, np.cross(w, r)),
                                   atol=1e-12)


def test_cross_single_equals_numpy():
    rng = np.random.default_rng(3)
    for _ in range(10):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(so3.cross_single(a.tolist(), b.tolist()), so3.cross(a, b),
                                   atol=1e-15)


def test_the_stacked_poses_are_the_single_poses_bit_for_bit():
    """joint_positions_rel_poses and drone_positions_poses: per pose, exactly the single
    pose's numbers (the scene of a whole flight is built with them, the bag compared by
    byte)."""
    rng = np.random.default_rng(5)
    n = 300
    pos = rng.normal(size=(n, 3)) * 10.0
    rot = so3.quat_to_rot_many(rng.normal(size=(n, 4)))
    q = rng.normal(size=(n, 4, 3))
    joints = geo.joint_positions_rel_poses(rot, RHO)
    drones = geo.drone_positions_poses(pos, rot, RHO, L_LEN, q)
    for k in range(n):
        assert np.array_equal(joints[k], geo.joint_positions_rel(rot[k], RHO))
        assert np.array_equal(drones[k], geo.drone_positions(pos[k], rot[k], RHO, L_LEN, q[k]))
    np.testing.assert_array_equal(
        geo.joint_positions_rel_poses(rot[:6].reshape(2, 3, 3, 3), RHO),
        joints[:6].reshape(2, 3, 4, 3))
