"""The drone agent's step on the numba kernel: ``control.backend: compiled`` (pure).

A law module with the interface of :mod:`drone_agent.agent_control` (the reference, which
stays the documented form: the docs cite it): :func:`initial_state` and :func:`step` take
and return the same things, so the node, the runner, the in-process flight and the replays
use either through :func:`drone_agent.config.law`. One call of :func:`step` is one call of
:func:`drone_agent.agent_kernels.agent_step`.

- The configuration is packed once into a float64 vector (:func:`config_vector`, kept on
  the frozen config).
- The state is :class:`CompiledAgentState`, a flat float64 buffer
  (:mod:`drone_agent.agent_kernel_abi`); it shows the reference's
  :class:`~drone_agent.agent_control.AgentState` fields (``state.weight.mass``,
  ``state.kf``, ...) through :meth:`CompiledAgentState.to_reference`. :func:`step` also
  takes a reference ``AgentState`` (packed on the way in).
- The outputs are the reference's :class:`~drone_agent.agent_control.AgentOutputs`, their
  arrays views of one buffer.
- Errors are the reference's: ``dt`` is checked here, the inputs are validated
  :class:`~drone_agent.agent_control.AgentInputs`; the kernel itself never raises.

Where the kernel comes from (:data:`KERNELS_FROM`): ``'aot'``, the extension module
``drone_agent_kernels`` that the set-up compiled ahead of time from ``agent_kernels.py``
(``tools/setup.sh`` runs :mod:`drone_agent.build_agent_kernels`; its stamp must equal this
``agent_kernels.py``'s); otherwise ``'jit'`` (numba, compiled on first use and cached in
``NUMBA_CACHE_DIR``). No flight of the set-up's install compiles or imports numba.
``test/test_agent_compiled.py`` holds the two backends equal.
"""
from __future__ import annotations

import math

from drone_agent import agent_control as core
from drone_agent import agent_kernel_abi as abi
from drone_agent import link_kf
import numpy as np
from payload_common import amfc, aot
from payload_common.validate import check_dt


def _load_kernels() -> tuple:
    """``(module, 'aot' | 'jit')``: the ahead-of-time module if it matches the sources."""
    return aot.load('drone_agent_kernels', abi.source_stamp(), 'drone_agent.agent_kernels')


kernels, KERNELS_FROM = _load_kernels()
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)
_F64 = np.dtype(np.float64)


def _amfc_block(cfg: amfc.AmfcConfig) -> list:
    a_max = cfg._a_max
    bound = [math.nan] * 3 if a_max is None else list(a_max)   # NaN: no projection
    return (cfg.q.tolist() + cfg.r.tolist() + cfg.gamma1.tolist() + cfg.gamma2.tolist()
            + bound + [cfg.beta1, cfg.beta2])


def _ff_block(cfg: core.FeedForwardConfig) -> list:
    return [abi.FF_CODES[cfg.mode], cfg.k1, cfg.k2, cfg.eps, cfg.tau]


def config_vector(cfg: core.AgentConfig) -> np.ndarray:
    """The kernel's configuration of ``cfg`` (:mod:`drone_agent.agent_kernel_abi`), packed
    once and kept on the (immutable) config."""
    cached = cfg.__dict__.get('_kernel_config')
    if cached is not None:
        return cached
    if not isinstance(cfg, core.AgentConfig):
        raise ValueError(f'not an agent_control.AgentConfig: {cfg!r}')
    kf = cfg.kf
    v = [kf.link_length] + kf.rho_payload.tolist() + kf.skew_rho.reshape(-1).tolist()
    v += [kf.meas_var, kf.input_var, kf.sigma_rate_init ** 2, cfg.k_q]
    for sub in (cfg.amfc3, cfg.amfc4_angle, cfg.amfc4_rate):
        v += _amfc_block(sub)
    for ff in (cfg.ff3, cfg.ff4_angle, cfg.ff4_rate):
        v += _ff_block(ff)
    v.append(abi.UPAR_CODES[cfg.u_par_mode])
    rot = cfg.rotors
    if rot is None:
        v += [0.0, 0.0] + [0.0] * 16
    else:
        v += [1.0, rot.thrust_max]
        for col in rot._inv_cols:
            v += list(col)
    w = cfg.weight
    if w is None:
        v += [0.0] * 7
    else:
        v += [1.0, w.tau, w.motor_time_constant, w.gravity, float(w.inertia), w.mass_norm,
              float(w.turn)]
    out = np.array(v, dtype=float)
    if out.shape != (abi.N_CFG,):
        raise AssertionError(f'config vector has {out.size} entries, the layout {abi.N_CFG}')
    out.setflags(write=False)
    cfg.__dict__['_kernel_config'] = out
    return out


def _values(v) -> list:
    return v if type(v) is list else np.asarray(v, dtype=float).tolist()


def pack_state(state: core.AgentState) -> np.ndarray:
    """:class:`~drone_agent.agent_control.AgentState` -> the kernel's flat state."""
    kf, w = state.kf, state.weight
    v = _values(kf.q) + _values(kf.dq) + [kf.p_qq, kf.p_qd, kf.p_dd] + _values(kf.u_prev)
    v.append(float(kf.initialized))
    for a in (state.amfc3, state.amfc4_angle, state.amfc4_rate):
        for part in a.values:
            v += part
    for d in (state.ff3, state.ff4_angle, state.ff4_rate):
        v += _values(d.z0) + _values(d.z1) + [float(d.initialized)]
    v += [w.s_pp, w.s_pg, w.s_gg, w.s_py, w.s_gy, w.mass, w.thrust0, w.thrust_est,
          w.thrust_end, w.coef, w.coef_end, float(w.joining)]
    return np.array(v, dtype=float)


def _amfc_state(b: list) -> amfc.AmfcState:
    return amfc.AmfcState(p=np.array(b[0:3]), a_hat=np.array(b[3:6]), g_hat=np.array(b[6:9]),
                          zeta=np.array(b[9:12]))


def _diff_state(b: list) -> core.DiffState:
    return core.DiffState(z0=np.array(b[0:3]), z1=np.array(b[3:6]), initialized=b[6] != 0.0)


def unpack_state(buf: np.ndarray) -> core.AgentState:
    """The kernel's flat state -> :class:`~drone_agent.agent_control.AgentState`."""
    b = buf.tolist()
    k = b[abi.S_KF:abi.S_KF + 13]
    kf = link_kf.LinkKfState(q=np.array(k[0:3]), dq=np.array(k[3:6]), p_qq=k[6], p_qd=k[7],
                             p_dd=k[8], u_prev=np.array(k[9:12]), initialized=k[12] != 0.0)
    w = b[abi.S_W:abi.S_W + 12]
    weight = core.WeightState(*w[:11], joining=w[11] != 0.0)
    return core.AgentState(
        kf=kf, amfc3=_amfc_state(b[abi.S_AMFC3:abi.S_AMFC3 + 12]),
        amfc4_angle=_amfc_state(b[abi.S_AMFC4A:abi.S_AMFC4A + 12]),
        amfc4_rate=_amfc_state(b[abi.S_AMFC4R:abi.S_AMFC4R + 12]),
        ff3=_diff_state(b[abi.S_FF3:abi.S_FF3 + 7]),
        ff4_angle=_diff_state(b[abi.S_FF4A:abi.S_FF4A + 7]),
        ff4_rate=_diff_state(b[abi.S_FF4R:abi.S_FF4R + 7]), weight=weight)


class CompiledAgentState:
    """The agent state as the kernel's flat buffer ``buf`` (never written after
    construction); reads of the reference's fields (``kf``, ``amfc3``, ``weight``, ...) go
    to :meth:`to_reference`, built once on first access."""

    __slots__ = ('buf', '_reference')

    def __init__(self, buf: np.ndarray) -> None:
        if buf.shape != (abi.N_STATE,) or buf.dtype != np.float64:
            raise ValueError(f'an agent kernel state is ({abi.N_STATE},) float64, '
                             f'got {buf.shape} {buf.dtype}')
        self.buf = buf
        self._reference = None

    def to_reference(self) -> core.AgentState:
        """The same state as :class:`~drone_agent.agent_control.AgentState`."""
        if self._reference is None:
            self._reference = unpack_state(self.buf)
        return self._reference

    def __getattr__(self, name: str):
        if name.startswith('__') or name in CompiledAgentState.__slots__:
            raise AttributeError(name)
        return getattr(self.to_reference(), name)

    def __getstate__(self):
        return self.buf

    def __setstate__(self, buf):
        self.buf = buf
        self._reference = None

    def __repr__(self) -> str:
        return f'CompiledAgentState({self.to_reference()!r})'


def initial_state(cfg: core.AgentConfig, joining: bool = False) -> CompiledAgentState:
    """:func:`drone_agent.agent_control.initial_state`, as a compiled state."""
    return CompiledAgentState(pack_state(core.initial_state(cfg, joining)))


def step(cfg: core.AgentConfig, state, inputs: core.AgentInputs, dt: float) -> tuple:
    """:func:`drone_agent.agent_control.step` on the kernel: ``(next_state, outputs)`` with
    ``next_state`` a :class:`CompiledAgentState` (``state`` may be either kind)."""
    dt = check_dt(dt)
    c = config_vector(cfg)
    s = state.buf if type(state) is CompiledAgentState else pack_state(state)
    ns = np.empty(abi.N_STATE)
    out = np.empty(abi.N_OUT)
    acc = inputs.acc_payload_world
    args = [inputs.rel_pos_world, inputs.rel_acc_world, inputs.R_world_payload,
            inputs.omega_payload_frd, inputs.domega_payload_frd, inputs.R_world_drone,
            inputs.omega_drone_frd, inputs.q_des_world, inputs.dq_des_world]
    try:
        kernels.agent_step(c, s, *args, float(inputs.force_des),
                           _ZERO3 if acc is None else acc, acc is not None, dt, ns, out)
    except TypeError:        # the ahead-of-time signature wants C-contiguous float64
        args = [np.ascontiguousarray(a, dtype=float) for a in args]
        kernels.agent_step(c, s, *args, float(inputs.force_des),
                           _ZERO3 if acc is None else np.ascontiguousarray(acc, dtype=float),
                           acc is not None, dt, ns, out)
    nxt = CompiledAgentState.__new__(CompiledAgentState)
    nxt.buf, nxt._reference = ns, None
    return nxt, outputs_of(out)


def outputs_of(out: np.ndarray) -> core.AgentOutputs:
    """The kernel's outputs ``out`` (N_OUT,) -> :class:`~drone_agent.agent_control.
    AgentOutputs` (its arrays views of ``out``)."""
    o = out.tolist()
    res = object.__new__(core.AgentOutputs)
    res.__dict__.update(
        thrust=o[abi.O_THRUST], torque_body=out[abi.O_TORQUE:abi.O_TORQUE + 3],
        q_hat=out[abi.O_Q:abi.O_Q + 3], dq_hat=out[abi.O_DQ:abi.O_DQ + 3],
        u_world=out[abi.O_U:abi.O_U + 3], Phi_d=out[abi.O_PHI_D:abi.O_PHI_D + 3],
        saturated=tuple(v != 0.0 for v in o[abi.O_SAT:abi.O_SAT + 4]),
        mass_est=o[abi.O_MASS])
    return res


class FlatStep:
    """One agent's :func:`step` from its inputs as flat float tuples (the lockstep node's
    fast path, :mod:`drone_agent.agent_endpoint`): one call of
    :func:`drone_agent.agent_kernels.agent_step_flat`, which turns the IMU's and the
    payload's quaternions into ``R_world_drone`` and ``R_world_payload`` as
    ``so3.quat_to_rot`` does and checks the inputs as
    :class:`~drone_agent.agent_control.AgentInputs` does. So :meth:`__call__` gives bit for
    bit what :func:`step` gives with the inputs :mod:`drone_agent.agent_io` builds from
    the same messages (``test/test_agent_endpoint.py``).
    """

    def __init__(self, cfg: core.AgentConfig, dt: float) -> None:
        self.dt = check_dt(dt)
        self.cfg = config_vector(cfg)
        self._rd, self._ro = np.empty((3, 3)), np.empty((3, 3))

    def __call__(self, state: CompiledAgentState, rel: tuple, imu: tuple,
                 radio: tuple) -> tuple | None:
        """``(next_state, outputs)``, or None when the kernel refuses an input (nothing
        advanced: the caller builds the reference inputs, which raise the reference's
        error). ``rel`` (6), ``imu`` (7), ``radio`` (23): the layout ``FLAT_*`` of
        :mod:`drone_agent.agent_kernel_abi`."""
        x = np.array(rel + imu + radio)
        ns = np.empty(abi.N_STATE)
        out = np.empty(abi.N_OUT)
        if kernels.agent_step_flat(self.cfg, state.buf, x, True, self.dt, self._rd, self._ro,
                                   ns, out):
            return None
        nxt = CompiledAgentState.__new__(CompiledAgentState)
        nxt.buf, nxt._reference = ns, None
        return nxt, outputs_of(out)


class AgentBatch:
    """Several agents stepped by one kernel call
    (:func:`drone_agent.agent_kernels.agents_step`): the in-process flight's fast path
    (``payload_bringup.inprocess``), where one process holds every drone's inputs as
    stacked arrays. Row ``i`` is agent ``i``, configured by ``cfgs[i]``.

    :meth:`step` gives what :func:`step` of each agent gives for the same inputs (the same
    kernel per agent), checking them as :class:`~drone_agent.agent_control.AgentInputs`
    does; the drones' attitudes come as their IMU quaternions, turned into matrices as the
    node turns them (``payload_common.so3.quat_to_rot``). ``test/test_agent_compiled.py``
    holds the two equal.
    """

    def __init__(self, cfgs, states) -> None:
        if len(cfgs) != len(states) or not cfgs:
            raise ValueError(f'AgentBatch needs one state per config, got {len(cfgs)} '
                             f'configs and {len(states)} states')
        self.n = len(cfgs)
        self.cfg = np.ascontiguousarray(np.stack([config_vector(c) for c in cfgs]))
        self.state = np.stack([s.buf if type(s) is CompiledAgentState else pack_state(s)
                               for s in states])
        self._rd = np.empty((self.n, 3, 3))

    def step(self, rel_pos_world, rel_acc_world, quat_world_drone, omega_drone_frd,
             R_world_payload, omega_payload_frd, domega_payload_frd, q_des_world,
             dq_des_world, force_des, acc_payload_world, dt: float):
        """Every agent's step: the outputs as an ``(n, N_OUT)`` array (layout
        :mod:`drone_agent.agent_kernel_abi`; a new array each step) with the states
        advanced, or None when some input fails the checks of
        :class:`~drone_agent.agent_control.AgentInputs` (nothing advanced: the caller
        builds the reference inputs, which raise the reference's error).

        Per-agent arguments are stacked, ``(n, 3)`` (``quat_world_drone`` ``(n, 4)``,
        ``force_des`` ``(n,)``); the payload's are shared; ``acc_payload_world`` may be None.
        """
        dt = check_dt(dt)
        n = self.n
        ns = np.empty((n, abi.N_STATE))
        out = np.empty((n, abi.N_OUT))
        has_acc = acc_payload_world is not None
        acc = acc_payload_world if has_acc else _ZERO3
        args = (rel_pos_world, rel_acc_world, quat_world_drone, omega_drone_frd,
                R_world_payload, omega_payload_frd, domega_payload_frd, q_des_world,
                dq_des_world, force_des, acc)
        for a in args:   # the kernel's one signature: C-contiguous float64 (of any shape)
            if type(a) is not np.ndarray or a.dtype is not _F64 or not a.flags.c_contiguous:
                args = [np.ascontiguousarray(a, dtype=float) for a in args]
                break
        if kernels.agents_step(self.cfg, self.state, *args, has_acc, dt, self._rd, ns, out):
            return None       # refused (the kernel checks the shapes and the values)
        self.state = ns
        return out

    def states(self) -> list:
        """Each agent's state, as :func:`step` returns it (a :class:`CompiledAgentState`)."""
        return [CompiledAgentState(self.state[i].copy()) for i in range(self.n)]
