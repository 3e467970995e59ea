"""Geometry of the payload-links-drones system: the one home of each geometric quantity.

Pure numpy (no ROS). Every other module (simulator, controller, agents, bag tools) calls
these functions; ``payload_sim.dynamics`` keeps a fused fast path of eqs. (25) and (27)
inside its integrator, held equal to these by ``payload_sim/test/test_dynamics.py``.

Conventions (the paper's, see :mod:`payload_common.so3`): ``world_ned`` and ``payload_frd``;
``R_o = R_world_payload``; ``omega_payload`` is the payload body rate (``payload_frd``);
drones 1..4 of the paper are array rows 0..3. ``q_i`` is the unit link vector from drone
``i`` to its payload joint (``world_ned``), ``w_i`` the link's angular velocity with
``w_i . q_i = 0`` (Assumption-2). Functions take leading axes where stated (``(..., 3)``,
e.g. a time series ``(n, 3)`` with ``R`` of shape ``(n, 3, 3)``).

- Assumption-1 (joint layout): ``rho_1 = [d1, 0, 0]``, ``rho_2 = [-d1, 0, 0]``,
  ``rho_3 = [0, d2, 0]``, ``rho_4 = [0, -d2, 0]`` [m] in ``payload_frd``
  (:func:`joint_offsets`, :func:`joint_offset`).
- Eq. (16) with erratum 3 (``docs/paper_errata.md``): the formation, drones 1-2 ``r_x``
  apart along the payload x axis, 3-4 ``r_y`` along y, reached with the hover link
  directions ``q_1^o = [-h1, 0, c1]``, ``q_2^o = [h1, 0, c1]``, ``q_3^o = [0, -h2, c2]``,
  ``q_4^o = [0, h2, c2]``, ``h1 = (r_x - (rho_1x - rho_2x)) / (2 l)``,
  ``h2 = (r_y - (rho_3y - rho_4y)) / (2 l)``, ``c = sqrt(1 - h^2)`` (drones above the
  payload) (:func:`formation_h`, :func:`formation_link_directions`,
  :func:`formation_distances`).
- Eq. (25): ``p_i = p_o + R_o rho_i - l q_i`` (:func:`drone_positions`), and its inverse,
  eq. (26)'s measurement ``q_i = (p_o + R_o rho_i - p_i) / l``
  (:func:`link_directions`).
- Its time derivative: ``dp_i = dp_o + R_o (w_o x rho_i) - l dq_i`` (:func:`drone_velocities`,
  inverse :func:`link_rates`), with the link kinematics ``dq_i = w_i x q_i`` and
  ``w_i = q_i x dq_i`` (:func:`link_rate`, :func:`link_angular_velocity`).
- Eq. (27): ``ddp_i = ddp_o + R_o (dw_o x rho_i) + R_o (w_o x (w_o x rho_i)) - l ddq_i``
  with ``ddq_i = dw_i x q_i - |w_i|^2 q_i`` (:func:`drone_accelerations`,
  :func:`link_acceleration`).
- The acceleration of drone ``i`` turning rigidly with the payload (its link fixed in
  ``payload_frd``): ``a_i = dw x r_i + w x (w x r_i)``, ``r_i = R_o rho_i - l q_i``,
  ``w = R_o w_o``, ``dw = R_o dw_o`` (:func:`rigid_turn_acceleration`).
"""
import numpy as np

from payload_common import so3

N_LINKS = 4


def joint_offsets(d1: float, d2: float) -> np.ndarray:
    """(4, 3) joint offsets ``rho_i`` [m] in ``payload_frd`` (Assumption-1).

    Parameters
    ----------
    d1, d2 : float
        ``|rho_1(1)| = |rho_2(1)|`` and ``|rho_3(2)| = |rho_4(2)|`` [m]
        (parameters ``payload.joint_offset_x``, ``payload.joint_offset_y``).
    """
    d1, d2 = float(d1), float(d2)
    return np.array([[d1, 0.0, 0.0], [-d1, 0.0, 0.0], [0.0, d2, 0.0], [0.0, -d2, 0.0]])


def joint_offset(d1: float, d2: float, index: int) -> np.ndarray:
    """(3,) ``rho_i`` [m] of drone ``index`` (1..4, the paper's numbering), ``payload_frd``."""
    if isinstance(index, bool) or index not in (1, 2, 3, 4):
        raise ValueError(f'drone_index must be in 1..4, got {index!r}')
    return joint_offsets(d1, d2)[index - 1]


def formation_h(rho_payload: np.ndarray, link_length: float, r_x: float,
                r_y: float) -> tuple:
    """``(h1, h2)`` of eq. (18) with erratum 4 (dimensionless).

    ``h1 = (r_x - (rho_1x - rho_2x)) / (2 l)``, ``h2 = (r_y - (rho_3y - rho_4y)) / (2 l)``;
    with Assumption-1 ``rho_1x - rho_2x = 2 d1`` (exactly, in floating point too).
    """
    rho = np.asarray(rho_payload, dtype=float)
    two_l = 2.0 * float(link_length)
    return ((float(r_x) - float(rho[0, 0] - rho[1, 0])) / two_l,
            (float(r_y) - float(rho[2, 1] - rho[3, 1])) / two_l)


def formation_link_directions(rho_payload: np.ndarray, link_length: float, r_x: float,
                              r_y: float, R_world_payload=None) -> np.ndarray:
    """(4, 3) hover link directions of the formation (Prop. 6, eq. 16, errata 3-4).

    In ``payload_frd`` (see the module docstring), rotated to ``world_ned`` by
    ``R_world_payload`` when given. Raises ValueError when the formation is unreachable
    (``|h| >= 1``).
    """
    h1, h2 = formation_h(rho_payload, link_length, r_x, r_y)
    if not (abs(h1) < 1.0 and abs(h2) < 1.0):
        raise ValueError(f'r_x, r_y: unreachable formation (h1={h1:.3f}, h2={h2:.3f})')
    c1 = np.sqrt(1.0 - h1 * h1)
    c2 = np.sqrt(1.0 - h2 * h2)
    q_b = np.array([[-h1, 0.0, c1], [h1, 0.0, c1], [0.0, -h2, c2], [0.0, h2, c2]])
    if R_world_payload is None:
        return q_b
    return q_b @ np.asarray(R_world_payload, dtype=float).T


def formation_distances(rho_payload: np.ndarray, link_length: float, R_world_payload,
                        q_link_world) -> tuple:
    """Drone separations ``(r_x, r_y)`` [m] along the payload x and y axes (eq. 16).

    From eq. (25): ``r_x = e_x^T R_o^T (p_1 - p_2)``, ``r_y = e_y^T R_o^T (p_3 - p_4)``.
    ``q_link_world`` is (4, 3), ``world_ned``.
    """
    q_body = np.asarray(q_link_world, dtype=float) @ np.asarray(R_world_payload, dtype=float)
    rel = np.asarray(rho_payload, dtype=float) - float(link_length) * q_body
    return float(rel[0, 0] - rel[1, 0]), float(rel[2, 1] - rel[3, 1])


def _rotate(R_world_payload, v_payload) -> np.ndarray:
    """``R_o v`` for ``R`` (..., 3, 3) and ``v`` (3,) (matmul) or (..., 3) (einsum)."""
    if np.ndim(v_payload) == 1:
        return R_world_payload @ v_payload
    return np.einsum('...ij,...j->...i', R_world_payload, v_payload)


def joint_positions_rel(R_world_payload, rho_payload) -> np.ndarray:
    """``R_o rho_i`` [m], joint positions relative to the payload centre, ``world_ned``.

    ``R_world_payload`` (3, 3) with ``rho_payload`` (4, 3) -> (4, 3) (the simulator's
    case), or (..., 3, 3) with one ``rho`` (3,) -> (..., 3) (a time series of one joint).
    """
    r_o = np.asarray(R_world_payload, dtype=float)
    rho = np.asarray(rho_payload, dtype=float)
    if r_o.ndim == 2:
        return rho @ r_o.T
    return _rotate(r_o, rho)


def joint_positions_rel_poses(R_world_payload, rho_payload) -> np.ndarray:
    """:func:`joint_positions_rel` of each pose of a stack: ``R_world_payload`` (..., 3, 3)
    with ``rho_payload`` (4, 3) -> (..., 4, 3), bit for bit (the same matrix product per
    pose: NumPy's stacked ``matmul`` calls the BLAS kernel of the single product for each)."""
    r_o = np.asarray(R_world_payload, dtype=float)
    return np.asarray(rho_payload, dtype=float) @ np.swapaxes(r_o, -1, -2)


def drone_positions_poses(pos_world, R_world_payload, rho_payload, link_length,
                          q_link_world) -> np.ndarray:
    """:func:`drone_positions` of each pose of a stack (bit for bit): ``pos_world``
    (..., 3), ``R_world_payload`` (..., 3, 3), ``q_link_world`` (..., 4, 3) -> (..., 4, 3)."""
    s = joint_positions_rel_poses(R_world_payload, rho_payload)
    return np.asarray(pos_world, dtype=float)[..., None, :] + s - float(link_length) * \
        np.asarray(q_link_world, dtype=float)


def drone_positions(pos_world, R_world_payload, rho_payload, link_length,
                    q_link_world) -> np.ndarray:
    """Eq. (25): ``p_i = p_o + R_o rho_i - l q_i`` [m], ``world_ned``.

    Shapes as :func:`joint_positions_rel`: one pose with (4, 3) ``rho`` and ``q``, or a
    time series ``(n, 3)``, ``(n, 3, 3)`` of one drone with ``rho`` (3,) and ``q`` (n, 3).
    """
    s = joint_positions_rel(R_world_payload, rho_payload)
    return np.asarray(pos_world, dtype=float) + s - float(link_length) * np.asarray(
        q_link_world, dtype=float)


def link_directions(pos_world, R_world_payload, rho_payload, link_length,
                    pos_drone_world) -> np.ndarray:
    """Inverse of eq. (25): ``q_i = (p_o + R_o rho_i - p_i) / l`` [-], ``world_ned``."""
    s = joint_positions_rel(R_world_payload, rho_payload)
    return (np.asarray(pos_world, dtype=float) + s
            - np.asarray(pos_drone_world, dtype=float)) / float(link_length)


def link_direction_from_relative(rel_pos_world, R_world_payload, rho_payload,
                                 link_length) -> np.ndarray:
    """Eq. (26)'s measurement ``y_ob = (R_o rho_i - (p_i - p_o)) / l`` [-], one link.

    ``rel_pos_world`` is ``p_i - p_o`` (3,) [m], ``R_world_payload`` (3, 3), ``rho`` (3,).
    """
    return np.array(link_direction_from_relative_values(
        np.asarray(rel_pos_world, dtype=float), np.asarray(R_world_payload, dtype=float),
        np.asarray(rho_payload, dtype=float), float(link_length)))


def link_direction_from_relative_values(rel_pos_world: np.ndarray,
                                        R_world_payload: np.ndarray,
                                        rho_payload: np.ndarray, link_length: float) -> list:
    """:func:`link_direction_from_relative` as a list of 3 Python floats (float64 arrays,
    a float ``link_length``): ``R_o rho_i`` by NumPy, the rest per element (the same
    numbers as the array expression)."""
    return [(a - b) / link_length for a, b in zip((R_world_payload @ rho_payload).tolist(),
                                                  rel_pos_world.tolist())]


def joint_velocities_rel(R_world_payload, omega_payload, rho_payload) -> np.ndarray:
    """``R_o (w_o x rho_i)`` [m/s], joint velocities relative to the payload centre.

    Shapes as :func:`joint_positions_rel` (``omega_payload`` (3,) or (..., 3)).
    """
    r_o = np.asarray(R_world_payload, dtype=float)
    w_x_rho = so3.cross(np.asarray(omega_payload, dtype=float),
                        np.asarray(rho_payload, dtype=float))
    if r_o.ndim == 2:
        return w_x_rho @ r_o.T
    return _rotate(r_o, w_x_rho)


def drone_velocities(vel_world, R_world_payload, omega_payload, rho_payload, link_length,
                     dq_link_world) -> np.ndarray:
    """Time derivative of eq. (25): ``dp_i = dp_o + R_o (w_o x rho_i) - l dq_i`` [m/s]."""
    return (np.asarray(vel_world, dtype=float)
            + joint_velocities_rel(R_world_payload, omega_payload, rho_payload)
            - float(link_length) * np.asarray(dq_link_world, dtype=float))


def link_rates(vel_world, R_world_payload, omega_payload, rho_payload, link_length,
               vel_drone_world) -> np.ndarray:
    """Inverse of :func:`drone_velocities`: ``dq_i = (dp_o + R_o (w_o x rho_i) - dp_i) / l``."""
    return (np.asarray(vel_world, dtype=float)
            + joint_velocities_rel(R_world_payload, omega_payload, rho_payload)
            - np.asarray(vel_drone_world, dtype=float)) / float(link_length)


def link_rate(w_link_world, q_link_world) -> np.ndarray:
    """``dq_i = w_i x q_i`` [1/s] (Assumption-2), (..., 3)."""
    return so3.cross(w_link_world, q_link_world)


def link_angular_velocity(q_link_world, dq_link_world) -> np.ndarray:
    """``w_i = q_i x dq_i`` [rad/s] (the ``w_i`` normal to ``q_i`` with ``dq_i = w_i x q_i``)."""
    return so3.cross(q_link_world, dq_link_world)


def link_acceleration(q_link_world, w_link_world, dw_link_world) -> np.ndarray:
    """``ddq_i = dw_i x q_i - |w_i|^2 q_i`` [1/s^2] (``w_i . q_i = 0``), (..., 3)."""
    q = np.asarray(q_link_world, dtype=float)
    w = np.asarray(w_link_world, dtype=float)
    return so3.cross(dw_link_world, q) - np.sum(w * w, axis=-1, keepdims=True) * q


def drone_accelerations(acc_world, R_world_payload, omega_payload, domega_payload,
                        rho_payload, link_length, ddq_link_world) -> np.ndarray:
    """Eq. (27): ``ddp_i = ddp_o + R_o (dw_o x rho_i + w_o x (w_o x rho_i)) - l ddq_i``.

    ``acc_world`` is the payload's ``ddp_o`` [m/s^2] (world_ned), ``omega_payload`` and
    ``domega_payload`` its body rate [rad/s] and acceleration [rad/s^2] (``payload_frd``).
    One pose: ``rho`` and ``ddq`` (4, 3); result (4, 3) [m/s^2], ``world_ned``.
    """
    r_o = np.asarray(R_world_payload, dtype=float)
    rho = np.asarray(rho_payload, dtype=float)
    om = np.asarray(omega_payload, dtype=float)
    body = so3.cross(np.asarray(domega_payload, dtype=float), rho) + so3.cross(
        om, so3.cross(om, rho))
    rel = body @ r_o.T if r_o.ndim == 2 else _rotate(r_o, body)
    return (np.asarray(acc_world, dtype=float) + rel
            - float(link_length) * np.asarray(ddq_link_world, dtype=float))


def rigid_turn_acceleration(R_world_payload, omega_payload, domega_payload, rho_payload,
                            link_length, q_link_world) -> np.ndarray:
    """Acceleration of drone ``i`` as it turns rigidly with the payload [m/s^2], world_ned.

    ``a_i = dw x r_i + w x (w x r_i)`` with ``r_i = R_o rho_i - l q_i`` (the drone relative
    to the payload centre, eq. 25), ``w = R_o w_o`` and ``dw = R_o dw_o`` the payload's body
    rate [rad/s] and acceleration [rad/s^2] (``payload_frd``) in ``world_ned``
    (``d/dt (R_o w_o) = R_o dw_o``): eq. (27) without ``ddp_o`` for a link that keeps its
    direction in ``payload_frd`` (``ddq_i = dw x q_i + w x (w x q_i)``). One drone: ``R``
    (3, 3), ``rho``, ``q`` (3,); result (3,). Plain floats (the agent's hot path).
    """
    rows = np.asarray(R_world_payload, dtype=float).tolist()
    rho = np.asarray(rho_payload, dtype=float).tolist()
    q = np.asarray(q_link_world, dtype=float).tolist()
    w_b = np.asarray(omega_payload, dtype=float).tolist()
    dw_b = np.asarray(domega_payload, dtype=float).tolist()
    ll = float(link_length)
    r = [row[0] * rho[0] + row[1] * rho[1] + row[2] * rho[2] - ll * qk
         for row, qk in zip(rows, q)]
    w = [row[0] * w_b[0] + row[1] * w_b[1] + row[2] * w_b[2] for row in rows]
    dw = [row[0] * dw_b[0] + row[1] * dw_b[1] + row[2] * dw_b[2] for row in rows]
    tangential = so3.cross_single(dw, r)
    centripetal = so3.cross_single(w, so3.cross_single(w, r))
    return np.array([t + c for t, c in zip(tangential, centripetal)])
