"""Numba kernel of one payload-controller step (``control.backend: compiled``; pure, no ROS).

:func:`step` is one call of ``payload_controller.payload_control.step`` for the ``paper``
and ``tracking`` controllers (the baseline has its reference form only), written
operation for operation after the reference functions it fuses, so that each line can be
read against its original:

========================  =====================================================
here                      reference
========================  =====================================================
:func:`_reference`        ``payload_common.reference.sample`` (with ``_sinusoids``,
                          ``smoothstep``, ``smoothstep_c4``)
:func:`step` (top)        ``payload_common.so3.quat_to_rot_single``,
                          ``rot_to_euler_zyx_values``, ``euler_rates_matrix``, the P loops
                          and the analytic ``dx_d`` of ``payload_control.step``
:func:`_levant`           ``payload_common.levant.init`` + ``update``
:func:`_amfc`             ``payload_common.amfc.step_values`` (with the ``a_hat_max``
                          projection; no ``hold``: the controller holds nothing)
:func:`_pinv`             ``payload_controller.pinv.solve`` (``formation_k`` for
                          ``formation_mode='paper'``, ``_separation_k`` for ``'exact'``)
                          and ``_directions``
:func:`_separation_k`     ``payload_controller.pinv._separation_k``
:func:`step` (bottom)     the non-finite check and ``payload_control.link_rate_update``
========================  =====================================================

The reference forms stay the documented ones (the docs cite them); this is the fused fast
path that :mod:`payload_controller.control_compiled` calls, held equal to them by
``test/test_control_compiled.py`` (random configurations and inputs, chained runs) and
``tests/test_control_compiled_flight.py`` (whole flights). The reference does its 3-vector
arithmetic on Python floats, so the same scalar expressions in the same order give the same
numbers here; where it uses numpy products (``W(Phi) omega``, ``a_body_pinv @ rhs``,
``mu^o R_o^T``, ``einsum``) the kernel sums in the written order and may differ by an ulp.

Compiled ahead of time by the set-up (:mod:`payload_controller.build_control_kernels`,
numba.pycc, into the extension module ``payload_controller_kernels``: flights import
neither numba nor a compiler); where that module is missing or was built from another
version of this file, the same function runs just in time, ``@njit(cache=True)``, its
machine code kept in ``NUMBA_CACHE_DIR``. The kernel never raises: a status code
(:mod:`payload_controller.control_kernel_abi`, which also has the layouts) tells the caller
where the reference must decide (the PINV's non-finite set-points; the cases where the
reference's Python float arithmetic raises), and the caller then runs the reference step.
"""
import math

from numba import njit
import numpy as np

from payload_controller.control_kernel_abi import (
    AMFC_B1, AMFC_B2, AMFC_G1, AMFC_G2, AMFC_HAS_MAX, AMFC_MAX, AMFC_Q, AMFC_R, C_AMFC1,
    C_AMFC2, C_APINV, C_ATT_T, C_BLEND, C_CA, C_CV, C_EULER, C_EXACT, C_GRAVITY,
    C_H, C_HAS_KZ, C_HOLD, C_J, C_KA, C_KP, C_KZ, C_LEPS, C_LEVANT, C_LINK_FF, C_LINK_TAU,
    C_LK1, C_LK2, C_MASS, C_NTERMS, C_OFFSET, C_ORDER, C_QNOM, C_TERMS, NONFINITE,
    O_ACC, O_ACCEL_DES, O_DQ, O_EULER, O_EULER_ACC, O_EULER_DES, O_EULER_RATE, O_FORCE, O_K,
    O_MU, O_OMEGA_DES, O_POS, O_Q, O_SHAPED, O_VEL, O_VEL_DES, OK, REFERENCE, S_AMFC1,
    S_AMFC2, S_DQ, S_HAS_LEVANT, S_HAS_QPREV, S_LZ0, S_LZ1, S_QPREV, layout_stamp)

_JIT = dict(cache=True, nogil=True, error_model='numpy')
_MIN_FORCE = 1e-9      # pinv._MIN_FORCE (test_control_compiled checks)

# The layout (control_kernel_abi) these kernels are written for. numba's cache of
# just-in-time kernels is invalidated by a change of this file only, not of the constants
# imported above: a new layout must change this file too, so the import refuses another.
LAYOUT_STAMP = 0x10f0de2300b5
if layout_stamp() != LAYOUT_STAMP:
    raise ImportError(f'control_kernel_abi has layout {layout_stamp():#x}, control_kernels.py '
                      f'was written for {LAYOUT_STAMP:#x}: check the kernels against the new '
                      'layout, then update LAYOUT_STAMP')


@njit(**_JIT)
def _sinusoids(cf, tau, pos, vel, acc):
    """``reference._sinusoids`` into ``pos``, ``vel``, ``acc`` (3,); False where the
    reference's ``math.sin`` would raise (an infinite argument)."""
    for j in range(3):
        pos[j] = cf[C_OFFSET + j]
        vel[j] = 0.0
        acc[j] = 0.0
    for n in range(int(cf[C_NTERMS])):
        b = C_TERMS + 4 * n
        j = int(cf[b])
        a = cf[b + 1]
        w = cf[b + 2]
        arg = w * tau + cf[b + 3]
        if math.isinf(arg):
            return False
        s = math.sin(arg)
        c = math.cos(arg)
        pos[j] += a * s
        vel[j] += a * w * c
        acc[j] -= a * w * w * s
    return True


@njit(**_JIT)
def _blend(order, x):
    """``reference.smoothstep`` (``order`` 2) or ``smoothstep_c4`` (4): ``(s, s', s'')``."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    if order == 2.0:
        x2 = x * x
        return (x2 * x * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * ((1.0 - x) * (1.0 - x)),
                60.0 * x * (1.0 - x) * (1.0 - 2.0 * x))
    y = 1.0 - x
    x2 = x * x
    x3 = x2 * x
    yy = y * y
    return (x3 * x2 * (126.0 + x * (-420.0 + x * (540.0 + x * (-315.0 + 70.0 * x)))),
            630.0 * x2 * x2 * (yy * yy), 2520.0 * x3 * y * y * y * (1.0 - 2.0 * x))


@njit(**_JIT)
def _reference(cf, t, out):
    """``reference.sample`` at ``t`` into ``out`` (``O_POS`` .. ``O_SHAPED``); False where
    the reference raises."""
    pos = out[O_POS:O_POS + 3]
    vel = out[O_VEL:O_VEL + 3]
    acc = out[O_ACC:O_ACC + 3]
    tau = t - cf[C_HOLD]
    blend_time = cf[C_BLEND]
    if tau < 0.0:
        if not _sinusoids(cf, 0.0, pos, vel, acc):
            return False
        for j in range(3):
            vel[j] = 0.0
            acc[j] = 0.0
    elif tau >= blend_time:
        if not _sinusoids(cf, tau, pos, vel, acc):
            return False
    else:
        p0 = np.empty(3)
        scratch = np.empty(6)
        if not _sinusoids(cf, 0.0, p0, scratch[0:3], scratch[3:6]):
            return False
        f = np.empty(3)
        df = np.empty(3)
        ddf = np.empty(3)
        if not _sinusoids(cf, tau, f, df, ddf):
            return False
        inv_t = 1.0 / blend_time
        s, ds, dds = _blend(cf[C_ORDER], tau * inv_t)
        ds *= inv_t
        dds *= inv_t * inv_t
        for j in range(3):
            pos[j] = p0[j] + s * (f[j] - p0[j])
            vel[j] = ds * (f[j] - p0[j]) + s * df[j]
            acc[j] = dds * (f[j] - p0[j]) + 2.0 * ds * df[j] + s * ddf[j]
    att_t = cf[C_ATT_T]
    if att_t > 0.0 and t < att_t:
        inv_a = 1.0 / att_t
        s, ds, dds = _blend(cf[C_ORDER], t * inv_a)
        rate = ds * inv_a
        accel = dds * inv_a * inv_a
        for j in range(3):
            e = cf[C_EULER + j]
            out[O_EULER_DES + j] = s * e
            out[O_EULER_RATE + j] = rate * e
            out[O_EULER_ACC + j] = accel * e
        out[O_SHAPED] = 1.0
    else:
        for j in range(3):
            out[O_EULER_DES + j] = cf[C_EULER + j]
            out[O_EULER_RATE + j] = 0.0
            out[O_EULER_ACC + j] = 0.0
        out[O_SHAPED] = 0.0
    return True


@njit(**_JIT)
def _levant(cf, state, signal, dt, z_out, deriv):
    """``levant.update`` of the 6 channels of ``signal`` (``levant.init`` on it first when
    ``state`` holds no differentiator): the next ``z0, z1`` into ``z_out`` (12,), the
    derivative into ``deriv`` (6,)."""
    k1 = cf[C_LK1]
    inv_eps = 1.0 / cf[C_LEPS]
    k2dt = dt * cf[C_LK2]
    started = state[S_HAS_LEVANT] != 0.0
    for j in range(6):
        if started:
            z0j = state[S_LZ0 + j]
            z1j = state[S_LZ1 + j]
        else:
            z0j = signal[j]
            z1j = 0.0
        s = z0j - signal[j]
        sat = s * inv_eps
        sat = sat if sat < 1.0 else 1.0          # min(1.0, .) as Python's (NaN: 1.0)
        sat = sat if sat > -1.0 else -1.0        # max(-1.0, .)
        v = z1j - k1 * math.sqrt(abs(s)) * sat
        deriv[j] = v
        z_out[j] = z0j + dt * v
        z_out[6 + j] = z1j - k2dt * sat


@njit(**_JIT)
def _amfc(cf, base, state, xs, xds, dxds, dt, state_out, u):
    """``amfc.step_values`` of the 3-channel AMFC whose gains start at ``cf[base]``: its state
    ``p, a_hat, g_hat, zeta`` (12,) from ``state`` into ``state_out``, its output into ``u``
    (3,). False where the reference divides by zero (it raises ZeroDivisionError)."""
    b1 = cf[base + AMFC_B1]
    b2 = cf[base + AMFC_B2]
    bounded = cf[base + AMFC_HAS_MAX] != 0.0
    for j in range(3):
        q = cf[base + AMFC_Q + j]
        r = cf[base + AMFC_R + j]
        g1 = cf[base + AMFC_G1 + j]
        g2 = cf[base + AMFC_G2 + j]
        # AmfcConfig._constants
        two_q = 2.0 * q
        m2q = -2.0 * q
        two_rq = 2.0 * r * q
        r4 = 0.25 * r
        e1 = math.exp(-b1 * g1 * dt)
        c1 = 1.0 - e1
        e2 = math.exp(-b2 * g2 * dt)
        c2 = 1.0 - e2
        p = state[j]
        a = state[3 + j]
        g = state[6 + j]
        z = state[9 + j]
        xi = xs[j]
        e = xds[j] - xi
        sig = e + z
        if p == 0.0:
            return False
        u[j] = dxds[j] - a * xi - g - z + (1.0 + two_q / p + a) * sig - r4 * p * sig
        s = math.sqrt(a * a + two_rq)
        if a >= 0.0:
            if a + s == 0.0:
                return False
            p_plus = (a + s) / r
            p_minus = m2q / (a + s)
        else:
            if s - a == 0.0:
                return False
            p_plus = two_q / (s - a)
            p_minus = (a - s) / r
        if p - p_minus == 0.0:
            return False
        y = (p - p_plus) / (p - p_minus) * math.exp(-2.0 * s * dt)
        if 1.0 - y == 0.0:
            return False
        state_out[j] = (p_plus - y * p_minus) / (1.0 - y)
        ps = -p * sig
        state_out[6 + j] = e1 * g + c1 * (ps / b1)
        a_new = e2 * a + c2 * (ps * (xi - sig) / b2)
        if bounded:                              # projection: a if a <= hi else hi
            hi = cf[base + AMFC_MAX + j]
            a_new = a_new if a_new <= hi else hi
        state_out[3 + j] = a_new
        state_out[9 + j] = z + dt * e
    return True


@njit(**_JIT)
def _phi(k, s_a, s_b):
    return k / math.sqrt(k * k + s_a) + k / math.sqrt(k * k + s_b)


@njit(**_JIT)
def _separation_k(h, s_a, s_b):
    """``pinv._separation_k``: ``(k, ok)``; ``ok`` False where the reference divides by
    zero."""
    if s_a <= 0.0 or s_b <= 0.0:
        return 0.0, True
    k = h * math.sqrt(0.5 * (s_a + s_b) / (1.0 - h * h))
    if h >= 0.0:
        lo = 0.0
        hi = 2.0 * abs(k) + 1.0
    else:
        lo = -2.0 * abs(k) - 1.0
        hi = 0.0
    while _phi(hi, s_a, s_b) < 2.0 * h:
        hi *= 2.0
    while _phi(lo, s_a, s_b) > 2.0 * h:
        lo *= 2.0
    for _ in range(60):
        fa = k * k + s_a
        fb = k * k + s_b
        phi = k / math.sqrt(fa) + k / math.sqrt(fb) - 2.0 * h
        if phi > 0.0:
            hi = k
        else:
            lo = k
        da = fa * math.sqrt(fa)
        db = fb * math.sqrt(fb)
        if da == 0.0 or db == 0.0:
            return k, False
        dphi = s_a / da + s_b / db
        if dphi == 0.0:
            return k, False
        k_new = k - phi / dphi
        if not lo < k_new < hi:
            k_new = 0.5 * (lo + hi)
        if abs(k_new - k) <= 1e-14 * (1.0 + abs(k)):
            return k_new, True
        k = k_new
    return k, True


@njit(**_JIT)
def _square(v):
    """``v ** 2`` and False where Python's would raise OverflowError."""
    sq = v * v
    return sq, not (math.isinf(sq) and math.isfinite(v))


@njit(**_JIT)
def _pinv(cf, r, w0, w1, w2, accel, out):
    """``pinv.solve`` (default ``k``) into ``out`` (``O_MU``, ``O_FORCE``, ``O_Q``, ``O_K``);
    ``r`` (9,) is ``R_o`` row-major. Returns ``OK``, ``NONFINITE`` (the set-points the
    reference refuses) or ``REFERENCE``."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r[0], r[1], r[2], r[3], r[4], r[5], \
        r[6], r[7], r[8]
    a0, a1, a2, b0, b1, b2 = accel[0], accel[1], accel[2], accel[3], accel[4], accel[5]
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = cf[C_J], cf[C_J + 1], cf[C_J + 2], \
        cf[C_J + 3], cf[C_J + 4], cf[C_J + 5], cf[C_J + 6], cf[C_J + 7], cf[C_J + 8]
    m = cf[C_MASS]
    z2 = a2 - cf[C_GRAVITY]
    fx = m * (r00 * a0 + r10 * a1 + r20 * z2)
    fy = m * (r01 * a0 + r11 * a1 + r21 * z2)
    fz = m * (r02 * a0 + r12 * a1 + r22 * z2)
    jw0 = j00 * w0 + j01 * w1 + j02 * w2
    jw1 = j10 * w0 + j11 * w1 + j12 * w2
    jw2 = j20 * w0 + j21 * w1 + j22 * w2
    tx = j00 * b0 + j01 * b1 + j02 * b2 + (w1 * jw2 - w2 * jw1)
    ty = j10 * b0 + j11 * b1 + j12 * b2 + (w2 * jw0 - w0 * jw2)
    tz = j20 * b0 + j21 * b1 + j22 * b2 + (w0 * jw1 - w1 * jw0)
    h1 = cf[C_H]
    h2 = cf[C_H + 1]
    rhs = np.empty(10)
    rhs[0] = fx
    rhs[1] = fy
    rhs[2] = fz
    rhs[3] = tx
    rhs[4] = ty
    rhs[5] = tz
    rhs[6] = 0.0
    rhs[7] = 0.0
    if cf[C_EXACT] == 0.0:                       # formation_k (eq. 20, errata 3-4)
        s1 = 0.25 * fy * fy + 0.0625 * fz * fz
        s2 = 0.25 * fx * fx + 0.0625 * fz * fz
        k1 = h1 * math.sqrt(s1 / (1.0 - h1 * h1))
        k2 = h2 * math.sqrt(s2 / (1.0 - h2 * h2))
    else:                                        # erratum 6: a_body_pinv[:, :6] @ rhs[:6]
        mf = np.empty(12)
        for i in range(12):
            acc = 0.0
            for c in range(6):
                acc += cf[C_APINV + 10 * i + c] * rhs[c]
            mf[i] = acc
        sq = np.empty(12)
        for i in (1, 2, 4, 5, 6, 8, 9, 11):
            v, fine = _square(mf[i])
            if not fine:
                return REFERENCE
            sq[i] = v
        k1, ok1 = _separation_k(h1, sq[1] + sq[2], sq[4] + sq[5])
        k2, ok2 = _separation_k(h2, sq[6] + sq[8], sq[9] + sq[11])
        if not (ok1 and ok2):
            return REFERENCE
    rhs[8] = k1
    rhs[9] = k2
    out[O_K] = k1
    out[O_K + 1] = k2
    mu_b = np.empty(12)
    for i in range(12):
        acc = 0.0
        for c in range(10):
            acc += cf[C_APINV + 10 * i + c] * rhs[c]
        mu_b[i] = acc
    big = True                                   # _directions: force.min() > _MIN_FORCE
    for i in range(4):
        m0 = mu_b[3 * i]
        m1 = mu_b[3 * i + 1]
        m2 = mu_b[3 * i + 2]
        for j in range(3):                       # mu_world = mu^o R_o^T
            out[O_MU + 3 * i + j] = m0 * r[3 * j] + m1 * r[3 * j + 1] + m2 * r[3 * j + 2]
        u0 = out[O_MU + 3 * i]
        u1 = out[O_MU + 3 * i + 1]
        u2 = out[O_MU + 3 * i + 2]
        f = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        out[O_FORCE + i] = f
        if not f > _MIN_FORCE:
            big = False
    for i in range(4):
        f = out[O_FORCE + i]
        if big or f > _MIN_FORCE:
            for j in range(3):
                out[O_Q + 3 * i + j] = out[O_MU + 3 * i + j] / -f
        else:                                    # the nominal direction q_nominal R_o^T
            n0 = cf[C_QNOM + 3 * i]
            n1 = cf[C_QNOM + 3 * i + 1]
            n2 = cf[C_QNOM + 3 * i + 2]
            for j in range(3):
                out[O_Q + 3 * i + j] = n0 * r[3 * j] + n1 * r[3 * j + 1] + n2 * r[3 * j + 2]
    for i in range(4):                           # the step's non-finite check
        if not math.isfinite(out[O_FORCE + i]):
            return NONFINITE
    for n in range(12):
        if not math.isfinite(out[O_Q + n]):
            return NONFINITE
    return OK


@njit(**_JIT)
def step(cf, inp, t, dt, state, out):
    """One ``payload_control.step(cfg, state, inputs, t, dt)``.

    ``cf`` the packed configuration, ``inp`` (``N_INP``) the measurement, ``t`` [s] and the
    checked period ``dt`` [s], ``state`` (``N_STATE``) the state at the start of the step;
    writes the next state and the outputs into ``out`` (``N_BUF``; layouts in
    ``control_kernel_abi``). Returns ``OK``, or ``NONFINITE`` / ``REFERENCE``: the caller
    runs the reference step instead (which raises its error).
    """
    if not _reference(cf, t, out):
        return REFERENCE
    # so3.quat_to_rot_single
    x = inp[6]
    y = inp[7]
    z = inp[8]
    w = inp[9]
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0.0:
        return REFERENCE
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    r = np.empty(9)
    r[0] = 1 - 2 * (y * y + z * z)
    r[1] = 2 * (x * y - z * w)
    r[2] = 2 * (x * z + y * w)
    r[3] = 2 * (x * y + z * w)
    r[4] = 1 - 2 * (x * x + z * z)
    r[5] = 2 * (y * z - x * w)
    r[6] = 2 * (x * z - y * w)
    r[7] = 2 * (y * z + x * w)
    r[8] = 1 - 2 * (x * x + y * y)
    # so3.rot_to_euler_zyx_values
    r20 = r[6]
    if r20 == r20:
        theta = -math.asin(max(-1.0, min(1.0, r20)))
    else:
        theta = math.nan
    phi = math.atan2(r[7], r[8])
    out[O_EULER] = phi
    out[O_EULER + 1] = theta
    out[O_EULER + 2] = math.atan2(r[3], r[0])
    # Prop.-4 P loops
    k_p = cf[C_KP]
    k_a = cf[C_KA]
    c_v = cf[C_CV]
    k_z = cf[C_KZ]
    shaped = out[O_SHAPED] != 0.0
    for j in range(3):
        out[O_VEL_DES + j] = k_p * (out[O_POS + j] - inp[j]) + c_v * out[O_VEL + j]
        a = out[O_EULER_DES + j] - out[O_EULER + j]
        e_att = math.atan2(math.sin(a), math.cos(a))
        od = (k_z if j == 2 else k_a) * e_att
        if shaped:
            od = od + out[O_EULER_RATE + j]
        out[O_OMEGA_DES + j] = od
    w0 = inp[10]
    w1 = inp[11]
    w2 = inp[12]
    # dx_d (errata 9)
    dxd = np.empty(6)
    if cf[C_LEVANT] == 0.0:
        for j in range(3):
            dxd[j] = k_p * (out[O_VEL + j] - inp[3 + j]) + c_v * out[O_ACC + j]
        cph = math.cos(phi)                      # so3.euler_rates_matrix @ omega
        sph = math.sin(phi)
        ct = math.cos(theta)
        tt = math.tan(theta)
        rates0 = 1.0 * w0 + sph * tt * w1 + cph * tt * w2
        rates1 = 0.0 * w0 + cph * w1 + -sph * w2
        rates2 = 0.0 * w0 + sph / ct * w1 + cph / ct * w2
        dxd[3] = -k_a * rates0
        dxd[4] = -k_a * rates1
        dxd[5] = (-k_z if cf[C_HAS_KZ] != 0.0 else -k_a) * rates2
        if shaped:
            for j in range(3):
                gain = k_z if j == 2 else k_a
                dxd[3 + j] = dxd[3 + j] + gain * out[O_EULER_RATE + j] + out[O_EULER_ACC + j]
        for j in range(12):                      # the differentiator state passes through
            out[S_LZ0 + j] = state[S_LZ0 + j]
        out[S_HAS_LEVANT] = state[S_HAS_LEVANT]
    else:
        _levant(cf, state, out[O_VEL_DES:O_VEL_DES + 6], dt, out[S_LZ0:S_LZ0 + 12], dxd)
        out[S_HAS_LEVANT] = 1.0
    # AMFC-1 (velocity), AMFC-2 (angular rate)
    u = np.empty(6)
    if not _amfc(cf, C_AMFC1, state[S_AMFC1:S_AMFC1 + 12], inp[3:6],
                 out[O_VEL_DES:O_VEL_DES + 3], dxd[0:3], dt, out[S_AMFC1:S_AMFC1 + 12],
                 u[0:3]):
        return REFERENCE
    if not _amfc(cf, C_AMFC2, state[S_AMFC2:S_AMFC2 + 12], inp[10:13],
                 out[O_OMEGA_DES:O_OMEGA_DES + 3], dxd[3:6], dt, out[S_AMFC2:S_AMFC2 + 12],
                 u[3:6]):
        return REFERENCE
    c_a = cf[C_CA]
    for j in range(3):
        out[O_ACCEL_DES + j] = u[j] + c_a * out[O_ACC + j]
        out[O_ACCEL_DES + 3 + j] = u[3 + j]
    status = _pinv(cf, r, w0, w1, w2, out[O_ACCEL_DES:O_ACCEL_DES + 6], out)
    if status != OK:
        return status
    # payload_control.link_rate_update
    link_ff = cf[C_LINK_FF] != 0.0
    if link_ff and state[S_HAS_QPREV] != 0.0:
        tau = cf[C_LINK_TAU]
        gain = dt / (tau + dt)
        for i in range(4):
            d = np.empty(3)
            for j in range(3):
                n = 3 * i + j
                raw = (out[O_Q + n] - state[S_QPREV + n]) / dt
                dq = state[S_DQ + n]
                d[j] = dq + gain * (raw - dq)
            dot = d[0] * out[O_Q + 3 * i] + d[1] * out[O_Q + 3 * i + 1] \
                + d[2] * out[O_Q + 3 * i + 2]
            for j in range(3):
                out[O_DQ + 3 * i + j] = d[j] - dot * out[O_Q + 3 * i + j]
    else:
        for n in range(12):
            out[O_DQ + n] = state[S_DQ + n]
    for n in range(12):
        out[S_DQ + n] = out[O_DQ + n]
        out[S_QPREV + n] = out[O_Q + n] if link_ff else 0.0
    out[S_HAS_QPREV] = 1.0 if link_ff else 0.0
    return OK
