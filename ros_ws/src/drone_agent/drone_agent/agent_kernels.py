"""Numba kernel of one drone-agent step (``control.backend: compiled``; pure, no ROS).

A scalar twin of :func:`drone_agent.agent_control.step`, written operation for operation
after its reference functions so that each part can be read against its original:

===========================  ================================================================
here                         reference
===========================  ================================================================
:func:`_kf_step`             ``drone_agent.link_kf.step`` (eqs. 26, 28; Lemma-4 predict and
                             Joseph update) and ``link_kf._estimate``
:func:`_amfc_step`           ``payload_common.amfc.step_values`` (Lemma-1, projection, hold)
:func:`_differentiate`       ``agent_control._differentiate`` (Levant: ``levant.update``)
:func:`_weight_step`         ``agent_control.weight_step``
:func:`_take_over_mass`      ``agent_control.take_over_mass``
:func:`_scale_to_fit`        ``payload_common.rotors._scale_to_fit`` (``allocate`` inlined)
:func:`agent_step`           ``agent_control.step`` (steps 1-10 of its module doc)
===========================  ================================================================

The reference forms stay the documented ones (the docs cite them); this is the fast path
that :mod:`drone_agent.agent_compiled` calls, held equal to them by
``test/test_agent_compiled.py`` (random inputs and configurations, chained steps, whole
flights). Values agree to round-off, not bit for bit: where the reference lets numpy
evaluate a dot or matrix-vector product (BLAS, which may fuse multiply-adds), this kernel
sums in the written order.

Compiled ahead of time by the set-up (:mod:`drone_agent.build_agent_kernels`, numba.pycc,
extension module ``drone_agent_kernels``); where that module is missing or stale, the same
function runs just in time (``@njit(cache=True)``, cached in ``NUMBA_CACHE_DIR``). The
kernel never raises: the wrapper checks ``dt`` and the inputs are validated
:class:`~drone_agent.agent_control.AgentInputs`, as for the reference. Layouts:
:mod:`drone_agent.agent_kernel_abi`.
"""
import math

from numba import njit

from drone_agent.agent_kernel_abi import (
    C_AMFC3, C_AMFC4A, C_AMFC4R, C_FF3, C_FF4A, C_FF4R, C_INPUT_VAR, C_K_Q,
    C_LINK_LENGTH, C_MEAS_VAR, C_P_DD0, C_RHO, C_ROT_FMAX, C_ROT_INV, C_ROT_ON, C_SKEW_RHO,
    C_UPAR, C_W_G, C_W_INERTIA, C_W_NORM, C_W_ON, C_W_TAU, C_W_TM, C_W_TURN, N_CFG, N_OUT,
    N_STATE, O_DQ, O_MASS, O_PHI_D, O_Q, O_SAT, O_THRUST, O_TORQUE, O_U, S_AMFC3, S_AMFC4A,
    S_AMFC4R, S_FF3, S_FF4A, S_FF4R, S_KF, S_W, THRUST_EPS)
from drone_agent.agent_kernel_abi import FLAT_IMU, FLAT_N, FLAT_RADIO, FLAT_REL

_LAMBDA_TOL = 1e-9          # payload_common.rotors._LAMBDA_TOL
_TAKE_OVER_MIN_TILT = 0.05  # agent_control.TAKE_OVER_MIN_TILT


@njit(cache=True)
def _clip1(v):
    """``max(-1.0, min(1.0, v))`` as Python evaluates it."""
    m = v if v < 1.0 else 1.0
    return m if m > -1.0 else -1.0


@njit(cache=True)
def _kf_step(c, s, ns, rel_pos, rel_acc, R, w, dw, dt, qe, dqe):
    """Link observer; writes the next KF state into ``ns`` and the estimate (unit ``q``,
    tangent ``dq``) into ``qe``, ``dqe``."""
    ll = c[C_LINK_LENGTH]
    r0, r1, r2 = c[C_RHO], c[C_RHO + 1], c[C_RHO + 2]
    # eq. (26): (R_o rho - (p_i - p_o)) / l
    y0 = (R[0, 0] * r0 + R[0, 1] * r1 + R[0, 2] * r2 - rel_pos[0]) / ll
    y1 = (R[1, 0] * r0 + R[1, 1] * r1 + R[1, 2] * r2 - rel_pos[1]) / ll
    y2 = (R[2, 0] * r0 + R[2, 1] * r1 + R[2, 2] * r2 - rel_pos[2]) / ll
    # eq. (28): (R_o (w (w.rho) - rho |w|^2 - rho^x dw) - (ddp_i - ddp_o)) / l
    a = w[0] * r0 + w[1] * r1 + w[2] * r2
    b = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    k = C_SKEW_RHO
    c0 = c[k] * dw[0] + c[k + 1] * dw[1] + c[k + 2] * dw[2]
    c1 = c[k + 3] * dw[0] + c[k + 4] * dw[1] + c[k + 5] * dw[2]
    c2 = c[k + 6] * dw[0] + c[k + 7] * dw[1] + c[k + 8] * dw[2]
    v0 = a * w[0] - b * r0 - c0
    v1 = a * w[1] - b * r1 - c1
    v2 = a * w[2] - b * r2 - c2
    u0 = (R[0, 0] * v0 + R[0, 1] * v1 + R[0, 2] * v2 - rel_acc[0]) / ll
    u1 = (R[1, 0] * v0 + R[1, 1] * v1 + R[1, 2] * v2 - rel_acc[1]) / ll
    u2 = (R[2, 0] * v0 + R[2, 1] * v1 + R[2, 2] * v2 - rel_acc[2]) / ll
    r = c[C_MEAS_VAR]
    o = S_KF
    if s[o + 12] == 0.0:                      # first measurement initialises
        ns[o], ns[o + 1], ns[o + 2] = y0, y1, y2
        ns[o + 3], ns[o + 4], ns[o + 5] = 0.0, 0.0, 0.0
        ns[o + 6], ns[o + 7], ns[o + 8] = r, 0.0, c[C_P_DD0]
    else:
        b0 = 0.5 * dt * dt
        p11, p12, p22 = s[o + 6], s[o + 7], s[o + 8]
        s_u = c[C_INPUT_VAR]
        p11 = p11 + 2.0 * dt * p12 + dt * dt * p22 + s_u * b0 * b0
        p12 = p12 + dt * p22 + s_u * b0 * dt
        p22 = p22 + s_u * dt * dt
        sv = p11 + r
        k0 = p11 / sv
        k1 = p12 / sv
        ys = (y0, y1, y2)
        for j in range(3):
            qj = s[o + j] + dt * s[o + 3 + j] + b0 * s[o + 9 + j]
            dqj = s[o + 3 + j] + dt * s[o + 9 + j]
            innov = ys[j] - qj
            ns[o + j] = qj + k0 * innov
            ns[o + 3 + j] = dqj + k1 * innov
        aa = 1.0 - k0
        ns[o + 6] = aa * aa * p11 + k0 * k0 * r
        ns[o + 7] = aa * (p12 - k1 * p11) + k0 * k1 * r
        ns[o + 8] = p22 - 2.0 * k1 * p12 + k1 * k1 * p11 + k1 * k1 * r
    ns[o + 9], ns[o + 10], ns[o + 11] = u0, u1, u2
    ns[o + 12] = 1.0
    q0, q1, q2 = ns[o], ns[o + 1], ns[o + 2]
    d0, d1, d2 = ns[o + 3], ns[o + 4], ns[o + 5]
    norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    if norm > 0.0:
        q0, q1, q2 = q0 / norm, q1 / norm, q2 / norm
    else:
        q0, q1, q2 = 0.0, 0.0, 1.0
    qd = q0 * d0 + q1 * d1 + q2 * d2
    qe[0], qe[1], qe[2] = q0, q1, q2
    dqe[0], dqe[1], dqe[2] = d0 - qd * q0, d1 - qd * q1, d2 - qd * q2


@njit(cache=True)
def _amfc_step(c, co, s, so, ns, x, xd, dxd, dt, u, hold, write_u):
    """Three-channel diagonal AMFC at config offset ``co``, state offset ``so`` (p, a, g, z
    blocks of 3): next state into ``ns[so:so+12]``, the output into ``u`` if ``write_u``.
    ``hold[j]``: keep channel ``j``'s ``a``, ``g``, ``z``."""
    b1 = c[co + 15]
    b2 = c[co + 16]
    for j in range(3):
        q = c[co + j]
        r = c[co + 3 + j]
        g1 = c[co + 6 + j]
        g2 = c[co + 9 + j]
        a_max = c[co + 12 + j]
        two_q = 2.0 * q
        m2q = -2.0 * q
        two_rq = 2.0 * r * q
        r4 = 0.25 * r
        e1 = math.exp(-b1 * g1 * dt)
        e2 = math.exp(-b2 * g2 * dt)
        p = s[so + j]
        a = s[so + 3 + j]
        g = s[so + 6 + j]
        z = s[so + 9 + j]
        xi = x[j]
        e = xd[j] - xi
        sig = e + z
        if write_u:
            u[j] = dxd[j] - a * xi - g - z + (1.0 + two_q / p + a) * sig - r4 * p * sig
        sq = math.sqrt(a * a + two_rq)
        if a >= 0.0:
            p_plus = (a + sq) / r
            p_minus = m2q / (a + sq)
        else:
            p_plus = two_q / (sq - a)
            p_minus = (a - sq) / r
        yv = (p - p_plus) / (p - p_minus) * math.exp(-2.0 * sq * dt)
        ns[so + j] = (p_plus - yv * p_minus) / (1.0 - yv)
        ps = -p * sig
        a_new = e2 * a + (1.0 - e2) * (ps * (xi - sig) / b2)
        if a_max == a_max and not a_new <= a_max:   # NaN: no projection (config None)
            a_new = a_max
        if hold[j]:
            ns[so + 3 + j], ns[so + 6 + j], ns[so + 9 + j] = a, g, z
        else:
            ns[so + 3 + j] = a_new
            ns[so + 6 + j] = e1 * g + (1.0 - e1) * (ps / b1)
            ns[so + 9 + j] = z + dt * e


@njit(cache=True)
def _differentiate(c, co, s, so, ns, f, dt, deriv):
    """Differentiator at config offset ``co`` (mode k1 k2 eps tau), state offset ``so``
    (z0 3, z1 3, initialized): next state into ``ns``, the derivative into ``deriv``."""
    mode = c[co]
    for j in range(7):
        ns[so + j] = s[so + j]
    deriv[0], deriv[1], deriv[2] = 0.0, 0.0, 0.0
    if mode == 0.0:
        return
    if s[so + 6] == 0.0:
        for j in range(3):
            ns[so + j] = f[j]
            ns[so + 3 + j] = 0.0
        ns[so + 6] = 1.0
        return
    if mode == 3.0:                                     # filtered
        decay = math.exp(-dt / c[co + 4])
        gain = (1.0 - decay) / dt
        for j in range(3):
            z = s[so + j]
            deriv[j] = (f[j] - z) * gain
            ns[so + j] = f[j] + decay * (z - f[j])
        return
    k1, inv_eps, k2dt = c[co + 1], 1.0 / c[co + 3], dt * c[co + 2]   # levant.update
    for j in range(3):
        z0j = s[so + j]
        z1j = s[so + 3 + j]
        sv = z0j - f[j]
        sat = _clip1(sv * inv_eps)
        v = z1j - k1 * math.sqrt(abs(sv)) * sat
        deriv[j] = v
        ns[so + j] = z0j + dt * v
        ns[so + 3 + j] = z1j - k2dt * sat


@njit(cache=True)
def _weight_step(c, ns, q, Rd, acc, dt):
    """``weight_step`` on ``ns[S_W:]`` (already the previous weight state)."""
    o = S_W
    r20, r21, r22 = Rd[0, 2], Rd[1, 2], Rd[2, 2]
    qr = q[0] * r20 + q[1] * r21 + q[2] * r22
    g0, g1, g2 = q[0] * qr - r20, q[1] * qr - r21, q[2] * qr - r22
    e0, e1, e2 = acc[0] - 0.0, acc[1] - 0.0, acc[2] - c[C_W_G]
    qe = q[0] * e0 + q[1] * e1 + q[2] * e2
    p0, p1, p2 = e0 - qe * q[0], e1 - qe * q[1], e2 - qe * q[2]
    cf = ns[o + 9]
    known = ns[o + 7]
    pp = p0 * p0 + p1 * p1 + p2 * p2
    pg = p0 * g0 + p1 * g1 + p2 * g2
    gg = g0 * g0 + g1 * g1 + g2 * g2
    lam = math.exp(-dt / c[C_W_TAU])
    s_pp = lam * ns[o] + pp
    s_pg = lam * ns[o + 1] + cf * pg
    s_gg = lam * ns[o + 2] + cf * cf * gg
    s_py = lam * ns[o + 3] + known * pg
    s_gy = lam * ns[o + 4] + cf * known * gg
    mass, thrust0 = ns[o + 5], ns[o + 6]
    det = s_pp * s_gg - s_pg * s_pg
    if s_gg > 1e-300 and det > 1e-9 * s_pp * s_gg:
        mass = (s_py * s_gg - s_pg * s_gy) / det
        thrust0 = (s_pg * s_py - s_pp * s_gy) / det
    elif s_pp > 1e-12 and s_gg <= 1e-9 * s_pp:
        mass = s_py / s_pp
    ns[o], ns[o + 1], ns[o + 2], ns[o + 3], ns[o + 4] = s_pp, s_pg, s_gg, s_py, s_gy
    ns[o + 5] = mass if not 0.0 > mass else 0.0
    ns[o + 6] = thrust0
    ns[o + 11] = 0.0      # weight_step returns a state with joining=False


@njit(cache=True)
def _take_over_mass(u, a, Rd, gravity):
    b0, b1, b2 = -Rd[0, 2], -Rd[1, 2], -Rd[2, 2]
    bu = b0 * u[0] + b1 * u[1] + b2 * u[2]
    ba = b0 * a[0] + b1 * a[1] + b2 * a[2]
    pu0, pu1, pu2 = u[0] - bu * b0, u[1] - bu * b1, u[2] - bu * b2
    pa0, pa1, pa2 = a[0] - ba * b0, a[1] - ba * b1, a[2] - ba * b2
    den = pa0 * pa0 + pa1 * pa1 + pa2 * pa2
    if den < (_TAKE_OVER_MIN_TILT * gravity) ** 2:
        return 0.0
    m = -(pu0 * pa0 + pu1 * pa1 + pu2 * pa2) / den
    return m if m > 0.0 else 0.0                     # max(0.0, m)


@njit(cache=True)
def _scale_to_fit(base, delta, f_max):
    lam = 1.0
    for j in range(4):
        b = base[j]
        d = delta[j]
        if d > 0.0:
            room = f_max - b
            if room < lam * d:
                lam = (room if not 0.0 > room else 0.0) / d
        elif d < 0.0:
            if b < -lam * d:
                lam = (b if not 0.0 > b else 0.0) / -d
    return 1.0 if lam > 1.0 - _LAMBDA_TOL else lam


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def agent_step(c, s, rel_pos, rel_acc, Ro, wo, dwo, Rd, omega, q_des_in, dq_des, force_des,
               acc_o, has_acc, dt, ns, out):
    """One step of ``agent_control.step``: the next state into ``ns`` (N_STATE), the outputs
    into ``out`` (N_OUT). ``acc_o`` is read only when ``has_acc``."""
    for j in range(N_STATE):
        ns[j] = s[j]
    q = out[O_Q:O_Q + 3]
    dq = out[O_DQ:O_DQ + 3]
    _kf_step(c, s, ns, rel_pos, rel_acc, Ro, wo, dwo, dt, q, dq)
    nd = math.sqrt(q_des_in[0] * q_des_in[0] + q_des_in[1] * q_des_in[1]
                   + q_des_in[2] * q_des_in[2])
    qd = (q_des_in[0] / nd, q_des_in[1] / nd, q_des_in[2] / nd)
    k_q = c[C_K_Q]

    # link loop (Prop.-4) + AMFC-3 -> u_perp (errata 5)
    w0 = dq_des[0] + k_q * (qd[0] - q[0])
    w1 = dq_des[1] + k_q * (qd[1] - q[1])
    w2 = dq_des[2] + k_q * (qd[2] - q[2])
    qw = q[0] * w0 + q[1] * w1 + q[2] * w2
    dq_ref = (w0 - qw * q[0], w1 - qw * q[1], w2 - qw * q[2])
    ddq_ref = [0.0, 0.0, 0.0]
    if c[C_FF3] == 1.0:                                 # analytic
        a0 = k_q * (dq_des[0] - dq[0])
        a1 = k_q * (dq_des[1] - dq[1])
        a2 = k_q * (dq_des[2] - dq[2])
        dwv = dq[0] * w0 + dq[1] * w1 + dq[2] * w2
        qa = q[0] * a0 + q[1] * a1 + q[2] * a2
        ddq_ref[0] = a0 - qa * q[0] - qw * dq[0] - dwv * q[0]
        ddq_ref[1] = a1 - qa * q[1] - qw * dq[1] - dwv * q[1]
        ddq_ref[2] = a2 - qa * q[2] - qw * dq[2] - dwv * q[2]
        for j in range(7):
            ns[S_FF3 + j] = s[S_FF3 + j]
    else:
        _differentiate(c, C_FF3, s, S_FF3, ns, dq_ref, dt, ddq_ref)
    no_hold = (False, False, False)
    n_i = [0.0, 0.0, 0.0]
    _amfc_step(c, C_AMFC3, s, S_AMFC3, ns, dq, dq_ref, ddq_ref, dt, n_i, no_hold, True)
    cq = q[0] * n_i[0] + q[1] * n_i[1] + q[2] * n_i[2]
    up0, up1, up2 = cq * q[0] - n_i[0], cq * q[1] - n_i[1], cq * q[2] - n_i[2]
    w_on = c[C_W_ON] != 0.0
    if w_on and c[C_W_NORM] > 0.0 and s[S_W + 5] > 0.0:    # step 9
        scale = s[S_W + 5] / c[C_W_NORM]
        up0, up1, up2 = scale * up0, scale * up1, scale * up2
    mode = c[C_UPAR]
    fd = force_des
    if mode == 2.0:                                       # desired
        mf = -fd
        pa0, pa1, pa2 = mf * qd[0], mf * qd[1], mf * qd[2]
    elif mode == 1.0:                                     # along_link
        mf = -fd
        pa0, pa1, pa2 = mf * q[0], mf * q[1], mf * q[2]
    else:                                                 # projected
        qq = q[0] * qd[0] + q[1] * qd[1] + q[2] * qd[2]
        mf = -fd * (qq if not 0.0 > qq else 0.0)
        pa0, pa1, pa2 = mf * q[0], mf * q[1], mf * q[2]
    u = [pa0 + up0, pa1 + up1, pa2 + up2]
    m_hat = 0.0
    if w_on:                                              # step 8
        ao0, ao1, ao2 = 0.0, 0.0, 0.0
        if has_acc:
            accd = (rel_acc[0] + acc_o[0], rel_acc[1] + acc_o[1], rel_acc[2] + acc_o[2])
            _weight_step(c, ns, q, Rd, accd, dt)
            if c[C_W_INERTIA] != 0.0:
                ao0, ao1, ao2 = acc_o[0], acc_o[1], acc_o[2]
        m_hat = ns[S_W + 5]
        if c[C_W_TURN] != 0.0:                            # step 10: rigid_turn_acceleration
            ll = c[C_LINK_LENGTH]
            r0, r1, r2 = c[C_RHO], c[C_RHO + 1], c[C_RHO + 2]
            rr0 = Ro[0, 0] * r0 + Ro[0, 1] * r1 + Ro[0, 2] * r2 - ll * q[0]
            rr1 = Ro[1, 0] * r0 + Ro[1, 1] * r1 + Ro[1, 2] * r2 - ll * q[1]
            rr2 = Ro[2, 0] * r0 + Ro[2, 1] * r1 + Ro[2, 2] * r2 - ll * q[2]
            ww0 = Ro[0, 0] * wo[0] + Ro[0, 1] * wo[1] + Ro[0, 2] * wo[2]
            ww1 = Ro[1, 0] * wo[0] + Ro[1, 1] * wo[1] + Ro[1, 2] * wo[2]
            ww2 = Ro[2, 0] * wo[0] + Ro[2, 1] * wo[1] + Ro[2, 2] * wo[2]
            dd0 = Ro[0, 0] * dwo[0] + Ro[0, 1] * dwo[1] + Ro[0, 2] * dwo[2]
            dd1 = Ro[1, 0] * dwo[0] + Ro[1, 1] * dwo[1] + Ro[1, 2] * dwo[2]
            dd2 = Ro[2, 0] * dwo[0] + Ro[2, 1] * dwo[1] + Ro[2, 2] * dwo[2]
            t0, t1, t2 = _cross(dd0, dd1, dd2, rr0, rr1, rr2)
            x0, x1, x2 = _cross(ww0, ww1, ww2, rr0, rr1, rr2)
            c0, c1, c2 = _cross(ww0, ww1, ww2, x0, x1, x2)
            ao0, ao1, ao2 = ao0 + (t0 + c0), ao1 + (t1 + c1), ao2 + (t2 + c2)
        a_w = (ao0, ao1, ao2 - c[C_W_G])
        if s[S_W + 11] != 0.0:                            # joining: the first step
            m_hat = _take_over_mass(u, a_w, Rd, c[C_W_G])
            ns[S_W + 5] = m_hat
        u[0] = u[0] + m_hat * a_w[0]
        u[1] = u[1] + m_hat * a_w[1]
        u[2] = u[2] + m_hat * a_w[2]

    # eq. (5) -> AMFC-4 (errata 8): angles, then rates with the angle output as reference
    thrust = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    phi_d = [0.0, 0.0, 0.0]
    if not thrust < THRUST_EPS:
        phi_d[0] = math.asin(_clip1(u[1] / thrust))
        phi_d[1] = math.atan2(-u[0], -u[2])
    r20 = Rd[2, 0]
    theta = -math.asin(_clip1(r20)) if r20 == r20 else math.nan
    phi = (math.atan2(Rd[2, 1], Rd[2, 2]), theta, math.atan2(Rd[1, 0], Rd[0, 0]))
    dphi_d = [0.0, 0.0, 0.0]
    _differentiate(c, C_FF4A, s, S_FF4A, ns, phi_d, dt, dphi_d)
    omega_ref = [0.0, 0.0, 0.0]
    _amfc_step(c, C_AMFC4A, s, S_AMFC4A, ns, phi, phi_d, dphi_d, dt, omega_ref, no_hold, True)
    domega_ref = [0.0, 0.0, 0.0]
    _differentiate(c, C_FF4R, s, S_FF4R, ns, omega_ref, dt, domega_ref)
    tau = out[O_TORQUE:O_TORQUE + 3]
    _amfc_step(c, C_AMFC4R, s, S_AMFC4R, ns, omega, omega_ref, domega_ref, dt, tau, no_hold,
               True)
    for j in range(4):
        out[O_SAT + j] = 0.0
    if c[C_ROT_ON] != 0.0:                    # step 7: rotors.allocate, inlined
        f_max = c[C_ROT_FMAX]
        t_req = thrust
        tx, ty, tz = tau[0], tau[1], tau[2]
        t_c = t_req if not 0.0 > t_req else 0.0        # min(max(t_req, 0), 4 f_max)
        if 4.0 * f_max < t_c:
            t_c = 4.0 * f_max
        k = C_ROT_INV
        base = [0.0, 0.0, 0.0, 0.0]
        d_rp = [0.0, 0.0, 0.0, 0.0]
        d_y = [0.0, 0.0, 0.0, 0.0]
        for j in range(4):
            base[j] = t_c * c[k + j]
            d_rp[j] = tx * c[k + 4 + j] + ty * c[k + 8 + j]
        lam_rp = _scale_to_fit(base, d_rp, f_max)
        for j in range(4):
            base[j] = base[j] + lam_rp * d_rp[j]
            d_y[j] = tz * c[k + 12 + j]
        lam_y = _scale_to_fit(base, d_y, f_max)
        rp_cut = lam_rp < 1.0
        sat = (t_c != t_req, rp_cut and tx != 0.0, rp_cut and ty != 0.0,
               lam_y < 1.0 and tz != 0.0)
        if sat[0] or sat[1] or sat[2] or sat[3]:
            a_tau = (lam_rp * tx, lam_rp * ty, lam_y * tz)
            hold_rate = [False, False, False]
            hold_ang = [False, False, False]
            any_rate = False
            any_ang = False
            for j in range(3):
                cut = tau[j] - a_tau[j]
                hold_rate[j] = sat[j + 1] and (omega_ref[j] - omega[j]) * cut > 0.0
                hold_ang[j] = sat[j + 1] and (phi_d[j] - phi[j]) * cut > 0.0
                any_rate = any_rate or hold_rate[j]
                any_ang = any_ang or hold_ang[j]
            dummy = [0.0, 0.0, 0.0]
            if any_rate:
                _amfc_step(c, C_AMFC4R, s, S_AMFC4R, ns, omega, omega_ref, domega_ref, dt,
                           dummy, hold_rate, False)
            if any_ang:
                _amfc_step(c, C_AMFC4A, s, S_AMFC4A, ns, phi, phi_d, dphi_d, dt, dummy,
                           hold_ang, False)
            if sat[0] or sat[1] or sat[2]:
                _amfc_step(c, C_AMFC3, s, S_AMFC3, ns, dq, dq_ref, ddq_ref, dt, dummy,
                           (True, True, True), False)
            thrust = t_c
            tau[0], tau[1], tau[2] = a_tau[0], a_tau[1], a_tau[2]
        for j in range(4):
            out[O_SAT + j] = 1.0 if sat[j] else 0.0

    if w_on:                                  # weight_command
        o = S_W
        tm = c[C_W_TM]
        decay = math.exp(-dt / tm) if tm > 0.0 else 0.0
        mean_w = tm / dt * (1.0 - decay) if tm > 0.0 else 0.0
        f0 = ns[o + 8]
        ns[o + 7] = thrust + mean_w * (f0 - thrust)
        ns[o + 8] = thrust + decay * (f0 - thrust)
        ns[o + 9] = mean_w * ns[o + 10]
        ns[o + 10] = decay * ns[o + 10]
        ns[o + 11] = 0.0                      # a new WeightState: joining False
    out[O_THRUST] = thrust
    out[O_U], out[O_U + 1], out[O_U + 2] = u[0], u[1], u[2]
    out[O_PHI_D], out[O_PHI_D + 1], out[O_PHI_D + 2] = phi_d[0], phi_d[1], phi_d[2]
    out[O_MASS] = ns[S_W + 5]


@njit(cache=True)
def _quat_to_rot(qv, R):
    """``payload_common.so3.quat_to_rot_single`` of ``qv = [x, y, z, w]`` into ``R`` (the
    same operations in the same order); False (``R`` untouched) for a zero quaternion,
    which the reference turns into a NaN matrix."""
    x, y, z, w = qv[0], qv[1], qv[2], qv[3]
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0.0:
        return False
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - z * w)
    R[0, 2] = 2 * (x * z + y * w)
    R[1, 0] = 2 * (x * y + z * w)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - x * w)
    R[2, 0] = 2 * (x * z - y * w)
    R[2, 1] = 2 * (y * z + x * w)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    return True


@njit(cache=True)
def _finite1(a):
    for v in a:
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def _finite2(a):
    for i in range(a.shape[0]):
        if not _finite1(a[i]):
            return False
    return True


@njit(cache=True)
def _rows3(a, n):
    return a.shape[0] == n and a.shape[1] == 3


@njit(cache=True)
def agents_step(c, s, rel_pos, rel_acc, quat_d, omega, Ro, wo, dwo, q_des, dq_des, force_des,
                acc_o, has_acc, dt, Rd, ns, out):
    """:func:`agent_step` of every drone ``i`` (row ``i`` of each stacked argument; ``Ro``,
    ``wo``, ``dwo``, ``acc_o`` shared) in one call, the in-process flight's fast path.

    The drone's attitude comes as its IMU quaternion ``quat_d[i]``, turned into ``Rd[i]``
    as the reference's ``so3.quat_to_rot`` does. Before any step, every input is checked as
    ``agent_control.AgentInputs`` checks it (every element finite, ``force_des`` finite and
    >= 0, ``q_des`` non-zero); returns 0 when all passed and the steps ran, else ``i + 1``
    for the first drone whose inputs fail (no step ran: the caller builds the reference
    inputs, which raise the reference's error). Returns -1 (nothing read) where an array
    does not have its shape: the ahead-of-time module does not check bounds.
    """
    n = c.shape[0]
    if not (c.shape[1] == N_CFG and s.shape[0] == n and s.shape[1] == N_STATE
            and ns.shape[0] == n and ns.shape[1] == N_STATE and out.shape[0] == n
            and out.shape[1] == N_OUT and Rd.shape[0] == n and Rd.shape[1] == 3
            and Rd.shape[2] == 3 and quat_d.shape[0] == n and quat_d.shape[1] == 4
            and force_des.shape[0] == n and Ro.shape[0] == 3 and Ro.shape[1] == 3
            and wo.shape[0] == 3 and dwo.shape[0] == 3 and acc_o.shape[0] == 3):
        return -1
    if not (_rows3(rel_pos, n) and _rows3(rel_acc, n) and _rows3(omega, n)
            and _rows3(q_des, n) and _rows3(dq_des, n)):
        return -1
    if not (_finite2(Ro) and _finite1(wo) and _finite1(dwo)):
        return 1
    if has_acc and not _finite1(acc_o):
        return 1
    for i in range(n):
        if not _quat_to_rot(quat_d[i], Rd[i]):
            return i + 1
        f = force_des[i]
        q0, q1, q2 = q_des[i, 0], q_des[i, 1], q_des[i, 2]
        if not (_finite1(rel_pos[i]) and _finite1(rel_acc[i]) and _finite2(Rd[i])
                and _finite1(omega[i]) and _finite1(q_des[i]) and _finite1(dq_des[i])
                and math.isfinite(f) and f >= 0.0 and q0 * q0 + q1 * q1 + q2 * q2 > 0.0):
            return i + 1
    for i in range(n):
        agent_step(c[i], s[i], rel_pos[i], rel_acc[i], Ro, wo, dwo, Rd[i], omega[i],
                   q_des[i], dq_des[i], force_des[i], acc_o, has_acc, dt, ns[i], out[i])
    return 0


@njit(cache=True)
def agent_step_flat(c, s, x, has_acc, dt, Rd, Ro, ns, out):
    """:func:`agent_step` of one drone from its inputs back to back in ``x`` (the lockstep
    node's fast path, ``agent_compiled.FlatStep``; the layout ``FLAT_*`` of
    ``agent_kernel_abi``): the relative measurement (6), the IMU's quaternion and body rates
    (7), the radio (``agent_io.RADIO_FLAT``: 23). Both quaternions become ``Rd`` and ``Ro``
    as the reference's ``so3.quat_to_rot`` turns them; every input is checked as
    ``agent_control.AgentInputs`` checks it. Returns 0 when the step ran, 1 when an input
    fails (nothing written to ``ns``: the caller builds the reference inputs, which raise
    the reference's error) and -1 (nothing read) where an array does not have its shape.
    """
    if not (c.shape[0] == N_CFG and s.shape[0] == N_STATE and x.shape[0] == FLAT_N
            and ns.shape[0] == N_STATE and out.shape[0] == N_OUT and Rd.shape[0] == 3
            and Rd.shape[1] == 3 and Ro.shape[0] == 3 and Ro.shape[1] == 3):
        return -1
    b, d = FLAT_REL, FLAT_IMU
    r = FLAT_RADIO   # RADIO_FLAT: quat 0, velocity 4, acc 7, w 10, dw 13, q_des 16,
    #                  dq_des 19, force 22 (the velocity is neither checked nor used)
    if not (_quat_to_rot(x[d:d + 4], Rd) and _quat_to_rot(x[r:r + 4], Ro)):
        return 1
    f = x[r + 22]
    q0, q1, q2 = x[r + 16], x[r + 17], x[r + 18]
    if not (_finite1(x[b:b + 6]) and _finite2(Rd) and _finite1(x[d + 4:d + 7])
            and _finite2(Ro) and _finite1(x[r + 7:r + 22]) and math.isfinite(f) and f >= 0.0
            and q0 * q0 + q1 * q1 + q2 * q2 > 0.0):
        return 1
    agent_step(c, s, x[b:b + 3], x[b + 3:b + 6], Ro, x[r + 10:r + 13], x[r + 13:r + 16], Rd,
               x[d + 4:d + 7], x[r + 16:r + 19], x[r + 19:r + 22], f, x[r + 7:r + 10],
               has_acc, dt, ns, out)
    return 0
