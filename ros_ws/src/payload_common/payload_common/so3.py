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
    out = np.zeros(a.shape[:-1] + (3, 3))
    out[..., 0, 1] = -a[..., 2]
    out[..., 0, 2] = a[..., 1]
    out[..., 1, 0] = a[..., 2]
    out[..., 1, 2] = -a[..., 0]
    out[..., 2, 0] = -a[..., 1]
    out[..., 2, 1] = a[..., 0]
    return out


def vee(m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`skew`: ``(..., 3, 3)`` skew matrix to ``(..., 3)`` vector."""
    m = np.asarray(m, dtype=float)
    return np.stack([m[..., 2, 1], m[..., 0, 2], m[..., 1, 0]], axis=-1)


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


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R_a_b`` of the unit quaternion ``q_a_b = [x, y, z, w]``, (..., 4)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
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


def rot_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[x, y, z, w]`` (w >= 0) of the rotation matrix ``r``, (3, 3)."""
    r = np.asarray(r, dtype=float)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2.0
        q = [0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s]
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2.0
        q = [(r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2.0
        q = [(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[3] >= 0.0 else -q


def euler_zyx_to_rot(euler: np.ndarray) -> np.ndarray:
    """``R_world_body`` from ``[phi, theta, psi]`` [rad] (Z-Y-X, ``Rz(psi) Ry(theta) Rx(phi)``)."""
    phi, theta, psi = (float(v) for v in euler)
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ])


def rot_to_euler_zyx(r: np.ndarray) -> np.ndarray:
    """``[phi, theta, psi]`` [rad] of ``R_world_body`` (inverse of :func:`euler_zyx_to_rot`).

    Works on (..., 3, 3); theta is clipped to [-pi/2, pi/2].
    """
    r = np.asarray(r, dtype=float)
    phi = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    theta = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    psi = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([phi, theta, psi], axis=-1)


def euler_rates_matrix(euler: np.ndarray) -> np.ndarray:
    """``W`` with ``d[phi, theta, psi]/dt = W @ omega_body`` for Z-Y-X Euler angles."""
    phi, theta = float(euler[0]), float(euler[1])
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    return np.array([
        [1.0, sf * tt, cf * tt],
        [0.0, cf, -sf],
        [0.0, sf / ct, cf / ct],
    ])
