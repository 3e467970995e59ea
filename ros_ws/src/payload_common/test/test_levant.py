"""payload_common.levant: the one super-twisting differentiator (boundary layer sat(s/eps))."""
import math

import numpy as np
from payload_common import levant
import pytest

CFG = levant.LevantConfig(k1=10.0, k2=1.0, eps=0.01)   # the authors' constants (errata 9)
DT = 0.005


def _track(cfg, signal, deriv, t_end=20.0, settle=10.0):
    st = levant.init(signal(0.0))
    worst = 0.0
    for k in range(1, int(round(t_end / DT))):
        t = k * DT
        st, der = levant.step(cfg, st, signal(t), DT)
        if t > settle:
            worst = max(worst, float(np.max(np.abs(der - deriv(t)))))
    return worst


def test_tracks_the_derivative_of_smooth_signals():
    worst = _track(CFG, lambda t: np.array([math.sin(0.5 * t), math.cos(0.3 * t)]),
                   lambda t: np.array([0.5 * math.cos(0.5 * t), -0.3 * math.sin(0.3 * t)]))
    assert worst < 0.02


def test_one_step_is_the_documented_formula():
    z0, z1, f = [0.3, -0.002, 0.0], [0.1, -0.2, 0.5], [0.25, 0.001, 0.0]
    deriv, z0n, z1n = levant.update(CFG, z0, z1, f, DT)
    for j in range(3):
        s = z0[j] - f[j]
        sat = max(-1.0, min(1.0, s / CFG.eps))
        v = z1[j] - CFG.k1 * math.sqrt(abs(s)) * sat
        assert deriv[j] == pytest.approx(v, rel=1e-15, abs=1e-18)
        assert z0n[j] == pytest.approx(z0[j] + DT * v, rel=1e-15)
        assert z1n[j] == pytest.approx(z1[j] - DT * CFG.k2 * sat, rel=1e-15)


def test_saturation_is_the_boundary_layer_not_the_smooth_sign():
    """Outside |s| >= eps the k2 term is exactly Levant's sign term (decision, module doc)."""
    _, _, z1n = levant.update(CFG, [CFG.eps, 0.5 * CFG.eps], [0.0, 0.0], [0.0, 0.0], 1.0)
    assert z1n[0] == -CFG.k2                       # sat(1) = 1; s/(|s|+eps) would give 1/2
    assert z1n[1] == pytest.approx(-0.5 * CFG.k2)  # linear inside the layer


def test_outside_the_layer_it_is_the_sign_differentiator():
    """For |s| >= eps every step equals the discontinuous Levant (1998) step."""
    rng = np.random.default_rng(3)
    for _ in range(100):
        z0, z1, f = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        s = z0 - f
        if np.min(np.abs(s)) < CFG.eps:
            continue
        deriv, z0n, z1n = levant.update(CFG, z0.tolist(), z1.tolist(), f.tolist(), DT)
        v = z1 - CFG.k1 * np.sqrt(np.abs(s)) * np.sign(s)
        np.testing.assert_allclose(deriv, v, rtol=1e-14)
        np.testing.assert_allclose(z1n, z1 - DT * CFG.k2 * np.sign(s), rtol=1e-14)


def test_step_and_update_agree():
    st = levant.init([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    sig = np.array([1.1, 1.9, 3.0, 4.2, 4.0, 6.001])
    nxt, der = levant.step(CFG, st, sig, DT)
    d, z0n, z1n = levant.update(CFG, st.z0.tolist(), st.z1.tolist(), sig.tolist(), DT)
    np.testing.assert_array_equal(der, d)
    np.testing.assert_array_equal(nxt.z0, z0n)
    np.testing.assert_array_equal(nxt.z1, z1n)


@pytest.mark.parametrize('kw', [dict(k1=0.0, k2=1.0, eps=0.01), dict(k1=1.0, k2=-1.0, eps=0.01),
                                dict(k1=1.0, k2=1.0, eps=float('nan'))])
def test_bad_gains_raise(kw):
    with pytest.raises(ValueError, match='must be a positive finite float'):
        levant.LevantConfig(**kw)


def test_no_defaults():
    with pytest.raises(TypeError):
        levant.LevantConfig()   # noqa: the gains come from the parameter schema
