"""Tests of the Lemma-1 AMFC core (payload_common.amfc)."""
import math

import numpy as np
from payload_common import amfc
import pytest


def _rk4(f, y0, t_end, n_steps):
    y = np.array(y0, dtype=float)
    h = t_end / n_steps
    for _ in range(n_steps):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return y


def _table1_amfc1(n=1):
    return amfc.AmfcConfig.uniform(n, q=1.0, r=1.0, gamma1=1e3, gamma2=1e3,
                                   beta1=1.0, beta2=1.0)


def test_initial_state_errata10():
    st = amfc.initial_state(_table1_amfc1(3))
    np.testing.assert_array_equal(st.p, np.ones(3))
    np.testing.assert_array_equal(st.a_hat, np.zeros(3))
    np.testing.assert_array_equal(st.g_hat, np.zeros(3))
    np.testing.assert_array_equal(st.zeta, np.zeros(3))


@pytest.mark.parametrize('field, value', [
    ('q', [1.0, 0.0, 1.0]), ('r', [1.0, -1.0, 1.0]), ('gamma1', [1.0, 1.0]),
    ('gamma2', [1.0, math.nan, 1.0]), ('beta1', 0.0), ('beta2', -1.0), ('beta1', math.inf),
    ('n', 0),
])
def test_config_validation_names_field(field, value):
    kwargs = dict(n=3, q=np.ones(3), r=np.ones(3), gamma1=np.ones(3), gamma2=np.ones(3),
                  beta1=1.0, beta2=1.0)
    kwargs[field] = value
    with pytest.raises(ValueError, match=field):
        amfc.AmfcConfig(**kwargs)


def test_config_arrays_are_read_only():
    cfg = _table1_amfc1(3)
    with pytest.raises(ValueError):
        cfg.q[0] = 2.0


def test_bad_dt_and_shapes_raise():
    cfg = _table1_amfc1(3)
    st = amfc.initial_state(cfg)
    with pytest.raises(ValueError, match='dt'):
        amfc.step(cfg, st, np.zeros(3), np.zeros(3), np.zeros(3), 0.0)
    with pytest.raises(ValueError, match='shape'):
        amfc.step(cfg, st, np.zeros(2), np.zeros(3), np.zeros(3), 0.005)


def test_riccati_scalar_exact_matches_fine_rk4():
    for a in (-30.0, -1.0, 0.0, 0.7, 25.0):
        for p0 in (1e-3, 1.0, 40.0):
            for q, r in ((1.0, 1.0), (0.3, 4.0)):
                dt = 0.05
                exact = amfc.riccati_scalar_exact(p0, a, q, r, dt)
                ref = _rk4(lambda p: np.array([2 * a * p[0] - r * p[0] ** 2 + 2 * q]),
                           [p0], dt, 20000)[0]
                assert exact == pytest.approx(ref, rel=1e-10, abs=1e-12)
                assert exact > 0.0


def test_riccati_matrix_exact_matches_fine_rk4():
    rng = np.random.default_rng(3)
    n = 3
    m = rng.normal(size=(n, n))
    q = m @ m.T + 0.5 * np.eye(n)
    m = rng.normal(size=(n, n))
    r = m @ m.T + 0.5 * np.eye(n)
    a = np.diag(rng.normal(size=n))
    m = rng.normal(size=(n, n))
    p0 = m @ m.T + np.eye(n)

    def f(pv):
        pm = pv.reshape(n, n)
        return (a.T @ pm + pm @ a - pm @ r @ pm + 2 * q).reshape(-1)

    ref = _rk4(f, p0.reshape(-1), 0.05, 5000).reshape(n, n)
    exact = amfc.riccati_matrix_exact(p0, a, q, r, 0.05)
    np.testing.assert_allclose(exact, ref, rtol=1e-9, atol=1e-10)


def test_one_step_matches_fine_solution_of_frozen_odes():
    """Over one step the adaptation ODEs (frozen x, sigma, and P in g/nu) are solved exactly."""
    cfg = amfc.AmfcConfig(n=2, q=np.array([1.0, 2.0]), r=np.array([1.0, 0.5]),
                          gamma1=np.array([1e3, 10.0]), gamma2=np.array([1e3, 3.0]),
                          beta1=1.0, beta2=0.7)
    st = amfc.AmfcState(p=np.array([1.3, 0.4]), a_hat=np.array([0.2, -0.5]),
                        g_hat=np.array([-0.3, 1.0]), zeta=np.array([0.1, -0.2]))
    x = np.array([0.5, -1.0])
    x_d = np.array([0.7, -0.4])
    dt = 0.005
    nxt, _ = amfc.step(cfg, st, x, x_d, np.zeros(2), dt)
    sig = x_d - x + st.zeta
    for i in range(2):
        p, a, s, xi = st.p[i], st.a_hat[i], sig[i], x[i]
        g1, g2, q, r = cfg.gamma1[i], cfg.gamma2[i], cfg.q[i], cfg.r[i]

        def f(y):
            return np.array([
                2 * a * y[0] - r * y[0] ** 2 + 2 * q,
                -g1 * p * s - cfg.beta1 * g1 * y[1],
                -g2 * p * s * (xi - s) - cfg.beta2 * g2 * y[2],
            ])

        ref = _rk4(f, [p, st.g_hat[i], st.a_hat[i]], dt, 4000)
        assert nxt.p[i] == pytest.approx(ref[0], rel=1e-11)
        assert nxt.g_hat[i] == pytest.approx(ref[1], rel=1e-10, abs=1e-13)
        assert nxt.a_hat[i] == pytest.approx(ref[2], rel=1e-10, abs=1e-13)
    np.testing.assert_allclose(nxt.zeta, st.zeta + dt * (x_d - x), rtol=0, atol=1e-15)


def test_explicit_euler_would_diverge_but_exact_form_does_not():
    """At Table-I gains and dt = 5 ms the leakage rate is 5: the Euler multiplier is -4."""
    cfg = _table1_amfc1(1)
    dt = 0.005
    assert abs(1.0 - cfg.beta1 * cfg.gamma1[0] * dt) > 1.0
    st = amfc.AmfcState(p=np.ones(1), a_hat=np.zeros(1), g_hat=np.array([10.0]),
                        zeta=np.zeros(1))
    for _ in range(200):
        st, _ = amfc.step(cfg, st, np.zeros(1), np.zeros(1), np.zeros(1), dt)
    assert abs(st.g_hat[0]) < 1e-12


def test_matrix_path_equals_scalar_path_on_random_diagonal_cases():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(1, 7))
        cfg = amfc.AmfcConfig(n=n, q=rng.uniform(0.1, 3, n), r=rng.uniform(0.1, 3, n),
                              gamma1=10 ** rng.uniform(-2, 3, n),
                              gamma2=10 ** rng.uniform(-2, 3, n),
                              beta1=float(10 ** rng.uniform(-3, 0)),
                              beta2=float(10 ** rng.uniform(-3, 0)))
        mcfg = amfc.AmfcMatrixConfig.from_diagonal(cfg)
        st = amfc.AmfcState(p=rng.uniform(0.2, 3, n), a_hat=rng.normal(size=n),
                            g_hat=rng.normal(size=n), zeta=rng.normal(size=n))
        mst = amfc.AmfcMatrixState.from_diagonal(st)
        dt = float(rng.uniform(1e-3, 1e-2))
        for _ in range(5):
            x, x_d, dx_d = rng.normal(size=(3, n))
            sig = x_d - x + st.zeta
            # Round-off scale of each update: the largest term it sums (1/beta amplifies).
            scale_g = 1.0 + np.max(np.abs(st.p * sig)) / cfg.beta1 + np.max(np.abs(st.g_hat))
            scale_a = (1.0 + np.max(np.abs(st.p * sig * (x - sig))) / cfg.beta2
                       + np.max(np.abs(st.a_hat)))
            st, u = amfc.step(cfg, st, x, x_d, dx_d, dt)
            mst, um = amfc.step_matrix(mcfg, mst, x, x_d, dx_d, dt)
            np.testing.assert_allclose(u, um, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(np.diag(st.p), mst.p, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(np.diag(mst.p), mst.p.diagonal(), rtol=0, atol=0)
            np.testing.assert_allclose(st.a_hat, mst.a_hat, rtol=1e-12, atol=1e-12 * scale_a)
            np.testing.assert_allclose(st.g_hat, mst.g_hat, rtol=1e-12, atol=1e-12 * scale_g)
            np.testing.assert_allclose(st.zeta, mst.zeta, rtol=1e-12, atol=1e-12)


def _simulate_scalar_plant(cfg, a, g, ref, t_end, dt):
    """Plant dx = a x + u + g, integrated exactly with u held over dt."""
    st = amfc.initial_state(cfg)
    x = 0.0
    ead = math.exp(a * dt)
    gain = (ead - 1.0) / a
    errs = []
    t = 0.0
    u = np.zeros(1)
    for _ in range(int(round(t_end / dt))):
        xd, dxd = ref(t)
        st, u = amfc.step(cfg, st, np.array([x]), np.array([xd]), np.array([dxd]), dt)
        errs.append(xd - x)
        x = ead * x + gain * (u[0] + g)
        t += dt
    return st, x, u, np.array(errs)


@pytest.mark.parametrize('a, g', [(-0.5, 2.0), (0.8, -3.0)])
def test_scalar_plant_set_point_converges_to_lemma_equilibrium(a, g):
    cfg = _table1_amfc1(1)
    dt = 0.005
    x_set = 1.5
    st, x, u, errs = _simulate_scalar_plant(cfg, a, g, lambda t: (x_set, 0.0), 30.0, dt)
    assert abs(errs[-1]) < 1e-8
    sig = x_set - x + st.zeta[0]
    p, a_hat = st.p[0], st.a_hat[0]
    # Equilibria of the adaptive laws of Lemma-1 (leakage: no convergence to the true g).
    assert st.g_hat[0] == pytest.approx(-p * sig / cfg.beta1, rel=1e-8)
    assert a_hat == pytest.approx(-p * sig * (x - sig) / cfg.beta2, rel=1e-8)
    assert p == pytest.approx(amfc.riccati_scalar_exact(p, a_hat, 1.0, 1.0, 1e3), rel=1e-10)
    # At rest the applied input cancels the unknown dynamics exactly: u = -(a x + g).
    assert u[0] == pytest.approx(-(a * x + g), rel=1e-8)
    # The estimates absorbed the lumped unknown a x + g (bounded, with integral help).
    assert st.g_hat[0] + a_hat * x + st.zeta[0] != pytest.approx(0.0)


def test_scalar_plant_tracks_sinusoid():
    """Bounded tracking (Lemma-1); 200 Hz sampling reproduces the near-continuous law."""
    cfg = _table1_amfc1(1)
    a, g = -0.5, 2.0

    def ref(t):
        return math.sin(0.5 * t), 0.5 * math.cos(0.5 * t)

    _, _, _, errs = _simulate_scalar_plant(cfg, a, g, ref, 40.0, 0.005)
    _, _, _, errs_fine = _simulate_scalar_plant(cfg, a, g, ref, 40.0, 0.0005)
    assert np.all(np.isfinite(errs))
    # The leaky adaptation (beta = 1) leaves a bounded error of about 0.19 on this
    # unit-amplitude reference (measured at dt = 0.5 ms too): the law, not the sampling.
    assert np.max(np.abs(errs[-2000:])) < 0.25
    # First-order sampling effect: under 2 % of the error amplitude of the fine solution.
    assert np.max(np.abs(errs - errs_fine[::10])) < 0.02 * np.max(np.abs(errs_fine))


def test_scalar_plant_discretisation_converges_with_dt():
    """The sampled law approaches the continuous one: halving dt changes little."""
    cfg = _table1_amfc1(1)

    def ref(t):
        return math.sin(0.5 * t), 0.5 * math.cos(0.5 * t)

    res = {}
    for dt in (0.005, 0.0025, 0.00125):
        st, x, _, _ = _simulate_scalar_plant(cfg, -0.5, 2.0, ref, 10.0, dt)
        res[dt] = x
    d1 = abs(res[0.005] - res[0.0025])
    d2 = abs(res[0.0025] - res[0.00125])
    assert d2 < 0.75 * d1
    assert d1 < 5e-3


def test_fast_step_inlines_riccati_scalar_exact_and_caches_dt():
    """The inlined Riccati update of step() is riccati_scalar_exact, bit for bit, for any dt."""
    rng = np.random.default_rng(42)
    cfg = amfc.AmfcConfig(n=4, q=rng.uniform(0.1, 3.0, 4), r=rng.uniform(0.1, 3.0, 4),
                          gamma1=rng.uniform(0.1, 1e3, 4), gamma2=rng.uniform(0.1, 1e3, 4),
                          beta1=0.7, beta2=1e-3)
    state = amfc.AmfcState(p=rng.uniform(0.2, 4.0, 4), a_hat=np.array([-2.0, -0.1, 0.0, 1.5]),
                           g_hat=rng.normal(size=4), zeta=rng.normal(size=4))
    for dt in (0.005, 0.001, 0.005, 0.02):
        nxt, _ = amfc.step(cfg, state, rng.normal(size=4), rng.normal(size=4),
                           rng.normal(size=4), dt)
        expected = [amfc.riccati_scalar_exact(p, a, q, r, dt) for p, a, q, r in
                    zip(state.p, state.a_hat, cfg.q, cfg.r)]
        assert nxt.p.tolist() == expected
        assert isinstance(nxt, amfc.AmfcState) and nxt.p.shape == (4,)
    assert sorted(cfg._step_constants) == [0.001, 0.005, 0.02]


def _drift_inputs(rng, n, steps):
    """Noisy set-point data that makes the A-hat law drift upwards (sigma ~ -x)."""
    return [tuple(rng.normal(scale=s, size=n) for s in (0.05, 0.005, 0.005))
            for _ in range(steps)]


def test_a_hat_projection_none_or_inf_is_bit_identical_to_the_plain_law():
    rng = np.random.default_rng(3)
    kw = dict(q=1.0, r=1.0, gamma1=1e3, gamma2=1e3, beta1=1.0, beta2=1e-3)
    plain = amfc.AmfcConfig.uniform(3, **kw)
    free = amfc.AmfcConfig.uniform(3, a_hat_max=[math.inf] * 3, **kw)
    assert plain.a_hat_max is None and free._a_max is None
    s1 = s2 = amfc.initial_state(plain)
    for x, x_d, dx_d in _drift_inputs(rng, 3, 200):
        s1, u1 = amfc.step(plain, s1, x, x_d, dx_d, 0.005)
        s2, u2 = amfc.step(free, s2, x, x_d, dx_d, 0.005)
        assert np.array_equal(u1, u2)
        for name in ('p', 'a_hat', 'g_hat', 'zeta'):
            assert np.array_equal(getattr(s1, name), getattr(s2, name))


def test_a_hat_projection_bounds_only_the_chosen_channel_and_matches_matrix_path():
    rng = np.random.default_rng(4)
    kw = dict(q=1.0, r=1.0, gamma1=1e3, gamma2=1e3, beta1=1.0, beta2=1e-3)
    plain = amfc.AmfcConfig.uniform(3, **kw)
    cfg = amfc.AmfcConfig.uniform(3, a_hat_max=[math.inf, math.inf, 0.5], **kw)
    mcfg = amfc.AmfcMatrixConfig.from_diagonal(cfg)
    np.testing.assert_array_equal(mcfg.a_hat_max, cfg.a_hat_max)
    s0 = s1 = amfc.initial_state(cfg)
    ms = amfc.AmfcMatrixState.from_diagonal(s1)
    hit = False
    for x, x_d, dx_d in _drift_inputs(rng, 3, 200):
        s0, _ = amfc.step(plain, s0, x, x_d, dx_d, 0.005)
        s1, u = amfc.step(cfg, s1, x, x_d, dx_d, 0.005)
        ms, um = amfc.step_matrix(mcfg, ms, x, x_d, dx_d, 0.005)
        assert s1.a_hat[2] <= 0.5
        hit = hit or s0.a_hat[2] > 0.5
        np.testing.assert_allclose(u, um, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(s1.a_hat, ms.a_hat, rtol=1e-9, atol=1e-9)
    assert hit, 'the unprojected law must drift past the bound for this test to mean anything'
    assert s0.a_hat[2] > 0.6                          # drift of the plain law (sigma ~ -x)
    np.testing.assert_array_equal(s1.a_hat[:2], s0.a_hat[:2])   # free channels untouched
    assert s1.a_hat[2] == 0.5


@pytest.mark.parametrize('bound', [[1.0, 1.0], [1.0, 0.0, 1.0], [1.0, -1.0, 1.0],
                                   [1.0, math.nan, 1.0], 2.0])
def test_a_hat_projection_validation(bound):
    with pytest.raises(ValueError, match='a_hat_max'):
        amfc.AmfcConfig.uniform(3, a_hat_max=bound)


def test_hold_keeps_the_integrators_of_the_held_channels_only():
    """Anti-windup: held channels keep zeta, g_hat, A_hat; the output is unchanged."""
    cfg = amfc.AmfcConfig.uniform(3, q=1.0, r=1.0, gamma1=10.0, gamma2=10.0)
    rng = np.random.default_rng(5)
    state = amfc.initial_state(cfg)
    for _ in range(5):
        state, _ = amfc.step(cfg, state, rng.normal(size=3), rng.normal(size=3),
                             rng.normal(size=3), 0.005)
    x, x_d, dx_d = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    free, u_free = amfc.step(cfg, state, x, x_d, dx_d, 0.005)
    held, u_held = amfc.step(cfg, state, x, x_d, dx_d, 0.005, hold=(False, True, False))
    np.testing.assert_array_equal(u_free, u_held)
    np.testing.assert_array_equal(held.p, free.p)
    for name in ('zeta', 'g_hat', 'a_hat'):
        assert getattr(held, name)[1] == getattr(state, name)[1]
        assert getattr(free, name)[1] != getattr(state, name)[1]
        assert getattr(held, name)[0] == getattr(free, name)[0]
        assert getattr(held, name)[2] == getattr(free, name)[2]
    none, _ = amfc.step(cfg, state, x, x_d, dx_d, 0.005, hold=(False, False, False))
    np.testing.assert_array_equal(none.zeta, free.zeta)
    with pytest.raises(ValueError, match='hold'):
        amfc.step(cfg, state, x, x_d, dx_d, 0.005, hold=(True,))
