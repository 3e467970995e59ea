"""The payload controller's per-step maths on the numba kernel: ``control.backend: compiled``
(pure).

A law module like :mod:`payload_controller.payload_control` (``config.law`` returns it for
the ``paper`` and ``tracking`` controllers when ``PayloadControlConfig.backend`` is
``'compiled'``; the baseline has one form): :func:`initial_state` and :func:`step` with the
signature, results and errors of ``payload_control.step``, whose reference form stays the
documented one (the docs cite it and ``payload_common``'s ``reference``, ``so3``,
``levant``, ``amfc`` and ``pinv.solve``; ``control.backend: reference`` flies them).

What is compiled: everything one step does (the reference sample, the quaternion and Euler
maths, the P loops, ``dx_d`` analytic or Levant, AMFC-1/2 with the ``a_hat_max``
projection, the extended PINV in both formation modes, the non-finite check and the
``dq_i^d`` filter) is one call of :func:`payload_controller.control_kernels.step`. Here the
inputs are checked as the reference checks them (``dt``), the configuration is packed once
into a float64 vector kept on the frozen config, and the kernel's one output buffer is
wrapped in the reference's dataclasses (read-only views; ``object.__new__`` where their
constructors would validate what the kernel made). The next state is a
:class:`ControlState`: the flat buffer, with every field of a ``PayloadControlState`` on
access (:meth:`ControlState.to_reference`), so every reader of the state works unchanged;
:func:`step` takes either kind. Where the kernel reports a case it leaves to the reference
(the PINV's non-finite set-points, a zero quaternion, a division by zero or an overflow
that the reference's Python float arithmetic raises; a non-finite ``t``) :func:`step` runs
the reference step instead, which raises its error (the same ValueError with the same
message) or answers. ``test/test_control_compiled.py`` holds both equal to 1e-12 (random
configurations and inputs, chained runs of noisy measurements);
``tests/test_control_compiled_flight.py`` whole in-process flights.

Where the kernel comes from (:data:`KERNELS_FROM`): ``'aot'``, the extension module
``payload_controller_kernels`` that the set-up compiled ahead of time from this package's
``control_kernels.py`` (``tools/setup.sh`` runs :mod:`payload_controller.build_control_kernels`
after each build; its source stamp must equal that of the ``control_kernels.py`` and
``control_kernel_abi.py`` beside this module); otherwise ``'jit'``,
:mod:`payload_controller.control_kernels` itself (numba, compiled on first use and cached in
``NUMBA_CACHE_DIR``: e.g. tests or benchmarks that import a source tree). No flight of the
set-up's install pays a compilation, nor numba's import.
"""
from __future__ import annotations

import numpy as np
from payload_common import amfc, aot, validate
from payload_common.levant import LevantState
from payload_common.reference import ReferenceSample

from payload_controller import control_kernel_abi as abi
from payload_controller import payload_control
from payload_controller.payload_control import (LinkSetpoint, PayloadControlConfig,
                                                PayloadControlOutputs, PayloadControlState)
from payload_controller.pinv import PinvResult


def _load_kernels() -> tuple:
    """``(module, 'aot' | 'jit')``: the ahead-of-time module if it matches the sources."""
    return aot.load('payload_controller_kernels', abi.source_stamp(),
                    'payload_controller.control_kernels')


kernels, KERNELS_FROM = _load_kernels()
_kernel_step = kernels.step


def _span(start: int, n: int) -> slice:
    return slice(start, start + n)


# The output buffer's fields (control_kernel_abi)
_STATE = _span(0, abi.N_STATE)
_POS, _VEL, _ACC = _span(abi.O_POS, 3), _span(abi.O_VEL, 3), _span(abi.O_ACC, 3)
_EULER_DES, _EULER_RATE, _EULER_ACC = (_span(abi.O_EULER_DES, 3), _span(abi.O_EULER_RATE, 3),
                                       _span(abi.O_EULER_ACC, 3))
_EULER, _VEL_DES, _OMEGA_DES = (_span(abi.O_EULER, 3), _span(abi.O_VEL_DES, 3),
                                _span(abi.O_OMEGA_DES, 3))
_ACCEL_DES, _MU, _FORCE = _span(abi.O_ACCEL_DES, 6), _span(abi.O_MU, 12), _span(abi.O_FORCE, 4)
_Q_DQ, _K = _span(abi.O_Q, 24), _span(abi.O_K, 2)   # q^d, dq^d: (2, 4, 3)

_INP_SHAPE = (abi.N_INP,)
_STATE_FIELDS = ('amfc1', 'amfc2', 'levant', 'q_des_prev', 'dq_des')


class ControlState:
    """The controller state of the compiled law: the flat buffer ``buf`` (``N_STATE``,
    layout in :mod:`payload_controller.control_kernel_abi`; read-only).

    Immutable like ``PayloadControlState``, whose fields it has on access (``amfc1``,
    ``amfc2``, ``levant``, ``q_des_prev``, ``dq_des``: those of :meth:`to_reference`).
    """

    __slots__ = ('__dict__', '_reference')

    def to_reference(self) -> PayloadControlState:
        """The same state as a ``PayloadControlState`` (built once, on first use)."""
        try:
            return self._reference
        except AttributeError:
            pass
        ref = _state_from_buffer(self.__dict__['buf'])
        object.__setattr__(self, '_reference', ref)
        return ref

    def __getattr__(self, name: str):
        if name in _STATE_FIELDS:
            return getattr(self.to_reference(), name)
        raise AttributeError(name)

    def __setattr__(self, name: str, value):
        raise AttributeError(f'ControlState is immutable (cannot set {name!r})')

    def __repr__(self) -> str:
        return f'ControlState({self.to_reference()!r})'

    def __reduce__(self):           # pickle, copy: the buffer (read-only again on load)
        return _restored_state, (self.__dict__['buf'],)


def _new_state(buf: np.ndarray) -> ControlState:
    st = object.__new__(ControlState)
    st.__dict__['buf'] = buf
    return st


def _restored_state(buf: np.ndarray) -> ControlState:
    buf.setflags(write=False)
    return _new_state(buf)


def _amfc_state(values: np.ndarray) -> amfc.AmfcState:
    """An ``AmfcState`` as ``amfc.step_values`` makes it (lists, arrays on access)."""
    st = object.__new__(amfc.AmfcState)
    v = values.tolist()
    st.__dict__['_values'] = (v[0:3], v[3:6], v[6:9], v[9:12])
    return st


def _state_from_buffer(buf: np.ndarray) -> PayloadControlState:
    levant = None
    if buf[abi.S_HAS_LEVANT]:
        levant = LevantState(z0=buf[abi.S_LZ0:abi.S_LZ0 + 6].copy(),
                             z1=buf[abi.S_LZ1:abi.S_LZ1 + 6].copy())
    q_prev = None
    if buf[abi.S_HAS_QPREV]:
        q_prev = buf[abi.S_QPREV:abi.S_QPREV + 12].reshape(4, 3).copy()
    return PayloadControlState(
        amfc1=_amfc_state(buf[abi.S_AMFC1:abi.S_AMFC1 + 12]),
        amfc2=_amfc_state(buf[abi.S_AMFC2:abi.S_AMFC2 + 12]), levant=levant,
        q_des_prev=q_prev, dq_des=buf[abi.S_DQ:abi.S_DQ + 12].reshape(4, 3).copy())


def state_buffer(state) -> np.ndarray:
    """The kernel's flat state (``N_STATE``) of a :class:`ControlState` (its buffer) or of a
    ``PayloadControlState`` (packed)."""
    if type(state) is ControlState:
        return state.__dict__['buf']
    buf = np.zeros(abi.N_STATE)
    for base, st in ((abi.S_AMFC1, state.amfc1), (abi.S_AMFC2, state.amfc2)):
        p, a, g, z = st.values
        buf[base:base + 12] = list(p) + list(a) + list(g) + list(z)
    if state.levant is not None:
        buf[abi.S_LZ0:abi.S_LZ0 + 6] = state.levant.z0
        buf[abi.S_LZ1:abi.S_LZ1 + 6] = state.levant.z1
        buf[abi.S_HAS_LEVANT] = 1.0
    if state.q_des_prev is not None:
        buf[abi.S_QPREV:abi.S_QPREV + 12] = np.reshape(state.q_des_prev, 12)
        buf[abi.S_HAS_QPREV] = 1.0
    buf[abi.S_DQ:abi.S_DQ + 12] = np.reshape(state.dq_des, 12)
    buf.flags.writeable = False
    return buf


def _amfc_block(cfg: amfc.AmfcConfig) -> list:
    bound = cfg._a_max            # None: no projection (amfc.step_values)
    return (cfg.q.tolist() + cfg.r.tolist() + cfg.gamma1.tolist() + cfg.gamma2.tolist()
            + [cfg.beta1, cfg.beta2, 0.0 if bound is None else 1.0]
            + ([0.0] * 3 if bound is None else list(bound)))


def config_vector(cfg: PayloadControlConfig) -> np.ndarray:
    """The kernel's packed configuration of ``cfg`` (computed once, kept on the frozen
    config; layout in :mod:`payload_controller.control_kernel_abi`)."""
    cached = cfg.__dict__.get('_kernel_config')
    if cached is not None:
        return cached
    ref = cfg.reference
    terms = ref._terms
    cf = np.zeros(abi.C_TERMS + 4 * len(terms))
    k_z = cfg.k_a if cfg.k_a_yaw is None else cfg.k_a_yaw
    cf[abi.C_KP:abi.C_LINK_TAU + 1] = [
        cfg.k_p, cfg.k_a, k_z, cfg.k_a_yaw is not None, cfg.vel_ff_gain, cfg.acc_ff_gain,
        cfg.dxd_source == 'levant', cfg.levant.k1, cfg.levant.k2, cfg.levant.eps,
        cfg.link_rate_ff, cfg.link_rate_tau]
    cf[abi.C_OFFSET:abi.C_OFFSET + 3] = ref.offset
    cf[abi.C_HOLD:abi.C_ATT_T + 1] = [ref.hold_time, ref.blend_time, ref.blend_order,
                                      ref.attitude_blend_time]
    cf[abi.C_EULER:abi.C_EULER + 3] = ref.euler_des
    for base, a_cfg in ((abi.C_AMFC1, cfg.amfc1), (abi.C_AMFC2, cfg.amfc2)):
        cf[base:base + abi.AMFC_SIZE] = _amfc_block(a_cfg)
    p = cfg.pinv
    cf[abi.C_MASS] = p.mass
    cf[abi.C_GRAVITY] = p.gravity
    cf[abi.C_J:abi.C_J + 9] = [v for row in p.inertia_rows for v in row]
    cf[abi.C_H:abi.C_H + 2] = p.h
    cf[abi.C_EXACT] = p.formation_mode == 'exact'
    cf[abi.C_QNOM:abi.C_QNOM + 12] = p.q_nominal_body.reshape(12)
    cf[abi.C_APINV:abi.C_APINV + 120] = p.a_body_pinv.reshape(120)
    cf[abi.C_NTERMS] = len(terms)
    cf[abi.C_TERMS:] = [v for term in terms for v in term]
    cf.flags.writeable = False
    cfg.__dict__['_kernel_config'] = cf
    return cf


def initial_state(cfg: PayloadControlConfig) -> ControlState:
    """``payload_control.initial_state`` as a :class:`ControlState`."""
    return _new_state(state_buffer(payload_control.initial_state(cfg)))


_object_new = object.__new__


def step(cfg: PayloadControlConfig, state, inputs: payload_control.PayloadMeasurement,
         t: float, dt: float) -> tuple:
    """``payload_control.step`` on :func:`payload_controller.control_kernels.step`.

    Same parameters (``state`` a :class:`ControlState` or a ``PayloadControlState``),
    returns and errors: ``(next_state, PayloadControlOutputs)``, the next state a
    :class:`ControlState` (a ``PayloadControlState`` where the reference step ran).
    """
    dt = validate.check_dt(dt)
    cf = cfg.__dict__.get('_kernel_config')
    if cf is None:
        cf = config_vector(cfg)
    sbuf = state.__dict__['buf'] if type(state) is ControlState else state_buffer(state)
    tf = t if type(t) is float else float(t)
    if not validate.is_finite(tf):
        return payload_control.step(cfg, state, inputs, t, dt)
    inp = np.concatenate((inputs.pos_world, inputs.vel_world, inputs.quat_world_payload,
                          inputs.omega_body), dtype=float)
    buf = np.empty(abi.N_BUF)
    if inp.shape != _INP_SHAPE or _kernel_step(cf, inp, tf, dt, sbuf, buf) != abi.OK:
        # misshaped inputs (a measurement made without its checks) or a case the kernel
        # leaves to the reference (module doc): the reference raises or answers
        return payload_control.step(cfg, state, inputs, t, dt)
    buf.setflags(write=False)
    # the reference's dataclasses without their constructors (frozen: no validation of
    # what the kernel made, whose shapes hold by construction)
    ref = _object_new(ReferenceSample)
    if buf[abi.O_SHAPED]:
        ref.__dict__.update(pos_world=buf[_POS], vel_world=buf[_VEL], acc_world=buf[_ACC],
                            euler_des=buf[_EULER_DES], euler_rate_des=buf[_EULER_RATE],
                            euler_acc_des=buf[_EULER_ACC])
    else:
        ref.__dict__.update(pos_world=buf[_POS], vel_world=buf[_VEL], acc_world=buf[_ACC],
                            euler_des=cfg.reference.euler_des, euler_rate_des=None,
                            euler_acc_des=None)
    q_dq = buf[_Q_DQ].reshape(2, 4, 3)
    q = q_dq[0]
    dq = q_dq[1]
    force = buf[_FORCE]
    f = force.tolist()
    links = (_object_new(LinkSetpoint), _object_new(LinkSetpoint), _object_new(LinkSetpoint),
             _object_new(LinkSetpoint))
    for i in range(4):
        links[i].__dict__.update(q_des_world=q[i], dq_des_world=dq[i], force_des=f[i])
    res = _object_new(PinvResult)
    res.__dict__.update(mu_world=buf[_MU].reshape(4, 3), force=force, q_des_world=q,
                        k=buf[_K])
    out = _object_new(PayloadControlOutputs)
    out.__dict__.update(links=links, accel_des=buf[_ACCEL_DES], vel_des_world=buf[_VEL_DES],
                        omega_des_body=buf[_OMEGA_DES], ref=ref, pinv=res,
                        euler=buf[_EULER])
    nxt = _object_new(ControlState)
    nxt.__dict__['buf'] = buf[_STATE]
    return nxt, out
