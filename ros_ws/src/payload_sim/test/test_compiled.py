"""sim.backend: the compiled kernels equal the reference forms (payload_sim.compiled).

Each compiled function against its reference on random inputs (states, commands that
saturate the rotors, noisy sensors), the fallbacks and the ahead-of-time module. Whole
flights, compiled vs reference: tests/test_compiled_flights.py.
"""
import math

import numpy as np
import pytest
from payload_common import params as schema
from payload_common import rotors, so3
from payload_sim import actuators, compiled, dynamics, kernel_abi, sensors, simulator

TOL = 1e-12


def _config(**overrides) -> simulator.SimConfig:
    flat = dict(schema.defaults(schema.SIM), **overrides)
    return simulator.build(flat)


def _random_rotation(rng) -> np.ndarray:
    return so3.exp_so3(rng.normal(size=3))


def _random_state(params, rng, rate_scale=1.0) -> dynamics.SystemState:
    q = rng.normal(size=(4, 3)) + np.array([0.0, 0.0, 3.0])   # roughly downward links
    return dynamics.initial_state(
        params, rng.normal(size=3), q, R_world_payload=_random_rotation(rng),
        vel_world=rng.normal(size=3), omega_payload=rate_scale * rng.normal(size=3),
        w_link_world=rate_scale * rng.normal(size=(4, 3)),
        R_world_drone=np.array([_random_rotation(rng) for _ in range(4)]),
        omega_drone=rate_scale * 3.0 * rng.normal(size=(4, 3)))


def _assert_close(a, b, what, tol=TOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    err = float(np.abs(a - b).max(initial=0.0))
    assert err <= tol * scale, f'{what}: |compiled - reference| = {err:.3g}'


ACC_FIELDS = ('acc_payload_world', 'domega_payload', 'dw_link_world', 'domega_drone',
              'dq_link_world', 'ddq_link_world', 'pos_drone_world', 'vel_drone_world',
              'acc_drone_world', 'force_drone_world', 'tension_link')
STATE_FIELDS = ('pos_world', 'vel_world', 'R_world_payload', 'omega_payload', 'q_link_world',
                'w_link_world', 'R_world_drone', 'omega_drone')


def test_kernels_are_the_ahead_of_time_module():
    """The set-up compiled the kernels of these sources: no flight compiles or imports numba
    (fails when tools/setup.sh did not build payload_sim_kernels, or built other sources)."""
    assert compiled.KERNELS_FROM == 'aot'
    import payload_sim_kernels
    assert payload_sim_kernels.source_stamp() == kernel_abi.source_stamp()


def test_kernel_constants_are_the_references():
    from payload_sim import kernels
    assert kernels._ORTHO_FALLBACK == dynamics._ORTHO_FALLBACK
    assert kernels._LAMBDA_TOL == rotors._LAMBDA_TOL


def test_kernel_cross_product_is_so3s():
    """The kernels' scalar cross product (their one, compiled code cannot call so3)."""
    from payload_sim import kernels
    rng = np.random.default_rng(4)
    for _ in range(100):
        a, b = rng.normal(size=3), rng.normal(size=3)
        got = kernels._cross.py_func(*a.tolist(), *b.tolist())
        assert got == so3.cross_single(a.tolist(), b.tolist())
        np.testing.assert_allclose(got, np.cross(a, b), rtol=0.0, atol=1e-15)


@pytest.mark.parametrize('seed', range(6))
@pytest.mark.parametrize('substeps', [1, 3])
def test_step_equals_reference_on_random_states(seed, substeps):
    rng = np.random.default_rng(seed)
    cfg = _config(**{'drones.mass': list(0.7 + 0.8 * rng.random(4)),
                     'drones.inertia_scale': list(0.5 + 1.5 * rng.random(4))})
    state = _random_state(cfg.system, rng)
    thrust = 10.0 + 5.0 * rng.normal(size=4)
    torque = rng.normal(size=(4, 3))
    ref_state, ref_acc = dynamics.step(cfg.system, state, thrust, torque, 0.005, substeps)
    new_state, acc = compiled.step(cfg.system, state, thrust, torque, 0.005, substeps)
    for name in STATE_FIELDS:
        _assert_close(getattr(new_state, name), getattr(ref_state, name), name)
    for name in ACC_FIELDS:
        _assert_close(getattr(acc, name), getattr(ref_acc, name), name)
    assert not acc.acc_payload_world.flags.writeable
    assert not new_state.pos_world.flags.writeable


@pytest.mark.filterwarnings('ignore::RuntimeWarning')   # the reference's NaNs
def test_step_takes_the_reference_fallbacks():
    """A rotation that drifts past Newton-Schulz's range: the SVD projection of the
    reference (bit for bit, it is the reference step); non-finite: the reference's error."""
    rng = np.random.default_rng(3)
    cfg = _config()
    state = _random_state(cfg.system, rng, rate_scale=300.0)
    thrust, torque = np.full(4, 12.0), np.zeros((4, 3))
    y = state._packed.copy()
    ref_state, _ = dynamics.step(cfg.system, state, thrust, torque, 0.005)
    new_state, _ = compiled.step(cfg.system, state, thrust, torque, 0.005)
    np.testing.assert_array_equal(new_state._packed, ref_state._packed)
    out_y, buf = np.empty(90), np.empty(kernel_abi.N_ACC)
    c = compiled._system_constants(cfg.system)
    status = compiled.kernels.rk4_step(y, thrust, torque, 0.005, 1, *c, out_y, buf)
    assert status == kernel_abi.ORTHO_FALLBACK
    with pytest.raises(ValueError, match='non-finite'):
        compiled.step(cfg.system, state, np.full(4, 1e300), torque, 0.005)
    with pytest.raises(ValueError, match='thrust'):
        compiled.step(cfg.system, state, [1.0, math.nan, 1.0, 1.0], torque, 0.005)


@pytest.mark.parametrize('time_constant', [0.0, 0.02])
@pytest.mark.parametrize('layout', ['x', 'plus'])
def test_actuator_step_equals_reference(time_constant, layout):
    rng = np.random.default_rng(7)
    cfg = _config(**{'actuators.motor_time_constant': time_constant,
                     'actuators.layout': layout,
                     'actuators.rotor_thrust_max': [6.0, 7.0, 8.0, 9.0]}).actuators
    rotor_thrust = rng.uniform(0.0, 6.0, size=(4, 4))
    n_sat = 0
    for _ in range(200):
        thrust = rng.uniform(-5.0, 40.0, size=4)        # below 0 and above 4 f_max too
        torque = rng.normal(size=(4, 3)) * rng.choice([0.01, 0.5, 3.0])
        torque[rng.random(size=(4, 3)) < 0.1] = 0.0
        ref_next, ref = actuators.step(cfg, rotor_thrust, thrust, torque, 0.005)
        nxt, app = compiled.actuator_step(cfg, rotor_thrust, thrust, torque, 0.005)
        _assert_close(nxt, ref_next, 'rotor thrust')
        _assert_close(app.thrust, ref.thrust, 'thrust')
        _assert_close(app.torque_body, ref.torque_body, 'torque')
        np.testing.assert_array_equal(app.saturated, ref.saturated)
        assert app.saturated.dtype == ref.saturated.dtype
        n_sat += int(ref.saturated.any())
        rotor_thrust = ref_next
    assert 20 < n_sat < 200      # both saturated and unsaturated commands were compared


@pytest.mark.parametrize('noisy', [False, True])
def test_measure_equals_reference_and_draws_the_same_noise(noisy):
    sigmas = {}
    if noisy:
        sigmas = {name: 0.01 * (k + 1) for k, name in enumerate(
            ('noise.rel_position_std', 'noise.rel_acceleration_std',
             'noise.payload_position_std', 'noise.payload_velocity_std',
             'noise.payload_angular_velocity_std', 'noise.payload_angular_acceleration_std',
             'noise.payload_attitude_std', 'noise.payload_acceleration_std',
             'noise.drone_attitude_std', 'noise.drone_angular_velocity_std'))}
    cfg = _config(**sigmas)
    rng = np.random.default_rng(11)
    for seed in range(5):
        state = _random_state(cfg.system, rng)
        acc = dynamics.accelerations(cfg.system, state, 10.0 + rng.normal(size=4),
                                     rng.normal(size=(4, 3)))
        rng_ref, rng_cmp = np.random.default_rng(seed), np.random.default_rng(seed)
        ref = sensors.measure(cfg.sensors, cfg.system, state, acc, rng_ref)
        out = compiled.measure(cfg.sensors, cfg.system, state, acc, rng_cmp)
        assert rng_ref.bit_generator.state == rng_cmp.bit_generator.state
        for group in ('relative', 'payload', 'drones'):
            a, b = getattr(out, group), getattr(ref, group)
            for name in vars(b):
                _assert_close(getattr(a, name), getattr(b, name), f'{group}.{name}')
        if not noisy:   # a zero deviation copies the truth exactly
            np.testing.assert_array_equal(out.payload.pos_world, state.pos_world)
            np.testing.assert_array_equal(out.drones.R_world_drone, state.R_world_drone)


def test_measure_of_a_compiled_step_equals_reference():
    """The sensors read the kernel buffer of a compiled step's accelerations."""
    cfg = _config(**{'noise.rel_position_std': 0.01, 'noise.payload_attitude_std': 0.01})
    rng = np.random.default_rng(5)
    state = _random_state(cfg.system, rng)
    new_state, acc = compiled.step(cfg.system, state, np.full(4, 12.0), np.zeros((4, 3)),
                                   0.005)
    ref = sensors.measure(cfg.sensors, cfg.system, new_state, acc, np.random.default_rng(1))
    out = compiled.measure(cfg.sensors, cfg.system, new_state, acc, np.random.default_rng(1))
    _assert_close(out.relative.pos_rel_world, ref.relative.pos_rel_world, 'pos_rel')
    _assert_close(out.payload.quat_world_payload, ref.payload.quat_world_payload, 'quat')


def test_backend_parameter():
    assert schema.defaults()['sim.backend'] == 'compiled'
    with pytest.raises(ValueError, match='sim.backend'):
        schema.resolve({'sim.backend': 'fast'})
    ref = _config(**{'sim.backend': 'reference'})
    assert ref._impl == (sensors.measure, None)
    assert _config()._impl == (compiled.measure, compiled.advance)


@pytest.mark.parametrize('enabled', [True, False])
def test_advance_equals_reference_along_a_run(enabled):
    """simulator.advance (one fused kernel call) and measure, both backends from one start,
    with commands that saturate the rotors now and then."""
    runs = {}
    for backend in ('reference', 'compiled'):
        cfg = _config(**{'sim.backend': backend, 'actuators.enabled': enabled,
                         'noise.payload_attitude_std': 0.001})
        run = simulator.start(cfg)
        hover = dynamics.hover_inputs(cfg.system, run.state)
        rng = np.random.default_rng(2)
        out = []
        for _ in range(60):
            meas = simulator.measure(cfg, run)
            thrust = hover.thrust * (1.0 + 0.3 * rng.normal(size=4))
            torque = rng.normal(size=(4, 3)) * rng.choice([0.01, 2.0])
            run = simulator.advance(cfg, run, list(thrust), list(torque))
            out.append((meas, run))
        runs[backend] = out
    n_sat = 0
    for (m_ref, r_ref), (m_cmp, r_cmp) in zip(runs['reference'], runs['compiled']):
        assert r_cmp.k == r_ref.k
        _assert_close(r_cmp.state._packed, r_ref.state._packed, 'state', tol=1e-10)
        _assert_close(m_cmp.payload.quat_world_payload, m_ref.payload.quat_world_payload,
                      'quat', tol=1e-10)
        _assert_close(r_cmp.applied.thrust, r_ref.applied.thrust, 'applied thrust', tol=1e-10)
        _assert_close(r_cmp.applied.torque_body, r_ref.applied.torque_body, 'applied torque',
                      tol=1e-10)
        np.testing.assert_array_equal(r_cmp.applied.saturated, r_ref.applied.saturated)
        if enabled:
            _assert_close(r_cmp.rotor_thrust, r_ref.rotor_thrust, 'rotors', tol=1e-10)
        else:
            assert r_cmp.rotor_thrust is None
        n_sat += int(r_ref.applied.saturated.any())
    assert (n_sat > 5) == enabled


@pytest.mark.filterwarnings('ignore::RuntimeWarning')   # the reference's NaNs
def test_advance_falls_back_to_the_reference_error():
    cfg = _config(**{'actuators.enabled': False})
    run = simulator.start(cfg)
    assert compiled.advance(cfg, run, np.full(4, 1e300), np.zeros((4, 3))) is None
    with pytest.raises(ValueError, match='non-finite'):
        simulator.advance(cfg, run, np.full(4, 1e300), np.zeros((4, 3)))
    with pytest.raises(ValueError, match='torque_body'):
        simulator.advance(cfg, run, np.full(4, 10.0), np.full((4, 3), math.inf))


def test_objects_made_without_their_constructors_have_every_field():
    """compiled.measure, compiled.advance and dynamics._state_from_packed fill frozen
    dataclasses' __dict__ directly: each object has exactly its class's fields (a field
    added to a class and not to its fast constructor fails here), each the same value the
    constructor would hold, and the objects stay frozen."""
    import dataclasses
    cfg = _config(**{'noise.rel_position_std': 0.01})
    run = simulator.start(cfg)
    hover = dynamics.hover_inputs(cfg.system, run.state)
    nxt = simulator.advance(cfg, run, hover.thrust, hover.torque_body)
    meas = simulator.measure(cfg, nxt)
    extra = {'_buffer'}          # the kernel buffer behind Accelerations' views
    for obj in (nxt.state, nxt.acc, meas, meas.relative, meas.payload, meas.drones):
        names = {f.name for f in dataclasses.fields(obj)}
        assert set(vars(obj)) - extra == names, type(obj).__name__
        clone = dataclasses.replace(obj) if type(obj) is not dynamics.SystemState else None
        for name in names - {'_packed'}:
            value = getattr(obj, name)
            if clone is not None and isinstance(value, np.ndarray):
                np.testing.assert_array_equal(getattr(clone, name), value)
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, next(iter(names - {'_packed'})), None)
    np.testing.assert_array_equal(nxt.state.pos_world, nxt.state._packed[0:3])
