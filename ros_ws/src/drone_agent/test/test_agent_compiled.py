"""control.backend: the compiled agent step equals the reference (drone_agent.agent_compiled).

Chains of steps on random onboard data, for every branch of the law: both gain sets,
every differentiator and ``u_par`` mode, the AMFC projection, rotors that saturate (the
anti-windup holds), the own-weight estimate with and without the payload's acceleration, a
joining agent, the filter-only radio case. Each step's outputs and the whole next state are
compared to the reference's at 1e-12; the state of the compiled chain is its own (it never
reads the reference's), so round-off may grow along the chain and still has to stay within
the bound. Whole flights: tests/test_agent_compiled_flight.py.
"""
import copy
import dataclasses
import pickle
import zlib

from drone_agent import agent_compiled as cc
from drone_agent import agent_control as ac
from drone_agent import agent_kernel_abi as abi
from drone_agent import agent_runner
from drone_agent import config as agent_config
from drone_agent import radio_fallback as rf
import numpy as np
from payload_common import amfc
from payload_common import params as schema
from payload_common import rotors
from payload_common.so3 import exp_so3
import pytest

TOL = 1e-12
DT = 0.005
OUT_FIELDS = ('thrust', 'torque_body', 'q_hat', 'dq_hat', 'u_world', 'Phi_d', 'mass_est')


def _cfg(controller='paper', actuators=False, index=1, **kw):
    cfg, dt = agent_config.build({**schema.defaults(), 'controller': controller,
                                  'actuators.enabled': actuators}, index)
    assert dt == DT
    return dataclasses.replace(cfg, **kw)


def _ff(cfg, name, mode):
    return dataclasses.replace(getattr(cfg, name), mode=mode)


def _variants():
    """(name, config): every branch of agent_control.step."""
    paper, tracking = _cfg('paper'), _cfg('tracking')
    out = [('paper', paper), ('tracking', tracking),
           ('paper rotors', _cfg('paper', True, index=2)),
           ('tracking rotors', _cfg('tracking', True, index=3))]
    for mode in ('analytic', 'levant', 'filtered', 'none'):
        out.append((f'ff3 {mode}', dataclasses.replace(tracking,
                                                       ff3=_ff(tracking, 'ff3', mode))))
    for mode in ('levant', 'filtered', 'none'):
        out.append((f'ff4 {mode}', dataclasses.replace(
            tracking, ff4_angle=_ff(tracking, 'ff4_angle', mode),
            ff4_rate=_ff(tracking, 'ff4_rate', mode))))
    for mode in ac.U_PAR_MODES:
        out.append((f'u_par {mode}', dataclasses.replace(tracking, u_par_mode=mode)))
    a3 = tracking.amfc3
    bounded = amfc.AmfcConfig(n=3, q=a3.q, r=a3.r, gamma1=a3.gamma1, gamma2=a3.gamma2,
                              beta1=a3.beta1, beta2=a3.beta2,
                              a_hat_max=[0.05, np.inf, 0.02])
    out.append(('amfc3 projection', dataclasses.replace(tracking, amfc3=bounded)))
    w = tracking.weight
    out += [('weight turn, no inertia, no norm', dataclasses.replace(
        tracking, weight=dataclasses.replace(w, turn=True, inertia=False, mass_norm=0.0))),
        ('weight no motor lag', dataclasses.replace(
            tracking, weight=dataclasses.replace(w, motor_time_constant=0.0)))]
    weak = rotors.RotorGeometry(layout='x', arm_length=0.2, yaw_coefficient=0.02,
                                thrust_max=4.5)
    out += [('saturating rotors', dataclasses.replace(tracking, rotors=weak)),
            ('saturating rotors paper', dataclasses.replace(paper, rotors=weak))]
    return out


VARIANTS = _variants()


def _inputs(rng, R_drone, omega_drone, acc=True, t=0.0, wave=None):
    """Onboard data near hover: the link, the payload and the set-point slow random waves
    (``wave``: amplitudes, frequencies, phases; none: a random sample) plus noise, the
    drone's attitude and rates given (:func:`_chain`'s attitude plant)."""
    if wave is None:
        wave = _wave(rng)
    amp, freq, phase = wave
    s = amp * np.sin(freq * t + phase)                 # (8, 3)
    q = np.array([0.25, -0.1, 1.0]) + s[0]
    q /= np.linalg.norm(q)
    rho = np.array([1.0, 0.0, 0.0])
    r_o = exp_so3(s[1])
    noise = 0.005 * rng.standard_normal((4, 3))
    return ac.AgentInputs(
        rel_pos_world=r_o @ rho - 2.0 * q + noise[0], rel_acc_world=s[2] + noise[1],
        R_world_payload=r_o, omega_payload_frd=s[3], domega_payload_frd=s[4] + noise[2],
        R_world_drone=R_drone, omega_drone_frd=omega_drone, q_des_world=q + s[5],
        dq_des_world=s[6], force_des=12.0 + 3.0 * s[7][0],
        acc_payload_world=s[7] + noise[3] if acc else None)


def _wave(rng):
    amp = np.array([0.1, 0.1, 0.3, 0.2, 0.5, 0.05, 0.1, 1.0])[:, None] * rng.random((8, 3))
    return amp, rng.uniform(0.5, 6.0, (8, 3)), rng.uniform(0.0, 6.3, (8, 3))


def _assert_close(a, b, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    err = np.abs(a - b)
    bound = TOL * np.maximum(1.0, np.abs(b))
    assert np.all(err <= bound), f'{what}: |compiled - reference| = {err.max():.3g}'


def _assert_same_step(ref, comp, what):
    (s_ref, o_ref), (s_comp, o_comp) = ref, comp
    assert isinstance(s_comp, cc.CompiledAgentState)
    for name in OUT_FIELDS:
        _assert_close(getattr(o_comp, name), getattr(o_ref, name), f'{what}: {name}')
    assert o_comp.saturated == o_ref.saturated, what
    assert all(type(v) is bool for v in o_comp.saturated)
    _assert_close(s_comp.buf, cc.pack_state(s_ref), f'{what}: state')
    assert s_comp.weight.joining == s_ref.weight.joining
    assert s_comp.kf.initialized == s_ref.kf.initialized


def _chain(cfg, n, rng, acc=True, joining=False, tilt=0.1, inertia=1.0):
    """n steps of both backends, each on its own state; returns the count of saturated steps.

    The drone's attitude is a closed loop: a rigid body of inertia ``inertia`` [kg m^2] on
    the reference's torque (open-loop random rates make AMFC-4's adaptation diverge, and a
    diverged chain tests little: the chain must stay bounded), starting ``tilt`` [rad] off.
    """
    s_ref = ac.initial_state(cfg, joining=joining)
    s_comp = cc.initial_state(cfg, joining=joining)
    R, w = exp_so3(tilt * rng.standard_normal(3)), np.zeros(3)
    wave = _wave(rng)
    saturated = 0
    for k in range(n):
        inp = _inputs(rng, R, w, acc=acc, t=k * DT, wave=wave)
        ref = ac.step(cfg, s_ref, inp, DT)
        comp = cc.step(cfg, s_comp, inp, DT)
        _assert_same_step(ref, comp, f'step {k}')
        (s_ref, o_ref), (s_comp, _) = ref, comp
        saturated += any(o_ref.saturated)
        w = w + DT * o_ref.torque_body / inertia
        R = R @ exp_so3(DT * w)
    assert float(np.abs(s_comp.buf).max()) < 1e6
    return saturated


@pytest.mark.parametrize('name,cfg', VARIANTS, ids=[n for n, _ in VARIANTS])
def test_compiled_chain_equals_the_reference(name, cfg):
    saturated = _chain(cfg, 250, np.random.default_rng(zlib.crc32(name.encode())))
    if 'saturating' in name:          # the anti-windup holds ran (else this tests nothing)
        assert saturated > 20, saturated


def test_large_attitude_errors_saturate_the_default_rotors_equally():
    assert _chain(_cfg('tracking', True), 200, np.random.default_rng(5), tilt=1.0) > 10


@pytest.mark.parametrize('controller', ['paper', 'tracking'])
@pytest.mark.parametrize('acc', [True, False])
def test_joining_and_missing_payload_acceleration(controller, acc):
    _chain(_cfg(controller, True), 60, np.random.default_rng(7), acc=acc, joining=True)
    _chain(_cfg(controller), 60, np.random.default_rng(8), acc=acc)


def test_step_takes_a_reference_state_and_the_state_reads_as_the_reference():
    cfg = _cfg('tracking', True)
    rng = np.random.default_rng(3)
    s_ref = ac.initial_state(cfg)
    level, still = np.eye(3), np.zeros(3)
    for _ in range(30):
        s_ref, _ = ac.step(cfg, s_ref, _inputs(rng, level, still), DT)
    inp = _inputs(rng, level, still)
    _assert_same_step(ac.step(cfg, s_ref, inp, DT), cc.step(cfg, s_ref, inp, DT), 'mixed')
    comp = cc.CompiledAgentState(cc.pack_state(s_ref))
    np.testing.assert_array_equal(cc.pack_state(comp.to_reference()), comp.buf)
    assert comp.weight.mass == s_ref.weight.mass
    np.testing.assert_array_equal(comp.amfc3.a_hat, s_ref.amfc3.a_hat)
    for clone in (copy.deepcopy(comp), pickle.loads(pickle.dumps(comp))):
        np.testing.assert_array_equal(clone.buf, comp.buf)
        assert clone.kf.p_qq == s_ref.kf.p_qq
    with pytest.raises(AttributeError):
        comp.no_such_field
    with pytest.raises(ValueError, match='agent kernel state'):
        cc.CompiledAgentState(np.zeros(3))


def test_filter_only_radio_case_runs_on_a_compiled_state():
    """The runner's case ``none`` (real time, no radio yet) steps the link filter of a
    compiled state; the next compiled step continues from it as the reference does."""
    cfg = _cfg('tracking')
    fallback = rf.FallbackConfig(period_s=DT, max_input_age_s=1.0)
    runs = {}
    for backend in ('reference', 'compiled'):
        run = agent_runner.AgentRunner(dataclasses.replace(cfg, backend=backend), DT,
                                       fallback, agent_runner.REALTIME)
        rng = np.random.default_rng(11)
        outs = []
        for k in range(6):
            inp = _inputs(rng, np.eye(3), np.zeros(3))
            rel = dict(rel_pos_world=inp.rel_pos_world, rel_acc_world=inp.rel_acc_world)
            imu = dict(R_world_drone=inp.R_world_drone, omega_drone_frd=inp.omega_drone_frd)
            if k == 3:
                run.on_radio(0, rf.RadioSample(
                    stamp_ns=3 * 5_000_000, q_des_world=inp.q_des_world,
                    dq_des_world=inp.dq_des_world, force_des=inp.force_des,
                    R_world_payload=inp.R_world_payload,
                    omega_payload_frd=inp.omega_payload_frd,
                    domega_payload_frd=inp.domega_payload_frd,
                    acc_payload_world=inp.acc_payload_world))
            run.on_onboard('relative', k * 5_000_000, rel)
            _, done = run.on_onboard('imu', k * 5_000_000, imu)
            outs.append(done)
        runs[backend] = outs
    assert [o.case for o in runs['compiled']] == [o.case for o in runs['reference']]
    assert runs['reference'][0].outputs is None and runs['reference'][3].outputs is not None
    for ref, comp in zip(runs['reference'], runs['compiled']):
        if ref.outputs is not None:
            for name in OUT_FIELDS:
                _assert_close(getattr(comp.outputs, name), getattr(ref.outputs, name), name)


def test_same_errors_as_the_reference():
    cfg = _cfg('tracking')
    state = cc.initial_state(cfg)
    inp = _inputs(np.random.default_rng(1), np.eye(3), np.zeros(3))
    for bad in (0.0, -DT, float('nan')):
        with pytest.raises(ValueError) as ref_err:
            ac.step(cfg, ac.initial_state(cfg), inp, bad)
        with pytest.raises(ValueError) as comp_err:
            cc.step(cfg, state, inp, bad)
        assert str(comp_err.value) == str(ref_err.value)
    with pytest.raises(ValueError, match='backend'):
        _cfg('tracking', backend='fast')
    with pytest.raises(ValueError, match='control.backend'):
        schema.resolve({**schema.defaults(), 'control.backend': 'fast'})


def test_law_follows_control_backend():
    flat = {**schema.defaults(), 'controller': 'tracking'}
    for backend, law in (('compiled', cc), ('reference', ac)):
        cfg, _ = agent_config.build({**flat, 'control.backend': backend}, 1)
        assert cfg.backend == backend and agent_config.law(cfg) is law
    base, _ = agent_config.build({**flat, 'controller': 'baseline',
                                  'control.backend': 'compiled'}, 1)
    assert agent_config.law(base).__name__ == 'drone_agent.baseline_agent'


def test_layout_constants_match_the_reference():
    assert abi.THRUST_EPS == ac.THRUST_EPS
    assert set(abi.FF_CODES) == set(ac.FF_MODES)
    assert set(abi.UPAR_CODES) == set(ac.U_PAR_MODES)
    assert ac.BACKENDS == schema.BACKENDS
    from drone_agent import agent_kernels
    assert agent_kernels._LAMBDA_TOL == rotors._LAMBDA_TOL
    assert agent_kernels._TAKE_OVER_MIN_TILT == ac.TAKE_OVER_MIN_TILT
    for name, cfg in VARIANTS:
        vec = cc.config_vector(cfg)
        assert vec.shape == (abi.N_CFG,) and cc.config_vector(cfg) is vec, name
    assert cc.pack_state(ac.initial_state(VARIANTS[0][1])).shape == (abi.N_STATE,)


def test_kernel_cross_product_is_so3s():
    """The kernel's scalar cross product (compiled code cannot call so3)."""
    from drone_agent import agent_kernels
    from payload_common import so3
    rng = np.random.default_rng(4)
    for _ in range(100):
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert agent_kernels._cross.py_func(*a, *b) == so3.cross_single(a.tolist(), b.tolist())


def test_kernel_is_the_ahead_of_time_module():
    """The set-up compiled the kernel of these sources: no flight compiles or imports numba
    (fails when tools/setup.sh did not build drone_agent_kernels, or built other sources)."""
    assert cc.KERNELS_FROM == 'aot'
    import drone_agent_kernels
    assert drone_agent_kernels.source_stamp() == abi.source_stamp()


def test_stamp_covers_the_layouts(tmp_path):
    """An extension built with other offsets must not match: the stamp hashes the layout
    module too, not only the kernel's source (a stale AOT module would otherwise read the
    buffers with the old offsets)."""
    import importlib.util
    import pathlib
    here = pathlib.Path(abi.__file__)
    for name in ('agent_kernels.py', 'agent_kernel_abi.py'):
        (tmp_path / name).write_bytes((here.parent / name).read_bytes())

    def stamp():
        spec = importlib.util.spec_from_file_location('abi_copy', tmp_path / 'agent_kernel_abi.py')
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod.source_stamp()

    assert stamp() == abi.source_stamp()
    text = (tmp_path / 'agent_kernel_abi.py').read_text()
    (tmp_path / 'agent_kernel_abi.py').write_text(text.replace('N_OUT = 21', 'N_OUT = 22'))
    assert stamp() != abi.source_stamp()
