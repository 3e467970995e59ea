"""Test fixtures of the bag layer: a flight log of known analytic motion.

Used by the bag writer, reader and analysis tests and the bag benchmarks (not by the
package: fixtures live with the tests).
"""
import numpy as np
from payload_bringup import flightlog
from payload_bringup.flightlog import FlightBuffer
from payload_common import geometry, params, so3


def synthetic_log(n: int = 400, rate_hz: float = 200.0, flat: dict | None = None):
    """A :class:`FlightLog` of ``n`` steps of known analytic motion (tests, benchmarks).

    Payload and links move smoothly; drone positions and velocities are the exact
    kinematics ``p_i = p_o + R_o rho_i - l q_i``, ``v_i = v_o + R_o (w_o x rho_i) - l dq_i``
    with the geometry of ``flat`` (defaults of payload_common.params), so the true q_i and
    dq_i are recovered from the odometries to round-off.
    """
    flat = params.defaults() if flat is None else flat
    length = flat['link.length']
    rho = geometry.joint_offsets(flat['payload.joint_offset_x'], flat['payload.joint_offset_y'])
    buf = FlightBuffer(n)
    a = buf.arrays
    k = np.arange(n)
    a['t_ns'][:] = np.round(k * (1e9 / rate_hz)).astype(np.int64)
    t = a['t_ns'] * 1e-9
    one = np.ones_like(t)
    a['pos'][:] = np.stack([1.2 * np.sin(0.2 * np.pi * t), 4.2 * np.cos(0.1 * np.pi * t),
                            -0.5 + 0.1 * np.sin(t)], axis=1)
    a['vel'][:] = np.stack([0.24 * np.pi * np.cos(0.2 * np.pi * t),
                            -0.42 * np.pi * np.sin(0.1 * np.pi * t), 0.1 * np.cos(t)], axis=1)
    euler = np.stack([0.04 * np.cos(0.7 * t), 0.05 * np.sin(t), 0.3 * np.sin(0.5 * t)], axis=1)
    rot = np.stack([so3.euler_zyx_to_rot(e) for e in euler])
    a['quat'][:] = np.stack([so3.rot_to_quat(r) for r in rot])
    a['omega_body'][:] = np.stack([0.1 * np.sin(t), 0.2 * np.cos(t), 0.15 * one], axis=1)
    for i in range(flightlog.N_DRONES):
        theta = 0.3 + 0.05 * np.sin(t + i)
        dtheta = 0.05 * np.cos(t + i)
        phi = i * 0.5 * np.pi + 0.1 * t
        dphi = 0.1 * one
        q = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi),
                      np.cos(theta)], axis=1)
        dq = np.stack([np.cos(theta) * np.cos(phi) * dtheta
                       - np.sin(theta) * np.sin(phi) * dphi,
                       np.cos(theta) * np.sin(phi) * dtheta
                       + np.sin(theta) * np.cos(phi) * dphi,
                       -np.sin(theta) * dtheta], axis=1)
        a['q'][:, i] = q
        a['dq'][:, i] = dq
        a['drone_pos'][:, i] = geometry.drone_positions(a['pos'], rot, rho[i], length, q)
        a['drone_vel'][:, i] = geometry.drone_velocities(a['vel'], rot, a['omega_body'], rho[i],
                                                         length, dq)
        e_i = np.stack([0.1 * np.sin(t + i), 0.1 * np.cos(t + 2 * i), 0.2 * t], axis=1)
        a['drone_quat'][:, i] = np.stack([so3.rot_to_quat(so3.euler_zyx_to_rot(e))
                                          for e in e_i])
        a['drone_omega_body'][:, i] = np.stack([np.cos(t), np.sin(t), (i + 1) * 0.1 * one],
                                               axis=1)
        a['q_des'][:, i] = q + 0.02 * np.sin(3 * t)[:, None]
        a['dq_des'][:, i] = 0.01 * np.cos(t + i)[:, None] * one[:, None]
        a['force_des'][:, i] = 15.0 + np.sin(t + i)
        a['thrust'][:, i] = 20.0 + i + np.sin(2 * t)
        a['torque_body'][:, i] = np.stack([0.1 * np.sin(t), -0.2 * np.cos(t),
                                           0.01 * (i + 1) * one], axis=1)
        a['u_world'][:, i] = np.stack([np.sin(t), np.cos(t), -20.0 * one], axis=1)
        a['attitude_des'][:, i] = 0.1 * e_i
        a['q_hat'][:, i] = q + 0.01 * np.stack([np.sin(5 * t), np.cos(5 * t), 0 * t], axis=1)
        a['dq_hat'][:, i] = dq + 0.03 * np.stack([np.cos(7 * t), 0 * t, np.sin(7 * t)], axis=1)
    a['ref_pos'][:] = a['pos'] + np.stack([0.05 * np.sin(t), 0.02 * one, 0 * t], axis=1)
    a['ref_quat'][:] = np.stack([so3.rot_to_quat(so3.euler_zyx_to_rot([0.0, 0.0, 0.1 * s]))
                                 for s in np.sin(t)])
    # what the payload transmitted (the radio's payload part): its noise-free state
    a['tx_pos'][:], a['tx_quat'][:], a['tx_vel'][:] = a['pos'], a['quat'], a['vel']
    a['tx_omega_body'][:] = a['omega_body']
    a['tx_acc'][:] = np.stack([-0.048 * np.pi ** 2 * np.sin(0.2 * np.pi * t),
                               -0.042 * np.pi ** 2 * np.cos(0.1 * np.pi * t),
                               -0.1 * np.sin(t)], axis=1)
    a['tx_domega_body'][:] = np.stack([0.1 * np.cos(t), -0.2 * np.sin(t), 0 * t], axis=1)
    buf.steps = n
    return buf.finish()
