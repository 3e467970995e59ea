"""control.backend: the compiled controller step equals the reference one
(payload_controller.control_compiled against payload_control.step).

One step on random configurations, states and measurements (paper and tracking gains, both
``dx_d`` sources, both formation modes, with and without the link-rate feed-forward, shaped
and constant attitude references, every phase of the reference), chained runs of noisy
measurements, the reference's errors, the state's interface and the dispatch by
``config.law``. Whole flights: tests/test_control_compiled_flight.py.
"""
import copy
import dataclasses
import math
import pickle
import zlib

import numpy as np
import pytest
from payload_common import amfc
from payload_common import params as schema
from payload_common import so3
from payload_common.levant import LevantConfig, LevantState
from payload_common.reference import ReferenceConfig
from payload_controller import baseline_control
from payload_controller import config as ctrl_config
from payload_controller import control_compiled as cc
from payload_controller import control_kernel_abi as abi
from payload_controller import payload_control as pc
from payload_controller import pinv
from payload_controller.pinv import PinvConfig

TOL = dict(rtol=1e-12, atol=1e-12)
DT = 0.005


def _base(controller: str, **flat) -> pc.PayloadControlConfig:
    cfg, _ = ctrl_config.build({**schema.defaults(), 'controller': controller,
                                'control.backend': 'compiled', **flat})
    return cfg


def _amfc_cfg(rng, bound: str) -> amfc.AmfcConfig:
    a_max = {'none': None, 'inf': [math.inf] * 3,
             'yaw': [math.inf, math.inf, rng.uniform(0.05, 0.5)],
             'all': rng.uniform(0.05, 0.5, 3).tolist()}[bound]
    return amfc.AmfcConfig(n=3, q=rng.uniform(0.1, 3.0, 3), r=rng.uniform(0.1, 3.0, 3),
                           gamma1=rng.uniform(1.0, 2e3, 3), gamma2=rng.uniform(1.0, 2e3, 3),
                           beta1=rng.uniform(1e-3, 2.0), beta2=rng.uniform(1e-3, 2.0),
                           a_hat_max=a_max)


def _pinv_cfg(rng, mode: str) -> PinvConfig:
    d1, d2, link = rng.uniform(0.3, 1.5), rng.uniform(0.3, 1.5), rng.uniform(0.5, 3.0)
    h1 = rng.uniform(max(-0.8, 0.05 - d1 / link), 0.8)
    h2 = rng.uniform(max(-0.8, 0.05 - d2 / link), 0.8)
    rot = so3.exp_so3(rng.normal(size=3))
    inertia = rot @ np.diag(rng.uniform(0.2, 2.0, 3)) @ rot.T      # full SPD
    return PinvConfig(mass=rng.uniform(1.0, 10.0), inertia=0.5 * (inertia + inertia.T),
                      d1=d1, d2=d2, link_length=link, r_x_des=2.0 * (d1 + link * h1),
                      r_y_des=2.0 * (d2 + link * h2), gravity=rng.uniform(9.0, 10.0),
                      formation_mode=mode)


def _reference_cfg(rng, shaped: bool) -> ReferenceConfig:
    k = int(rng.integers(1, 4))
    amp = rng.normal(size=(3, k)) * (rng.uniform(size=(3, k)) < 0.7)   # some terms zero
    return ReferenceConfig(amplitude=amp, omega=rng.uniform(0.0, 2.0, (3, k)),
                           phase=rng.uniform(-math.pi, math.pi, (3, k)),
                           offset=rng.normal(size=3),
                           hold_time=float(rng.choice([0.0, rng.uniform(0.5, 3.0)])),
                           blend_time=float(rng.choice([0.0, rng.uniform(0.5, 6.0)])),
                           euler_des=rng.uniform(-0.3, 0.3, 3) * [1.0, 1.0, 10.0],
                           blend_order=int(rng.choice([2, 4])),
                           attitude_blend_time=rng.uniform(2.0, 6.0) if shaped else 0.0)


def random_config(rng, controller: str, dxd: str, mode: str, link_ff: bool,
                  shaped: bool) -> pc.PayloadControlConfig:
    """The ``controller`` gains as they fly, then every number of it drawn at random."""
    bounds = ('none', 'inf', 'yaw', 'all')
    return dataclasses.replace(
        _base(controller), pinv=_pinv_cfg(rng, mode), reference=_reference_cfg(rng, shaped),
        k_p=rng.uniform(0.2, 3.0), k_a=rng.uniform(0.2, 3.0),
        k_a_yaw=None if rng.uniform() < 0.5 else rng.uniform(0.2, 3.0),
        amfc1=_amfc_cfg(rng, bounds[int(rng.integers(4))]),
        amfc2=_amfc_cfg(rng, bounds[int(rng.integers(4))]),
        vel_ff_gain=rng.uniform(0.0, 1.5), acc_ff_gain=rng.uniform(0.0, 1.5),
        dxd_source=dxd, levant=LevantConfig(k1=rng.uniform(1.0, 20.0),
                                            k2=rng.uniform(0.5, 3.0),
                                            eps=rng.uniform(1e-3, 0.1)),
        link_rate_ff=link_ff, link_rate_tau=rng.uniform(0.01, 0.2))


def _amfc_state(rng) -> amfc.AmfcState:
    return amfc.AmfcState(p=rng.uniform(0.2, 3.0, 3), a_hat=rng.uniform(-2.0, 2.0, 3),
                          g_hat=rng.normal(size=3), zeta=0.3 * rng.normal(size=3))


def random_state(rng) -> pc.PayloadControlState:
    """Any state the controller may hold (a differentiator or a previous q^d, or not)."""
    q_prev = None
    if rng.uniform() < 0.7:
        q_prev = rng.normal(size=(4, 3)) + [0.0, 0.0, 2.0]
        q_prev /= np.linalg.norm(q_prev, axis=1, keepdims=True)
    levant = None
    if rng.uniform() < 0.7:
        levant = LevantState(z0=rng.normal(size=6), z1=rng.normal(size=6))
    return pc.PayloadControlState(amfc1=_amfc_state(rng), amfc2=_amfc_state(rng),
                                  levant=levant, q_des_prev=q_prev,
                                  dq_des=0.2 * rng.normal(size=(4, 3)))


def random_time(rng, cfg) -> float:
    """A time in one of the phases of the reference: hold, blend, sinusoids, attitude
    blend."""
    ref = cfg.reference
    ends = [ref.hold_time, ref.hold_time + ref.blend_time, ref.attitude_blend_time,
            ref.hold_time + ref.blend_time + 5.0]
    return float(rng.uniform(0.0, max(ends[int(rng.integers(4))], 0.1)))


def random_measurement(rng, cfg, t: float, scale: float = 1.0) -> pc.PayloadMeasurement:
    """Near the reference at ``t`` (errors of ``scale``), a quaternion not quite unit."""
    from payload_common import reference
    ref = reference.sample(cfg.reference, t)
    rot = so3.euler_zyx_to_rot(ref.euler_des + scale * rng.normal(scale=0.2, size=3))
    return pc.PayloadMeasurement(
        pos_world=ref.pos_world + scale * rng.normal(scale=0.3, size=3),
        vel_world=ref.vel_world + scale * rng.normal(scale=0.3, size=3),
        quat_world_payload=so3.rot_to_quat(rot) * rng.uniform(0.9, 1.1),
        omega_body=scale * rng.normal(scale=0.3, size=3))


def _fields(state, out) -> dict:
    """Every number of a step's result, by name (None where absent)."""
    d = {f'{a}.{f}': getattr(getattr(state, a), f) for a in ('amfc1', 'amfc2')
         for f in ('p', 'a_hat', 'g_hat', 'zeta')}
    d['levant'] = None if state.levant is None else np.concatenate(
        [state.levant.z0, state.levant.z1])
    d['q_des_prev'] = state.q_des_prev
    d['dq_des'] = state.dq_des
    for i, link in enumerate(out.links):
        d[f'links[{i}].q_des_world'] = link.q_des_world
        d[f'links[{i}].dq_des_world'] = link.dq_des_world
        d[f'links[{i}].force_des'] = link.force_des
    for name in ('accel_des', 'vel_des_world', 'omega_des_body', 'euler'):
        d[name] = getattr(out, name)
    for name in ('pos_world', 'vel_world', 'acc_world', 'euler_des', 'euler_rate_des',
                 'euler_acc_des'):
        d[f'ref.{name}'] = getattr(out.ref, name)
    for name in ('mu_world', 'force', 'q_des_world', 'k'):
        d[f'pinv.{name}'] = getattr(out.pinv, name)
    return d


def assert_steps_equal(got: tuple, want: tuple) -> float:
    """Every field of ``got`` (compiled) equals ``want`` (reference) to 1e-12; returns the
    largest absolute difference."""
    a, b = _fields(*got), _fields(*want)
    worst = 0.0
    for name, ref_value in b.items():
        value = a[name]
        if ref_value is None:
            assert value is None, name
            continue
        assert value is not None, name
        value, ref_value = np.asarray(value), np.asarray(ref_value)
        assert value.shape == ref_value.shape, name
        np.testing.assert_allclose(value, ref_value, **TOL, err_msg=name)
        worst = max(worst, float(np.abs(value - ref_value).max(initial=0.0)))
    out = got[1]
    assert type(out) is pc.PayloadControlOutputs and type(out.pinv) is pinv.PinvResult
    assert isinstance(out.links, tuple) and len(out.links) == 4
    assert all(type(link) is pc.LinkSetpoint and type(link.force_des) is float
               for link in out.links)
    return worst


def test_kernels_are_the_ahead_of_time_module():
    """The set-up compiled the kernel of these sources: no flight compiles or imports numba
    (fails when tools/setup.sh did not build payload_controller_kernels, or built other
    sources)."""
    assert cc.KERNELS_FROM == 'aot'
    import payload_controller_kernels
    assert payload_controller_kernels.source_stamp() == abi.source_stamp()


def test_kernel_constants_and_layouts():
    from payload_controller import control_kernels
    assert control_kernels._MIN_FORCE == pinv._MIN_FORCE
    state = [(abi.S_AMFC1, 12), (abi.S_AMFC2, 12), (abi.S_LZ0, 6), (abi.S_LZ1, 6),
             (abi.S_HAS_LEVANT, 1), (abi.S_QPREV, 12), (abi.S_HAS_QPREV, 1), (abi.S_DQ, 12)]
    outs = [(abi.O_POS, 3), (abi.O_VEL, 3), (abi.O_ACC, 3), (abi.O_EULER_DES, 3),
            (abi.O_EULER_RATE, 3), (abi.O_EULER_ACC, 3), (abi.O_SHAPED, 1), (abi.O_EULER, 3),
            (abi.O_VEL_DES, 3), (abi.O_OMEGA_DES, 3), (abi.O_ACCEL_DES, 6), (abi.O_MU, 12),
            (abi.O_FORCE, 4), (abi.O_Q, 12), (abi.O_DQ, 12), (abi.O_K, 2)]
    for blocks, start, end in ((state, 0, abi.N_STATE), (outs, abi.N_STATE, abi.N_BUF)):
        pos = start
        for offset, size in blocks:        # consecutive, no gap, no overlap
            assert offset == pos
            pos += size
        assert pos == end
    assert abi.O_OMEGA_DES == abi.O_VEL_DES + 3     # x_d = [v^d; omega^d] of the Levant
    cfg = [(abi.C_KP, 12), (abi.C_OFFSET, 3), (abi.C_HOLD, 4), (abi.C_EULER, 3),
           (abi.C_AMFC1, abi.AMFC_SIZE), (abi.C_AMFC2, abi.AMFC_SIZE), (abi.C_MASS, 2),
           (abi.C_J, 9), (abi.C_H, 2), (abi.C_EXACT, 1), (abi.C_QNOM, 12),
           (abi.C_APINV, 120), (abi.C_NTERMS, 1)]
    pos = 0
    for offset, size in cfg:
        assert offset == pos
        pos += size
    assert pos == abi.C_TERMS
    assert abi.AMFC_MAX + 3 == abi.AMFC_SIZE


@pytest.mark.parametrize('shaped', [False, True])
@pytest.mark.parametrize('link_ff', [False, True])
@pytest.mark.parametrize('mode', ['paper', 'exact'])
@pytest.mark.parametrize('dxd', ['analytic', 'levant'])
@pytest.mark.parametrize('controller', ['paper', 'tracking'])
def test_one_step_equals_reference_on_random_inputs(controller, dxd, mode, link_ff, shaped):
    seed = zlib.crc32(repr((controller, dxd, mode, link_ff, shaped)).encode())
    rng = np.random.default_rng(seed)
    for _ in range(4):                              # configurations
        cfg = random_config(rng, controller, dxd, mode, link_ff, shaped)
        for _ in range(6):                          # states and measurements
            state = random_state(rng)
            t = random_time(rng, cfg)
            meas = random_measurement(rng, cfg, t, scale=float(rng.choice([0.1, 1.0, 3.0])))
            want = pc.step(cfg, state, meas, t, DT)
            got = cc.step(cfg, state, meas, t, DT)
            assert type(got[0]) is cc.ControlState
            assert_steps_equal(got, want)
            # either backend takes the other's state
            assert_steps_equal(cc.step(cfg, got[0], meas, t + DT, DT),
                               pc.step(cfg, want[0], meas, t + DT, DT))
            assert_steps_equal(pc.step(cfg, got[0], meas, t + DT, DT),
                               pc.step(cfg, want[0], meas, t + DT, DT))


@pytest.mark.parametrize('controller', ['paper', 'tracking'])
def test_one_step_equals_reference_as_configured(controller):
    """The configurations as they fly (schema defaults), from the initial state."""
    rng = np.random.default_rng(11)
    cfg = _base(controller)
    for t in (0.0, 1.0, 2.5, 5.0, 9.0, 30.0):
        meas = random_measurement(rng, cfg, t, scale=0.3)
        assert_steps_equal(cc.step(cfg, cc.initial_state(cfg), meas, t, DT),
                           pc.step(cfg, pc.initial_state(cfg), meas, t, DT))


def test_no_link_force_takes_the_nominal_directions():
    """A demanded acceleration of free fall leaves no link force: the PINV takes the nominal
    link directions (pinv._directions' fallback). The AMFC-1 state is chosen so that its
    output is -c_a a_d + [0, 0, g] (u is linear in g_hat)."""
    rng = np.random.default_rng(5)
    for mode in ('paper', 'exact'):
        cfg = random_config(rng, 'tracking', 'analytic', mode, True, False)
        st = random_state(rng)
        meas = pc.PayloadMeasurement(pos_world=np.zeros(3), vel_world=np.zeros(3),
                                     quat_world_payload=np.array([0.1, -0.2, 0.3, 0.9]),
                                     omega_body=np.zeros(3))
        target = np.array([0.0, 0.0, cfg.pinv.gravity, 0.0, 0.0, 0.0])
        for _ in range(2):
            _, out = pc.step(cfg, st, meas, 1.0, DT)
            g1 = st.amfc1.g_hat + (out.accel_des[:3] - target[:3])
            g2 = st.amfc2.g_hat + (out.accel_des[3:] - target[3:])
            st = dataclasses.replace(
                st, amfc1=dataclasses.replace(st.amfc1, g_hat=g1),
                amfc2=dataclasses.replace(st.amfc2, g_hat=g2))
        want = pc.step(cfg, st, meas, 1.0, DT)
        assert float(want[1].pinv.force.max()) < pinv._MIN_FORCE
        assert_steps_equal(cc.step(cfg, st, meas, 1.0, DT), want)
        nominal = cfg.pinv.q_nominal_body @ so3.quat_to_rot(meas.quat_world_payload).T
        np.testing.assert_allclose(want[1].pinv.q_des_world, nominal, atol=1e-15)


def _chain(cfg, steps: int, seed: int) -> float:
    """``steps`` steps of both backends in a closed loop: a payload-only plant (rigid body,
    semi-implicit Euler at ``DT``, a constant unknown force) driven by the reference's link
    forces ``mu_i^d``, measured with white noise; both backends get the same measurements,
    each runs on its own state, and every step's results are equal. Returns the largest
    difference."""
    from payload_common import reference
    rng = np.random.default_rng(seed)
    pcfg = cfg.pinv
    skews = [so3.skew(rho) for rho in pcfg.rho_body]
    weight = np.array([0.0, 0.0, pcfg.gravity * pcfg.mass])
    dist = rng.normal(scale=5.0, size=3)
    p = reference.sample(cfg.reference, 0.0).pos_world + rng.normal(scale=0.1, size=3)
    v, w, r = np.zeros(3), np.zeros(3), so3.exp_so3(rng.normal(scale=0.05, size=3))
    st_ref, st_cmp = pc.initial_state(cfg), cc.initial_state(cfg)
    worst = 0.0
    for k in range(steps):
        t = k * DT
        meas = pc.PayloadMeasurement(
            pos_world=p + rng.normal(scale=0.01, size=3),
            vel_world=v + rng.normal(scale=0.02, size=3),
            quat_world_payload=so3.rot_to_quat(r @ so3.exp_so3(rng.normal(scale=0.005,
                                                                          size=3))),
            omega_body=w + rng.normal(scale=0.02, size=3))
        want = pc.step(cfg, st_ref, meas, t, DT)
        got = cc.step(cfg, st_cmp, meas, t, DT)
        worst = max(worst, assert_steps_equal(got, want))
        st_ref, st_cmp = want[0], got[0]
        mu = want[1].pinv.mu_world
        tau = sum(sk @ m for sk, m in zip(skews, mu @ r))
        v = v + DT * (mu.sum(axis=0) + weight + dist) / pcfg.mass
        p = p + DT * v
        w = w + DT * (pcfg.inertia_inv @ (tau - np.cross(w, pcfg.inertia @ w)))
        r = r @ so3.exp_so3(w * DT)
    assert type(st_cmp) is cc.ControlState
    assert np.linalg.norm(p - reference.sample(cfg.reference, steps * DT).pos_world) < 1.0
    return worst


@pytest.mark.parametrize('variant', ['paper', 'tracking', 'tracking+levant+exact',
                                     'paper+levant+dq', 'random'])
def test_chained_run_equals_reference(variant):
    """400 steps (2 s) from the initial state through the reference's hold, its blends and
    the attitude blend of ``tracking``; round-off does not grow past 1e-12."""
    if variant == 'random':
        cfg = random_config(np.random.default_rng(3), 'tracking', 'levant', 'exact', True,
                            True)
        cfg = dataclasses.replace(cfg, reference=dataclasses.replace(
            cfg.reference, hold_time=0.5, blend_time=1.0, attitude_blend_time=1.5))
    else:
        parts = variant.split('+')
        cfg = _base(parts[0])
        if 'levant' in parts:
            cfg = dataclasses.replace(cfg, dxd_source='levant')
        if 'exact' in parts:
            cfg = dataclasses.replace(cfg, pinv=dataclasses.replace(cfg.pinv,
                                                                    formation_mode='exact'))
        if 'dq' in parts:
            cfg = dataclasses.replace(cfg, link_rate_ff=True)
        if parts[0] == 'tracking':       # the hold and blends within the 2 s
            cfg = dataclasses.replace(cfg, reference=dataclasses.replace(
                cfg.reference, hold_time=0.3, blend_time=1.0, attitude_blend_time=1.2))
    assert _chain(cfg, 400, seed=len(variant)) <= 1e-12


def _same_error(cfg, state, meas, t, dt=DT, error=ValueError):
    with pytest.raises(error) as want:
        pc.step(cfg, state, meas, t, dt)
    with pytest.raises(error) as got:
        cc.step(cfg, state, meas, t, dt)
    assert type(got.value) is type(want.value)
    assert str(got.value) == str(want.value)
    return str(got.value)


@pytest.mark.filterwarnings('ignore:invalid value encountered:RuntimeWarning')   # so3's NaN
def test_non_finite_set_points_raise_the_references_error():
    """Never a silent NaN: where the reference refuses the PINV's set-points, so does the
    compiled step, with the same message (here an overflow of the demanded force; a zero
    quaternion, which the reference turns into a NaN rotation)."""
    cfg = _base('tracking')
    st = cc.initial_state(cfg)
    huge = pc.PayloadMeasurement(pos_world=np.array([1e300, 0.0, 0.0]), vel_world=np.zeros(3),
                                 quat_world_payload=np.array([0.0, 0.0, 0.0, 1.0]),
                                 omega_body=np.zeros(3))
    assert 'non-finite link set-points' in _same_error(cfg, st, huge, 3.0)
    zero_quat = dataclasses.replace(huge, pos_world=np.zeros(3),
                                    quat_world_payload=np.zeros(4))
    assert 'non-finite link set-points' in _same_error(cfg, st, zero_quat, 3.0)
    for t in (math.nan, math.inf):      # the reference's own answer for these times
        _same_error(cfg, st, zero_quat, t)


def test_the_references_other_errors():
    """Where the reference's Python arithmetic raises (math.sin of an infinite argument, an
    overflowing square in the exact formation), the compiled step raises the same; a bad
    ``dt`` is refused first."""
    cfg = _base('tracking')
    st = cc.initial_state(cfg)
    meas = random_measurement(np.random.default_rng(1), cfg, 3.0)
    assert_steps_equal(cc.step(cfg, st, meas, 1e308, DT), pc.step(cfg, st, meas, 1e308, DT))
    fast = dataclasses.replace(cfg, reference=dataclasses.replace(
        cfg.reference, omega=10.0 * cfg.reference.omega))
    assert 'math domain error' in _same_error(fast, st, meas, 1e308)   # sin(inf)
    assert 'dt' in _same_error(cfg, st, meas, 3.0, dt=0.0)
    bad = object.__new__(pc.PayloadMeasurement)         # a measurement without its checks
    bad.__dict__.update(meas.__dict__, omega_body=np.zeros(2))
    _same_error(cfg, st, bad, 3.0)
    exact = dataclasses.replace(cfg, pinv=dataclasses.replace(cfg.pinv, formation_mode='exact'))
    huge = dataclasses.replace(meas, pos_world=np.array([1e160, 0.0, 0.0]))
    _same_error(exact, st, huge, 3.0, error=OverflowError)


def test_control_state_interface():
    """The compiled state reads as a PayloadControlState (every field callers use) and is
    immutable; to_reference() is cached."""
    rng = np.random.default_rng(2)
    cfg = random_config(rng, 'tracking', 'levant', 'paper', True, False)
    ref_state = random_state(rng)
    st = cc._new_state(cc.state_buffer(ref_state))
    assert type(st.to_reference()) is pc.PayloadControlState
    assert st.to_reference() is st.to_reference()
    for name in ('p', 'a_hat', 'g_hat', 'zeta'):
        np.testing.assert_array_equal(getattr(st.amfc1, name), getattr(ref_state.amfc1, name))
        np.testing.assert_array_equal(getattr(st.amfc2, name), getattr(ref_state.amfc2, name))
    np.testing.assert_array_equal(st.levant.z0, ref_state.levant.z0)
    np.testing.assert_array_equal(st.levant.z1, ref_state.levant.z1)
    np.testing.assert_array_equal(st.q_des_prev, ref_state.q_des_prev)
    np.testing.assert_array_equal(st.dq_des, ref_state.dq_des)
    with pytest.raises(AttributeError):
        st.dq_des = None
    with pytest.raises(AttributeError):
        st.not_a_field
    with pytest.raises(ValueError):
        st.buf[0] = 1.0
    init = cc.initial_state(cfg)
    assert init.levant is None and init.q_des_prev is None
    np.testing.assert_array_equal(init.dq_des, 0.0)
    np.testing.assert_array_equal(init.amfc1.p, 1.0)
    nxt, _ = cc.step(cfg, init, random_measurement(rng, cfg, 0.0), 0.0, DT)
    assert nxt.levant is not None and nxt.q_des_prev is not None
    assert 'ControlState' in repr(nxt)
    for copied in (pickle.loads(pickle.dumps(nxt)), copy.deepcopy(nxt)):
        assert type(copied) is cc.ControlState
        np.testing.assert_array_equal(copied.buf, nxt.buf)
        assert not copied.buf.flags.writeable
        np.testing.assert_array_equal(copied.dq_des, nxt.dq_des)


def test_law_dispatch_and_backend_validation():
    for controller in ('paper', 'tracking'):
        cfg = _base(controller)
        assert cfg.backend == 'compiled' and ctrl_config.law(cfg) is cc
        ref, _ = ctrl_config.build({**schema.defaults(), 'controller': controller,
                                    'control.backend': 'reference'})
        assert ref.backend == 'reference' and ctrl_config.law(ref) is pc
    base, _ = ctrl_config.build({**schema.defaults(), 'controller': 'baseline',
                                 'control.backend': 'compiled'})
    assert ctrl_config.law(base) is baseline_control      # one form
    with pytest.raises(ValueError, match='backend'):
        dataclasses.replace(_base('paper'), backend='fast')
    with pytest.raises(ValueError, match='control.backend'):
        ctrl_config.build({**schema.defaults(), 'control.backend': 'fast'})
    assert schema.defaults()['control.backend'] == 'compiled'
