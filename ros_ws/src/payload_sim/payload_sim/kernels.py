"""Numba kernels of the simulator's per-step maths (``sim.backend: compiled``; pure, no ROS).

Scalar-loop twins of the reference functions, written operation for operation after them
so that each line can be read against its original:

=========================  ==================================================================
kernel                     reference
=========================  ==================================================================
:func:`deriv`              ``payload_sim.dynamics._geometry`` + ``_deriv`` (eq. 1)
:func:`rk4_step`           ``payload_sim.dynamics.step`` (RK4, ``_project``, accelerations)
:func:`allocate`           ``payload_common.rotors.allocate`` (mixer with saturation)
:func:`actuator_step`      ``payload_sim.actuators.step`` (mixer + first-order motors)
:func:`advance`            ``payload_sim.simulator.advance`` (the two above, fused)
:func:`sensor_maths`       ``payload_sim.sensors.measure`` after its one noise draw
:func:`rot_to_quat`        ``payload_common.so3.rot_to_quat``
:func:`exp_so3`            ``payload_common.so3.exp_so3``
=========================  ==================================================================

The reference forms stay the documented ones (docs cite them); these are the fused fast
path that ``payload_sim.compiled`` calls, held equal to them by ``test/test_compiled.py``
(each kernel on random inputs, and whole flights to 1e-12 on every state). The results are
not bit-identical: numpy's matrix products (BLAS) and LAPACK's Cholesky sum in their own
order, these in the written one, so values agree to round-off.

Compiled ahead of time by the set-up (:mod:`payload_sim.build_kernels`, numba.pycc, into
the extension module ``payload_sim_kernels``: flights import neither numba nor a compiler);
where that module is missing or was built from another version of this file, the same
functions run just in time, ``@njit(cache=True)``, their machine code kept in
``NUMBA_CACHE_DIR`` (``tools/env.sh``: inside ``ros_ws/install``). No random draws happen
here: the noise is drawn in numpy by the caller (the same numbers as the reference), and
the kernels never raise; a status code tells the caller to fall back to the reference
(which raises the reference's error). Layouts and status codes:
:mod:`payload_sim.kernel_abi`.

Packed state ``y`` (90,), as ``payload_sim.dynamics``: pos 0:3, vel 3:6, q 6:18, w 18:30,
rotations 30:75 (payload, drones 0..3; row-major 3x3), body rates 75:90 (payload, drones).
"""
import math

from numba import njit
import numpy as np

from payload_sim.kernel_abi import NONFINITE, NOT_SPD, OK, ORTHO_FALLBACK

_JIT = dict(cache=True, nogil=True, error_model='numpy')
_ORTHO_FALLBACK = 1e-6          # dynamics._ORTHO_FALLBACK (test_compiled checks)
_LAMBDA_TOL = 1e-9              # rotors._LAMBDA_TOL (test_compiled checks)


@njit(**_JIT)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(**_JIT)
def cholesky_solve(a, rhs, x):
    """``x = a^-1 rhs`` for the SPD (6, 6) ``a`` by Cholesky; False if ``a`` is not SPD."""
    n = 6
    chol = np.zeros((n, n))
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= chol[j, k] * chol[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        chol[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= chol[i, k] * chol[j, k]
            chol[i, j] = s / d
    tmp = np.empty(n)
    for i in range(n):
        s = rhs[i]
        for k in range(i):
            s -= chol[i, k] * tmp[k]
        tmp[i] = s / chol[i, i]
    for i in range(n - 1, -1, -1):
        s = tmp[i]
        for k in range(i + 1, n):
            s -= chol[k, i] * x[k]
        x[i] = s / chol[i, i]
    return True


@njit(**_JIT)
def deriv(y, neg_thrust, torque, mass6c, j_all, j_dinv, m, rho, link_length, gravity,
          dy, extra, full):
    """Time derivative of the packed state into ``dy`` (90,), eq. (1) + kinematics.

    ``neg_thrust`` (4,) is ``-T_i`` [N], ``torque`` (4, 3) ``tau_i`` [N m] (drone body);
    ``mass6c`` (6, 6) ``diag(m_o I, J_o)``, ``j_all`` (5, 3, 3) ``[J_o, J_1..J_4]``,
    ``j_dinv`` (4, 3, 3) ``J_i^-1``, ``m`` (4,) drone masses [kg], ``rho`` (4, 3) joint
    offsets [m]. With ``full`` the derived quantities go to ``extra`` (``kernel_abi.N_EXTRA``,
    layout there; ``dq = dy[6:18]``). Returns False if the 6x6 matrix is not SPD.
    (``payload_sim.dynamics._geometry`` and ``_deriv``; the module docstring there has the
    equations.)
    """
    inv_l = 1.0 / link_length
    # --- _geometry: rotational kinematics and gyroscopic terms of the five bodies
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    gyro = np.empty((5, 3))
    for b in range(5):
        o0 = y[75 + 3 * b]
        o1 = y[76 + 3 * b]
        o2 = y[77 + 3 * b]
        r = 30 + 9 * b
        for j in range(3):   # row j of dR = R Omega^x is (row j of R) x Omega
            c0, c1, c2 = _cross(y[r + 3 * j], y[r + 3 * j + 1], y[r + 3 * j + 2], o0, o1, o2)
            dy[r + 3 * j] = c0
            dy[r + 3 * j + 1] = c1
            dy[r + 3 * j + 2] = c2
        jw0 = j_all[b, 0, 0] * o0 + j_all[b, 0, 1] * o1 + j_all[b, 0, 2] * o2
        jw1 = j_all[b, 1, 0] * o0 + j_all[b, 1, 1] * o1 + j_all[b, 1, 2] * o2
        jw2 = j_all[b, 2, 0] * o0 + j_all[b, 2, 1] * o1 + j_all[b, 2, 2] * o2
        gyro[b, 0], gyro[b, 1], gyro[b, 2] = _cross(o0, o1, o2, jw0, jw1, jw2)
    # payload rotation R_o and rate w_o
    ro = y[30:39]
    w0 = y[75]
    w1 = y[76]
    w2o = y[77]
    s = np.empty((4, 3))
    qxs = np.empty((4, 3))
    mb = np.empty((4, 3))
    wsq = np.empty(4)
    g6 = np.empty((4, 6))
    for i in range(4):
        q0 = y[6 + 3 * i]
        q1 = y[7 + 3 * i]
        q2 = y[8 + 3 * i]
        lw0 = y[18 + 3 * i]
        lw1 = y[19 + 3 * i]
        lw2 = y[20 + 3 * i]
        for j in range(3):   # s_i = R_o rho_i
            s[i, j] = rho[i, 0] * ro[3 * j] + rho[i, 1] * ro[3 * j + 1] \
                + rho[i, 2] * ro[3 * j + 2]
        qxs[i, 0], qxs[i, 1], qxs[i, 2] = _cross(q0, q1, q2, s[i, 0], s[i, 1], s[i, 2])
        c0, c1, c2 = _cross(q0, q1, q2, lw0, lw1, lw2)
        dy[6 + 3 * i] = -c0            # dq = w x q
        dy[7 + 3 * i] = -c1
        dy[8 + 3 * i] = -c2
        # m_i R_o w^x w^x rho_i = dR_o (w x (m_i rho_i))
        a0, a1, a2 = _cross(w0, w1, w2o, rho[i, 0] * m[i], rho[i, 1] * m[i],
                            rho[i, 2] * m[i])
        for j in range(3):
            mb[i, j] = dy[30 + 3 * j] * a0 + dy[31 + 3 * j] * a1 + dy[32 + 3 * j] * a2
        wsq[i] = lw0 * lw0 + lw1 * lw1 + lw2 * lw2
        g6[i, 0] = q0
        g6[i, 1] = q1
        g6[i, 2] = q2
        for k in range(3):   # n_i = (q_i x s_i) R_o
            g6[i, 3 + k] = qxs[i, 0] * ro[k] + qxs[i, 1] * ro[3 + k] + qxs[i, 2] * ro[6 + k]
    mass6 = np.empty((6, 6))
    for a in range(6):
        for b in range(6):
            acc = 0.0
            for i in range(4):
                acc += g6[i, a] * m[i] * g6[i, b]
            mass6[a, b] = acc + mass6c[a, b]
    # --- _deriv: the input-dependent part
    for i in range(4):   # attitude line: dOmega_i = J_i^-1 (tau_i - Omega_i x J_i Omega_i)
        e0 = torque[i, 0] - gyro[1 + i, 0]
        e1 = torque[i, 1] - gyro[1 + i, 1]
        e2 = torque[i, 2] - gyro[1 + i, 2]
        for j in range(3):
            dy[78 + 3 * i + j] = j_dinv[i, j, 0] * e0 + j_dinv[i, j, 1] * e1 \
                + j_dinv[i, j, 2] * e2
    u = np.empty((4, 3))
    v = np.empty((4, 3))
    c = np.empty(4)
    for i in range(4):
        r = 39 + 9 * i
        for j in range(3):   # u_i = -T_i R_i e3
            u[i, j] = neg_thrust[i] * y[r + 3 * j + 2]
            v[i, j] = u[i, j] - mb[i, j]
        c[i] = (g6[i, 0] * v[i, 0] + g6[i, 1] * v[i, 1] + g6[i, 2] * v[i, 2]) \
            - m[i] * link_length * wsq[i]
    rhs = np.empty(6)
    for a in range(6):
        acc = 0.0
        for i in range(4):
            acc += c[i] * g6[i, a]
        rhs[a] = acc
    rhs[3] += gyro[0, 0]
    rhs[4] += gyro[0, 1]
    rhs[5] += gyro[0, 2]
    x = np.empty(6)                                     # [ddp_o - G; -dw_o]
    if not cholesky_solve(mass6, rhs, x):
        return False
    dy[3] = x[0]
    dy[4] = x[1]
    dy[5] = x[2] + gravity
    dy[75] = -x[3]
    dy[76] = -x[4]
    dy[77] = -x[5]
    t = np.empty((4, 3))
    for i in range(4):
        # t_i = R_o (rho_i x x3) + x1 - v_i / m_i; dw_i = (q_i x t_i) / l
        b0, b1, b2 = _cross(rho[i, 0], rho[i, 1], rho[i, 2], x[3], x[4], x[5])
        inv_m = 1.0 / m[i]
        for j in range(3):
            t[i, j] = (b0 * ro[3 * j] + b1 * ro[3 * j + 1] + b2 * ro[3 * j + 2]) + x[j] \
                - v[i, j] * inv_m
        d0, d1, d2 = _cross(y[6 + 3 * i], y[7 + 3 * i], y[8 + 3 * i], t[i, 0], t[i, 1],
                            t[i, 2])
        dy[18 + 3 * i] = d0 * inv_l
        dy[19 + 3 * i] = d1 * inv_l
        dy[20 + 3 * i] = d2 * inv_l
    if not full:
        return True
    for i in range(4):
        q0 = y[6 + 3 * i]
        q1 = y[7 + 3 * i]
        q2 = y[8 + 3 * i]
        e0, e1, e2 = _cross(q0, q1, q2, dy[18 + 3 * i], dy[19 + 3 * i], dy[20 + 3 * i])
        ddq0 = -(e0 + wsq[i] * q0)                      # dw x q - |w|^2 q
        ddq1 = -(e1 + wsq[i] * q1)
        ddq2 = -(e2 + wsq[i] * q2)
        extra[3 * i] = ddq0
        extra[3 * i + 1] = ddq1
        extra[3 * i + 2] = ddq2
        inv_m = 1.0 / m[i]
        b0, b1, b2 = _cross(rho[i, 0], rho[i, 1], rho[i, 2], w0, w1, w2o)
        qv = (q0, q1, q2)
        ddqv = (ddq0, ddq1, ddq2)
        for j in range(3):
            grav = gravity if j == 2 else 0.0
            extra[36 + 3 * i + j] = ((t[i, j] + u[i, j] * inv_m) + grav) \
                - link_length * ddqv[j]                 # eq. (27)
            extra[12 + 3 * i + j] = (s[i, j] - link_length * qv[j]) + y[j]   # eq. (25)
            vel = (b0 * ro[3 * j] + b1 * ro[3 * j + 1] + b2 * ro[3 * j + 2]) \
                + link_length * dy[6 + 3 * i + j]
            extra[24 + 3 * i + j] = y[3 + j] - vel
            extra[48 + 3 * i + j] = u[i, j]
        gx = 0.0
        for a in range(6):
            gx += g6[i, a] * x[a]
        extra[60 + i] = m[i] * gx - c[i]                # tension f_i
    return True


@njit(**_JIT)
def _project(y):
    """In place, as ``payload_sim.dynamics._project``; False: the SVD fallback is needed."""
    for i in range(4):
        q0 = y[6 + 3 * i]
        q1 = y[7 + 3 * i]
        q2 = y[8 + 3 * i]
        n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        q0 /= n
        q1 /= n
        q2 /= n
        y[6 + 3 * i] = q0
        y[7 + 3 * i] = q1
        y[8 + 3 * i] = q2
        d = y[18 + 3 * i] * q0 + y[19 + 3 * i] * q1 + y[20 + 3 * i] * q2
        y[18 + 3 * i] -= d * q0
        y[19 + 3 * i] -= d * q1
        y[20 + 3 * i] -= d * q2
    dev = np.empty((5, 3, 3))
    big = 0.0
    for b in range(5):
        r = 30 + 9 * b
        for j in range(3):
            for k in range(3):        # R^T R - I
                v = y[r + j] * y[r + k] + y[r + 3 + j] * y[r + 3 + k] \
                    + y[r + 6 + j] * y[r + 6 + k]
                if j == k:
                    v -= 1.0
                dev[b, j, k] = v
                if abs(v) > big:
                    big = abs(v)
    if big > _ORTHO_FALLBACK:
        return False
    rot = np.empty(9)
    for b in range(5):
        r = 30 + 9 * b
        for j in range(3):
            for k in range(3):        # (3 I - R^T R) / 2
                v = dev[b, j, k] * -0.5
                if j == k:
                    v += 1.0
                dev[b, j, k] = v
        for j in range(3):
            for k in range(3):        # R <- R (3 I - R^T R) / 2
                rot[3 * j + k] = y[r + 3 * j] * dev[b, 0, k] + y[r + 3 * j + 1] * dev[b, 1, k] \
                    + y[r + 3 * j + 2] * dev[b, 2, k]
        for n in range(9):
            y[r + n] = rot[n]
    return True


@njit(**_JIT)
def rk4_step(y0, thrust, torque, dt, substeps, mass6c, j_all, j_dinv, m, rho, link_length,
             gravity, y_out, acc_out):
    """One control period as ``payload_sim.dynamics.step``: ``substeps`` RK4 steps with the
    inputs held, the projection, then the derivative and derived quantities at the new
    state into ``acc_out`` (``kernel_abi.N_ACC``: the (90,) derivative, then ``extra``).

    Returns :data:`OK`, or :data:`NONFINITE` (the integration left the finite numbers),
    :data:`ORTHO_FALLBACK` (a rotation drifted past the Newton-Schulz range) or
    :data:`NOT_SPD`; for those the caller runs the reference step instead.
    """
    n = 90
    neg_thrust = np.empty(4)
    for i in range(4):
        neg_thrust[i] = -thrust[i]
    h = dt / substeps
    half = 0.5 * h
    sixth = h / 6.0
    y = y0.copy()
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    dummy = np.empty(0)
    for _ in range(substeps):
        if not deriv(y, neg_thrust, torque, mass6c, j_all, j_dinv, m, rho, link_length,
                     gravity, k1, dummy, False):
            return NOT_SPD
        for j in range(n):
            tmp[j] = y[j] + half * k1[j]
        if not deriv(tmp, neg_thrust, torque, mass6c, j_all, j_dinv, m, rho, link_length,
                     gravity, k2, dummy, False):
            return NOT_SPD
        for j in range(n):
            tmp[j] = y[j] + half * k2[j]
        if not deriv(tmp, neg_thrust, torque, mass6c, j_all, j_dinv, m, rho, link_length,
                     gravity, k3, dummy, False):
            return NOT_SPD
        for j in range(n):
            tmp[j] = y[j] + h * k3[j]
        if not deriv(tmp, neg_thrust, torque, mass6c, j_all, j_dinv, m, rho, link_length,
                     gravity, k4, dummy, False):
            return NOT_SPD
        for j in range(n):
            y[j] = y[j] + (((k2[j] + k3[j]) * 2.0 + k1[j]) + k4[j]) * sixth
    for j in range(n):
        if not math.isfinite(y[j]):
            return NONFINITE
    if not _project(y):
        return ORTHO_FALLBACK
    for j in range(n):
        y_out[j] = y[j]
    if not deriv(y_out, neg_thrust, torque, mass6c, j_all, j_dinv, m, rho, link_length,
                 gravity, acc_out[:90], acc_out[90:], True):
        return NOT_SPD
    return OK


@njit(**_JIT)
def _scale_to_fit(base, delta, f_max):
    """``payload_common.rotors._scale_to_fit``."""
    lam = 1.0
    for j in range(4):
        b = base[j]
        d = delta[j]
        if d > 0.0:
            room = f_max - b
            if room < lam * d:
                lam = max(room, 0.0) / d
        elif d < 0.0:
            if b < -lam * d:
                lam = max(b, 0.0) / -d
    return 1.0 if lam > 1.0 - _LAMBDA_TOL else lam


@njit(**_JIT)
def allocate(inv_cols, f_max, thrust, tx, ty, tz, f_out, torque_out, sat_out):
    """``payload_common.rotors.allocate`` of one drone: rotor thrusts into ``f_out`` (4,),
    the delivered torque into ``torque_out`` (3,), the saturation flags into ``sat_out``
    (4,) (thrust, roll, pitch, yaw); returns the delivered collective thrust [N].

    ``inv_cols`` (4, 4): row ``c`` is column ``c`` of the inverse effectiveness matrix
    (``RotorGeometry._inv_cols``).
    """
    t_c = min(max(thrust, 0.0), 4 * f_max)
    base = np.empty(4)
    d_rp = np.empty(4)
    for j in range(4):
        base[j] = t_c * inv_cols[0, j]
        d_rp[j] = tx * inv_cols[1, j] + ty * inv_cols[2, j]
    lam_rp = _scale_to_fit(base, d_rp, f_max)
    d_y = np.empty(4)
    for j in range(4):
        base[j] = base[j] + lam_rp * d_rp[j]
        d_y[j] = tz * inv_cols[3, j]
    lam_y = _scale_to_fit(base, d_y, f_max)
    for j in range(4):
        f_out[j] = min(max(base[j] + lam_y * d_y[j], 0.0), f_max)
    rp_cut = lam_rp < 1.0
    sat_out[0] = t_c != thrust
    sat_out[1] = rp_cut and tx != 0.0
    sat_out[2] = rp_cut and ty != 0.0
    sat_out[3] = lam_y < 1.0 and tz != 0.0
    torque_out[0] = lam_rp * tx
    torque_out[1] = lam_rp * ty
    torque_out[2] = lam_y * tz
    return t_c


@njit(**_JIT)
def actuator_step(inv_cols, effectiveness, f_max, rotor_thrust, thrust, torque, decay, mean_w,
                  next_out, thrust_out, torque_out, sat_out):
    """``payload_sim.actuators.step`` of the four drones.

    ``inv_cols`` (4, 4, 4) and ``effectiveness`` (4, 4, 4) per drone, ``f_max`` (4,);
    ``rotor_thrust`` (4, 4) at the period's start [N]; ``thrust`` (4,), ``torque`` (4, 3)
    the commands; ``decay``, ``mean_w`` from ``ActuatorConfig.lag_factors``. Outputs: rotor
    thrusts at the period's end (4, 4), delivered thrust (4,), torque (4, 3), flags (4, 4).
    """
    f_cmd = np.empty(4)
    tau = np.empty(3)
    f_mean = np.empty(4)
    for i in range(4):
        t_c = allocate(inv_cols[i], f_max[i], thrust[i], torque[i, 0], torque[i, 1],
                       torque[i, 2], f_cmd, tau, sat_out[i])
        for j in range(4):
            next_out[i, j] = f_cmd[j] + decay * (rotor_thrust[i, j] - f_cmd[j])
        if mean_w == 0.0:
            thrust_out[i] = t_c
            torque_out[i, 0] = tau[0]
            torque_out[i, 1] = tau[1]
            torque_out[i, 2] = tau[2]
        else:
            for j in range(4):
                f_mean[j] = f_cmd[j] + mean_w * (rotor_thrust[i, j] - f_cmd[j])
            for r in range(4):      # M f
                w = effectiveness[i, r, 0] * f_mean[0] + effectiveness[i, r, 1] * f_mean[1] \
                    + effectiveness[i, r, 2] * f_mean[2] + effectiveness[i, r, 3] * f_mean[3]
                if r == 0:
                    thrust_out[i] = w
                else:
                    torque_out[i, r - 1] = w


@njit(**_JIT)
def advance(y0, thrust, torque, dt, substeps, mass6c, j_all, j_dinv, m, rho, link_length,
            gravity, enabled, inv_cols, effectiveness, f_max, rotor_thrust, decay, mean_w,
            y_out, acc_out, rotor_out, thrust_out, torque_out, sat_out):
    """``payload_sim.simulator.advance``: with ``enabled`` :func:`actuator_step` (rotor
    thrusts at the period's end into ``rotor_out`` (4, 4), the delivered thrust (4,) and
    torque (4, 3) into ``thrust_out``, ``torque_out``, the flags into ``sat_out``), then
    :func:`rk4_step` with what was delivered; without ``enabled`` :func:`rk4_step` with the
    commands (the actuator arrays are not touched). Returns :func:`rk4_step`'s status.
    """
    if enabled:
        actuator_step(inv_cols, effectiveness, f_max, rotor_thrust, thrust, torque, decay,
                      mean_w, rotor_out, thrust_out, torque_out, sat_out)
        return rk4_step(y0, thrust_out, torque_out, dt, substeps, mass6c, j_all, j_dinv, m,
                        rho, link_length, gravity, y_out, acc_out)
    return rk4_step(y0, thrust, torque, dt, substeps, mass6c, j_all, j_dinv, m, rho,
                    link_length, gravity, y_out, acc_out)


@njit(**_JIT)
def rot_to_quat(r, out):
    """``payload_common.so3.rot_to_quat`` of the row-major (9,) rotation ``r`` into ``out``
    (4,) ``[x, y, z, w]``, ``w >= 0``."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r[0], r[1], r[2], r[3], r[4], r[5], \
        r[6], r[7], r[8]
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        x, y, z, w = (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        x, y, z, w = 0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        x, y, z, w = (r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        x, y, z, w = (r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        norm = -norm
    out[0] = x / norm
    out[1] = y / norm
    out[2] = z / norm
    out[3] = w / norm


@njit(**_JIT)
def exp_so3(p0, p1, p2, out):
    """``payload_common.so3.exp_so3`` (Rodrigues) of ``[p0, p1, p2]`` [rad] into ``out``
    (3, 3)."""
    angle = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    k = np.array([[0.0, -p2, p1], [p2, 0.0, -p0], [-p1, p0, 0.0]])
    if angle < 1e-8:
        a = 1.0
        b = 0.5
    else:
        a = math.sin(angle) / angle
        b = (1.0 - math.cos(angle)) / angle ** 2
    for j in range(3):
        for n in range(3):
            kk = k[j, 0] * k[0, n] + k[j, 1] * k[1, n] + k[j, 2] * k[2, n]
            eye = 1.0 if j == n else 0.0
            if angle < 1e-8:
                out[j, n] = (eye + k[j, n]) + b * kk
            else:
                out[j, n] = (eye + a * k[j, n]) + b * kk


@njit(**_JIT)
def _perturb(r, dphi0, dphi1, dphi2, sigma, out):
    """``payload_sim.sensors._perturb`` of the row-major (9,) ``r`` into ``out`` (9,)."""
    if sigma == 0.0:
        for n in range(9):
            out[n] = r[n]
        return
    e = np.empty((3, 3))
    exp_so3(sigma * dphi0, sigma * dphi1, sigma * dphi2, e)
    for j in range(3):
        for n in range(3):
            out[3 * j + n] = r[3 * j] * e[0, n] + r[3 * j + 1] * e[1, n] + r[3 * j + 2] * e[2, n]


@njit(**_JIT)
def _noisy(value, sigma, z, out):
    """``payload_sim.sensors._noisy`` into ``out``."""
    for j in range(value.shape[0]):
        out[j] = value[j] if sigma == 0.0 else value[j] + sigma * z[j]


@njit(**_JIT)
def sensor_maths(y, acc, z, sigma, out):
    """``payload_sim.sensors.measure`` after its noise draw ``z`` (66,) (layout there).

    ``y`` (90,) the packed state, ``acc`` (``kernel_abi.N_ACC``,) its accelerations
    (:func:`rk4_step`'s ``acc_out``), ``sigma`` (10,) the deviations in the order of
    ``SensorConfig``'s fields (rel_pos, rel_acc, payload pos, vel, att, acc, omega,
    domega, drone att, drone omega). Writes ``kernel_abi.N_SENSOR_OUT`` values into
    ``out`` (layout there).
    """
    s_rel_pos, s_rel_acc, s_pos, s_vel, s_att, s_acc, s_om, s_dom, s_datt, s_dom_d = \
        sigma[0], sigma[1], sigma[2], sigma[3], sigma[4], sigma[5], sigma[6], sigma[7], \
        sigma[8], sigma[9]
    for i in range(4):
        for j in range(3):
            p = acc[102 + 3 * i + j] - y[j]                    # p_i - p_o
            if s_rel_pos != 0.0:
                p += s_rel_pos * z[3 * i + j]
            out[3 * i + j] = p
            a = acc[126 + 3 * i + j] - acc[3 + j]              # ddp_i - ddp_o
            if s_rel_acc != 0.0:
                a += s_rel_acc * z[12 + 3 * i + j]
            out[12 + 3 * i + j] = a
    _perturb(y[30:39], z[30], z[31], z[32], s_att, out[34:43])
    _noisy(y[0:3], s_pos, z[24:27], out[24:27])
    _noisy(y[3:6], s_vel, z[27:30], out[27:30])
    rot_to_quat(out[34:43], out[30:34])
    _noisy(acc[3:6], s_acc, z[33:36], out[43:46])
    _noisy(y[75:78], s_om, z[36:39], out[46:49])
    _noisy(acc[75:78], s_dom, z[39:42], out[49:52])
    for i in range(4):
        _perturb(y[39 + 9 * i:48 + 9 * i], z[42 + 3 * i], z[43 + 3 * i], z[44 + 3 * i],
                 s_datt, out[68 + 9 * i:77 + 9 * i])
        rot_to_quat(out[68 + 9 * i:77 + 9 * i], out[52 + 4 * i:56 + 4 * i])
    _noisy(y[78:90], s_dom_d, z[54:66], out[104:116])
