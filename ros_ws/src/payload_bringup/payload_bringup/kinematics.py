"""Kinematics of the bag layer: velocities between frames, true links from odometries.

Odometry twists are in the child frame (REP-105): ``v_child = R_world_child^T v_world``.
The true link of drone i from the payload's and the drone's odometries is the inverse of
eq. (25) and of its time derivative, from :mod:`payload_common.geometry` (the one home of
that geometry): ``q_i = (p_o + R_o rho_i - p_i) / l``,
``dq_i = (v_o + R_o (w_o x rho_i) - v_i) / l``.
"""
from __future__ import annotations

import numpy as np
from payload_common import geometry, so3


def child_velocity(quat: np.ndarray, vel_world: np.ndarray) -> np.ndarray:
    """``R_world_child^T v_world`` for quat (..., 4) [x, y, z, w], vel (..., 3)."""
    rot = so3.quat_to_rot(quat)
    return np.einsum('...ji,...j->...i', rot, vel_world)


def world_velocity(quat: np.ndarray, vel_child: np.ndarray) -> np.ndarray:
    """``R_world_child v_child`` (the inverse of :func:`child_velocity`)."""
    rot = so3.quat_to_rot(quat)
    return np.einsum('...ij,...j->...i', rot, vel_child)


def link_from_odometry(pos_o, quat_o, vel_o, omega_o, pos_i, vel_i, rho_i, length: float):
    """``(q_i, dq_i)`` (N, 3) world_ned of link i from odometries (module doc).

    ``pos_o``, ``vel_o``, ``pos_i``, ``vel_i`` (N, 3) world_ned; ``quat_o`` (N, 4)
    ``q_world_payload``; ``omega_o`` (N, 3) payload_frd; ``rho_i`` (3,) joint offset in
    payload_frd [m]; ``length`` [m].
    """
    rot_o = so3.quat_to_rot(quat_o)
    return (geometry.link_directions(pos_o, rot_o, rho_i, length, pos_i),
            geometry.link_rates(vel_o, rot_o, omega_o, rho_i, length, vel_i))
