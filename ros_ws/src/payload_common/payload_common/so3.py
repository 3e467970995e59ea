"""Rotation helpers shared by every core (numpy only, no ROS).

Conventions (stated once, used everywhere in this project):

- Frames are the paper's: ``world_ned`` (North-East-Down inertial frame) and body
  FRD frames (``payload_frd``, ``drone_<i>/base_link_frd``).
- ``R_a_b`` maps b-coordinates into a: ``v_a = R_a_b @ v_b``; so ``R_a_c = R_a_b @ R_b_c``.
  The paper's ``R_o`` is ``R_world_payload``.
- Quaternions are ``[x, y, z, w]`` (scalar last), as geometry_msgs/Quaternion.
- Euler angles are Z-Y-X (yaw psi, pitch theta, roll phi), ``R = Rz(psi) Ry(theta) Rx(phi)``,
  returned as ``[phi, theta, psi]`` (the paper's ``Phi``), in rad.
- Functions that take 3-vectors accept ``(..., 3)`` arrays where stated.

Speed: the controllers call these once per rotation per 5 ms step, where NumPy's per-call
overhead on (3,), (4,) and (3, 3) arrays dominates. The general functions therefore hand a
single rotation to a plain-float path (``*_single``: ``tolist()`` + :mod:`math`, several
times cheaper); batched input takes the vectorised code. ``test/test_so3.py`` checks that
both paths agree to 1e-12.
"""
import math

import numpy as np


def skew(a: np.ndarray) -> np.ndarray:
    """Return the cross-product matrix ``a^x`` with ``skew(a) @ b == cross(a, b)``.

    Parameters
    ----------
    a : (..., 3) array

    Returns
    -------
    (..., 3, 3) array
    """
    a = np.asarray(a, dtype=float)
    if a.shape == (3,):
        a0, a1, a2 = a.tolist()
        return np.array((0.0, -a2, a1, a2, 0.0, -a0, -a1, a0, 0.0)).reshape(3, 3)
    out = np.zeros(a.shape[:-1] + (3, 3))
    out[..., 0, 1] = -a[..., 2]
    out[..., 0, 2] = a[..., 1]
    out[..., 1, 0] = a[..., 2]
    out[..., 1, 2] = -a[..., 0]
    out[..., 2, 0] = -a[..., 1]
    out[..., 2, 1] = a[..., 0]
    return out


# Levi-Civita symbol: cross(a, b)_i = eps_ijk a_j b_k (a constant).
LEVI_CIVITA = np.zeros((3, 3, 3))
LEVI_CIVITA[0, 1, 2] = LEVI_CIVITA[1, 2, 0] = LEVI_CIVITA[2, 0, 1] = 1.0
LEVI_CIVITA[0, 2, 1] = LEVI_CIVITA[2, 1, 0] = LEVI_CIVITA[1, 0, 2] = -1.0
LEVI_CIVITA.flags.writeable = False
# ``skew(a) == (a @ SKEW_MAP).reshape(..., 3, 3)`` for ``a`` (..., 3): the batched route of
# the hot paths (one matmul instead of six strided assignments).
SKEW_MAP = -LEVI_CIVITA.reshape(3, 9)
SKEW_MAP.flags.writeable = False


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product ``a x b`` over the last axis, broadcast (cheaper than np.cross).

    Equal to ``np.cross`` (the same two products and one difference per component; only the
    sign of a zero result may differ).
    """
    return np.einsum('ijk,...j,...k->...i', LEVI_CIVITA, a, b)


def cross_single(a, b) -> tuple:
    """``a x b`` of two 3-sequences of floats, as a tuple of floats (the plain-float path of
    :func:`cross` for one vector pair; equal to ``np.cross``)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def vee(m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`skew`: ``(..., 3, 3)`` skew matrix to ``(..., 3)`` vector."""
    m = np.asarray(m, dtype=float)
    return np.stack([m[..., 2, 1], m[..., 0, 2], m[..., 1, 0]], axis=-1)


def attitude_error(r_des: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``e_R = vee(R_d^T R - R^T R_d) / 2`` (Lee, Leok, McClamroch 2010), body frame [-].

    Zero at ``R = R_d``; for ``R = R_d exp(theta^)`` it is ``sin|theta| theta/|theta|``
    (``~ theta`` for small errors). The error of the geometric attitude PD on SO(3).
    """
    m = np.asarray(r_des, dtype=float).T @ np.asarray(r, dtype=float)
    return 0.5 * vee(m - m.T)


def exp_so3(phi: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: rotation matrix of the rotation vector ``phi`` [rad], shape (3,)."""
    phi = np.asarray(phi, dtype=float)
    angle = math.sqrt(float(phi @ phi))
    k = skew(phi)
    if angle < 1e-8:
        return np.eye(3) + k + 0.5 * (k @ k)
    return (np.eye(3) + (math.sin(angle) / angle) * k
            + ((1.0 - math.cos(angle)) / angle ** 2) * (k @ k))


def orthonormalize(r: np.ndarray) -> np.ndarray:
    """Closest rotation matrix to ``r`` (polar decomposition via SVD), shape (..., 3, 3)."""
    u, _, vt = np.linalg.svd(r)
    d = np.sign(np.linalg.det(u @ vt))
    u = u.copy()
    u[..., :, 2] *= d[..., None] if np.ndim(d) else d
    return u @ vt


def _rot_of_unit(shape: tuple, x, y, z, w) -> np.ndarray:
    """The rotation matrices (shape + (3, 3)) of the unit quaternions of components
    ``x, y, z, w`` (arrays of ``shape``), element-wise in the order of
    :func:`quat_to_rot_single`."""
    out = np.empty(shape + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R_a_b`` of the unit quaternion ``q_a_b = [x, y, z, w]``, (..., 4).

    ``q`` is normalised first; a (4,) input takes :func:`quat_to_rot_single`.
    """
    q = np.asarray(q, dtype=float)
    if q.shape == (4,):
        out = quat_to_rot_single(q)
        if out is not None:
            return out
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return _rot_of_unit(q.shape[:-1], x, y, z, w)


def quat_to_rot_single(q: np.ndarray) -> np.ndarray | None:
    """Plain-float :func:`quat_to_rot` of one quaternion ``[x, y, z, w]``, (4,) -> (3, 3).

    Returns None for a zero quaternion (the general function then yields NaN, as before).
    """
    x, y, z, w = q.tolist() if type(q) is np.ndarray else (float(v) for v in q)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0.0:
        return None
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array((
        1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
    )).reshape(3, 3)   # a flat tuple is several times cheaper for np.array than rows


def quat_to_rot_many(q: np.ndarray) -> np.ndarray:
    """:func:`quat_to_rot` of each quaternion of ``q`` (..., 4) -> (..., 3, 3), bit for bit:
    the operations of :func:`quat_to_rot_single` in the same order, element-wise (IEEE
    arithmetic, a correctly rounded square root); a zero quaternion gives NaN, as there.
    For a whole flight's scene at once instead of per step."""
    q = np.asarray(q, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    with np.errstate(invalid='ignore', divide='ignore'):
        norm = np.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return _rot_of_unit(q.shape[:-1], x, y, z, w)


def rot_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[x, y, z, w]`` (w >= 0) of the rotation matrix ``r``, (3, 3)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(r, dtype=float).tolist()
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = ((r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s)
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        q = (0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s)
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        q = ((r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s)
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        q = ((r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s)
    x, y, z, w = q
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        norm = -norm
    return np.array([x / norm, y / norm, z / norm, w / norm])


def rot_to_quat_many(r: np.ndarray) -> np.ndarray:
    """:func:`rot_to_quat` of each matrix of a stack ``r`` (..., 3, 3) -> (..., 4), bit for
    bit: the same branch per matrix and the same operations in the same order (IEEE
    arithmetic and correctly rounded square roots, element-wise); a matrix with a NaN takes
    the last branch, as there. For logs converted after a flight instead of per step."""
    r = np.asarray(r, dtype=float)
    flat = r.reshape(-1, 9)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = flat.T
    tr = r00 + r11 + r22
    b0 = tr > 0.0
    b1 = ~b0 & (r00 > r11) & (r00 > r22)
    b2 = ~b0 & ~b1 & (r11 > r22)
    b3 = ~(b0 | b1 | b2)
    q = np.empty((flat.shape[0], 4))
    with np.errstate(invalid='ignore', divide='ignore'):
        m = b0
        s = np.sqrt(tr[m] + 1.0) * 2.0
        q[m] = np.stack(((r21[m] - r12[m]) / s, (r02[m] - r20[m]) / s,
                         (r10[m] - r01[m]) / s, 0.25 * s), axis=-1)
        m = b1
        s = np.sqrt(1.0 + r00[m] - r11[m] - r22[m]) * 2.0
        q[m] = np.stack((0.25 * s, (r01[m] + r10[m]) / s, (r02[m] + r20[m]) / s,
                         (r21[m] - r12[m]) / s), axis=-1)
        m = b2
        s = np.sqrt(1.0 + r11[m] - r00[m] - r22[m]) * 2.0
        q[m] = np.stack(((r01[m] + r10[m]) / s, 0.25 * s, (r12[m] + r21[m]) / s,
                         (r02[m] - r20[m]) / s), axis=-1)
        m = b3
        s = np.sqrt(1.0 + r22[m] - r00[m] - r11[m]) * 2.0
        q[m] = np.stack(((r02[m] + r20[m]) / s, (r12[m] + r21[m]) / s, 0.25 * s,
                         (r10[m] - r01[m]) / s), axis=-1)
        x, y, z, w = q.T
        norm = np.sqrt(x * x + y * y + z * z + w * w)
        norm = np.where(w < 0.0, -norm, norm)
        q /= norm[:, None]
    return q.reshape(r.shape[:-2] + (4,))


def euler_zyx_to_rot(euler: np.ndarray) -> np.ndarray:
    """``R_world_body`` from ``[phi, theta, psi]`` [rad] (Z-Y-X, ``Rz(psi) Ry(theta) Rx(phi)``)."""
    phi, theta, psi = (euler.tolist() if type(euler) is np.ndarray
                       else (float(v) for v in euler))
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array((
        ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,
        ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,
        -st, sf * ct, cf * ct,
    )).reshape(3, 3)


def rot_to_euler_zyx(r: np.ndarray) -> np.ndarray:
    """``[phi, theta, psi]`` [rad] of ``R_world_body`` (inverse of :func:`euler_zyx_to_rot`).

    Works on (..., 3, 3); theta is clipped to [-pi/2, pi/2]. A (3, 3) input takes
    :func:`rot_to_euler_zyx_single`.
    """
    r = np.asarray(r, dtype=float)
    if r.shape == (3, 3):
        return rot_to_euler_zyx_single(r)
    phi = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    theta = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    psi = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([phi, theta, psi], axis=-1)


def rot_to_euler_zyx_single(r: np.ndarray) -> np.ndarray:
    """Plain-float :func:`rot_to_euler_zyx` of one (3, 3) float array; returns (3,)."""
    return np.array(rot_to_euler_zyx_values(r))


def rot_to_euler_zyx_values(r: np.ndarray) -> list:
    """:func:`rot_to_euler_zyx` of one (3, 3) float array as a list of 3 Python floats."""
    (r00, _, _), (r10, _, _), (r20, r21, r22) = r.tolist()
    # clip as np.clip does (min/max would turn a NaN into 1.0)
    theta = -math.asin(max(-1.0, min(1.0, r20))) if r20 == r20 else math.nan
    return [math.atan2(r21, r22), theta, math.atan2(r10, r00)]


def euler_rates_matrix(euler: np.ndarray) -> np.ndarray:
    """``W`` with ``d[phi, theta, psi]/dt = W @ omega_body`` for Z-Y-X Euler angles."""
    if type(euler) is np.ndarray:
        phi, theta = euler.tolist()[:2]
    else:
        phi, theta = float(euler[0]), float(euler[1])
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    return np.array((
        1.0, sf * tt, cf * tt,
        0.0, cf, -sf,
        0.0, sf / ct, cf / ct,
    )).reshape(3, 3)
