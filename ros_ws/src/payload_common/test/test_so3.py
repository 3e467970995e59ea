"""so3: the single-rotation plain-float paths agree with the vectorised ones (1e-12)."""
import numpy as np
from payload_common import so3
import pytest
from scipy.spatial.transform import Rotation

N = 200


@pytest.fixture
def quats() -> np.ndarray:
    """Random non-unit quaternions [x, y, z, w], both signs of w, (N, 4)."""
    rng = np.random.default_rng(0)
    return rng.normal(size=(N, 4)) * rng.uniform(0.2, 3.0, size=(N, 1))


def test_quat_to_rot_single_matches_batched(quats):
    batched = so3.quat_to_rot(quats)
    for q, r in zip(quats, batched):
        np.testing.assert_allclose(so3.quat_to_rot(q), r, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(so3.quat_to_rot_single(q), r, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(so3.quat_to_rot(q.tolist()), r, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(batched, Rotation.from_quat(quats).as_matrix(), atol=1e-12)


def test_quat_to_rot_zero_gives_nan_not_exception():
    with np.errstate(invalid='ignore', divide='ignore'):
        assert np.all(np.isnan(so3.quat_to_rot(np.zeros(4))))
    assert so3.quat_to_rot_single(np.zeros(4)) is None


def test_rot_to_euler_single_matches_batched(quats):
    rots = so3.quat_to_rot(quats)
    batched = so3.rot_to_euler_zyx(rots[None])[0]       # (1, N, 3, 3): vectorised path
    for r, e in zip(rots, batched):
        np.testing.assert_allclose(so3.rot_to_euler_zyx(r), e, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(so3.rot_to_euler_zyx_single(r), e, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(so3.euler_zyx_to_rot(e), r, rtol=0.0, atol=1e-12)


def test_rot_to_euler_clips_and_propagates_nan():
    r = np.eye(3)
    r[2, 0] = 1.0 + 1e-12                  # round-off just outside [-1, 1]
    np.testing.assert_allclose(so3.rot_to_euler_zyx(r), so3.rot_to_euler_zyx(r[None])[0],
                               rtol=0.0, atol=1e-12)
    r[2, 0] = np.nan
    assert np.isnan(so3.rot_to_euler_zyx(r)[1])
    assert np.isnan(so3.rot_to_euler_zyx(r[None])[0, 1])


def test_rot_to_quat_round_trip_all_branches(quats):
    q_unit = quats / np.linalg.norm(quats, axis=1, keepdims=True)
    q_unit *= np.where(q_unit[:, 3:] < 0.0, -1.0, 1.0)   # w >= 0
    # include rotations by pi about each axis (trace < 0: the other three branches)
    extra = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0],
                      [0.6, 0.8, 0.0, 0.0], [0.0, 0.6, 0.8, 0.0], [0.8, 0.0, 0.6, 0.0]])
    for q in np.concatenate([q_unit, extra]):
        r = so3.quat_to_rot(q)
        out = so3.rot_to_quat(r)
        assert out[3] >= 0.0
        if q[3] == 0.0:                     # q and -q are the same rotation
            out = out * np.sign(out @ q)
        np.testing.assert_allclose(out, q, rtol=0.0, atol=1e-12)


def test_rot_to_quat_many_is_rot_to_quat_bit_for_bit():
    """Every branch (random rotations; near pi about each axis: trace < 0), non-orthogonal
    matrices, a NaN, stacks of any leading shape."""
    rng = np.random.default_rng(3)
    mats = [so3.exp_so3(v) for v in rng.normal(size=(400, 3)) * 1.5]
    for axis in np.eye(3):
        mats += [so3.exp_so3(np.pi * axis + 1e-3 * rng.normal(size=3)) for _ in range(40)]
    mats += list(rng.normal(size=(40, 3, 3)))
    nan = np.eye(3)
    nan[1, 1] = np.nan
    mats.append(nan)
    stack = np.array(mats)
    branches = {(float(r[0, 0] + r[1, 1] + r[2, 2]) > 0.0, int(np.argmax(np.diag(r))))
                for r in stack[:-1]}
    assert {(False, 0), (False, 1), (False, 2), (True, 0)} <= branches
    many = so3.rot_to_quat_many(stack)
    for r, q in zip(stack, many):
        assert np.array_equal(so3.rot_to_quat(r), q, equal_nan=True)
    assert np.isnan(many[-1]).all()
    np.testing.assert_array_equal(so3.rot_to_quat_many(stack[:12].reshape(2, 2, 3, 3, 3)),
                                  many[:12].reshape(2, 2, 3, 4))
    assert so3.rot_to_quat_many(np.zeros((0, 3, 3))).shape == (0, 4)


def test_skew_single_matches_batched():
    a = np.random.default_rng(1).normal(size=(N, 3))
    batched = so3.skew(a)
    b = np.random.default_rng(2).normal(size=3)
    for v, s in zip(a, batched):
        np.testing.assert_array_equal(so3.skew(v), s)
        np.testing.assert_allclose(so3.skew(v) @ b, np.cross(v, b), rtol=0.0, atol=1e-12)


def test_euler_rates_matrix_is_the_kinematics():
    rng = np.random.default_rng(3)
    for _ in range(50):
        euler = rng.uniform([-1.0, -1.2, -3.0], [1.0, 1.2, 3.0])
        omega = rng.normal(size=3)
        h = 1e-6
        r0 = so3.euler_zyx_to_rot(euler)
        r1 = r0 @ so3.exp_so3(h * omega)
        de = (so3.rot_to_euler_zyx(r1) - so3.rot_to_euler_zyx(r0)) / h
        np.testing.assert_allclose(so3.euler_rates_matrix(euler) @ omega, de, atol=1e-4)
        np.testing.assert_array_equal(so3.euler_rates_matrix(euler),
                                      so3.euler_rates_matrix(list(euler)))


def test_cross_and_skew_map_equal_numpy():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    np.testing.assert_array_equal(so3.cross(a, b), np.cross(a, b))
    np.testing.assert_array_equal(so3.cross(a, b[0]), np.cross(a, b[0]))
    np.testing.assert_allclose((a @ so3.SKEW_MAP).reshape(6, 3, 3), so3.skew(a), atol=0)


def test_quat_to_rot_many_is_quat_to_rot_bit_for_bit(quats):
    """Non-unit quaternions, unit ones, a zero one (NaN, as quat_to_rot), any leading shape."""
    stack = np.concatenate([quats, quats / np.linalg.norm(quats, axis=1, keepdims=True),
                            np.zeros((1, 4))])
    many = so3.quat_to_rot_many(stack)
    with np.errstate(invalid='ignore', divide='ignore'):
        for q, r in zip(stack, many):
            assert np.array_equal(so3.quat_to_rot(q), r, equal_nan=True)
    assert np.isnan(many[-1]).all()
    np.testing.assert_array_equal(so3.quat_to_rot_many(stack[:12].reshape(3, 4, 4)),
                                  many[:12].reshape(3, 4, 3, 3))
    assert so3.quat_to_rot_many(np.zeros((0, 4))).shape == (0, 3, 3)
