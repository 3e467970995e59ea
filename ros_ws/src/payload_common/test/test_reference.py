"""Tests of the payload reference trajectory (payload_common.reference)."""
import math

import numpy as np
from payload_common import reference as ref
import pytest


def test_paper_instance_exact():
    cfg = ref.ReferenceConfig.paper()
    for t in np.linspace(0.0, 30.0, 61):
        s = ref.sample(cfg, t)
        w1, w2 = 0.2 * math.pi, 0.1 * math.pi
        np.testing.assert_allclose(
            s.pos_world, [1.2 * math.sin(w1 * t), 4.2 * math.cos(w2 * t), -0.5], atol=1e-14)
        np.testing.assert_allclose(
            s.vel_world, [1.2 * w1 * math.cos(w1 * t), -4.2 * w2 * math.sin(w2 * t), 0.0],
            atol=1e-14)
        np.testing.assert_allclose(
            s.acc_world, [-1.2 * w1 ** 2 * math.sin(w1 * t), -4.2 * w2 ** 2 * math.cos(w2 * t),
                          0.0], atol=1e-14)
    np.testing.assert_array_equal(s.euler_des, np.zeros(3))


def _numeric_derivative(cfg, t, field, h=1e-5):
    a = getattr(ref.sample(cfg, t + h), field)
    b = getattr(ref.sample(cfg, t - h), field)
    return (a - b) / (2.0 * h)


@pytest.mark.parametrize('t', [0.5, 2.3, 3.0, 5.5, 7.9, 12.0])
def test_derivatives_are_consistent(t):
    cfg = ref.ReferenceConfig.paper_smooth(hold_time=2.0, blend_time=6.0)
    np.testing.assert_allclose(_numeric_derivative(cfg, t, 'pos_world'),
                               ref.sample(cfg, t).vel_world, atol=1e-8)
    np.testing.assert_allclose(_numeric_derivative(cfg, t, 'vel_world'),
                               ref.sample(cfg, t).acc_world, atol=1e-8)


def test_smooth_start_is_c2_and_holds_start_point():
    cfg = ref.ReferenceConfig.paper_smooth(hold_time=2.0, blend_time=6.0)
    start = ref.sample(ref.ReferenceConfig.paper(), 0.0).pos_world
    for t in (0.0, 1.0, 2.0):
        s = ref.sample(cfg, t)
        np.testing.assert_allclose(s.pos_world, start, atol=1e-15)
        np.testing.assert_array_equal(s.vel_world, 0.0)
    eps = 1e-9
    for t_knot in (2.0, 8.0):
        lo, hi = ref.sample(cfg, t_knot - eps), ref.sample(cfg, t_knot + eps)
        np.testing.assert_allclose(lo.pos_world, hi.pos_world, atol=1e-8)
        np.testing.assert_allclose(lo.vel_world, hi.vel_world, atol=1e-7)
        np.testing.assert_allclose(lo.acc_world, hi.acc_world, atol=1e-6)
    # After the blend it is the paper's sinusoid delayed by the hold time.
    paper = ref.ReferenceConfig.paper()
    np.testing.assert_allclose(ref.sample(cfg, 10.0).pos_world,
                               ref.sample(paper, 8.0).pos_world, atol=1e-14)


def test_hover_and_multi_term_config():
    hover = ref.ReferenceConfig.hover((1.0, 2.0, -3.0))
    s = ref.sample(hover, 5.0)
    np.testing.assert_array_equal(s.pos_world, [1.0, 2.0, -3.0])
    np.testing.assert_array_equal(s.acc_world, 0.0)
    cfg = ref.ReferenceConfig(amplitude=[[1.0, 0.5], [0.0, 0.0], [0.2, 0.0]],
                              omega=[[1.0, 3.0], [0.0, 0.0], [2.0, 0.0]],
                              phase=np.zeros((3, 2)), offset=(0.0, 0.0, -1.0),
                              euler_des=(0.0, 0.0, 0.3))
    t = 0.7
    s = ref.sample(cfg, t)
    assert s.pos_world[0] == pytest.approx(math.sin(t) + 0.5 * math.sin(3 * t))
    assert s.acc_world[2] == pytest.approx(-0.8 * math.sin(2 * t))
    assert s.euler_des[2] == 0.3


@pytest.mark.parametrize('kwargs, name', [
    (dict(hold_time=-1.0), 'hold_time'), (dict(blend_time=math.nan), 'blend_time'),
    (dict(offset=(0.0, 0.0)), 'offset'), (dict(omega=-np.ones((3, 2))), 'omega'),
    (dict(phase=np.zeros((3, 3))), 'phase'), (dict(amplitude=np.zeros((2, 2))), 'amplitude'),
    (dict(euler_des=(0.0, math.inf, 0.0)), 'euler_des'),
])
def test_validation(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ref.ReferenceConfig(**kwargs)


def _num_derivs(cfg, t, h=1e-3):
    """Finite-difference jerk and snap of the position reference at t."""
    p = [ref.sample(cfg, t + k * h).pos_world for k in (-2, -1, 0, 1, 2)]
    jerk = (p[4] - 2 * p[3] + 2 * p[1] - p[0]) / (2 * h ** 3)
    snap = (p[4] - 4 * p[3] + 6 * p[2] - 4 * p[1] + p[0]) / h ** 4
    return jerk, snap


def test_c4_blend_keeps_jerk_and_snap_continuous_at_both_ends():
    """blend_order 4: the jerk and snap just inside the blend match those outside (C2: the
    jerk jumps at the end, the 8 s torque spike of docs/decisions.md section 12)."""
    c4 = ref.ReferenceConfig(hold_time=2.0, blend_time=6.0, blend_order=4)
    c2 = ref.ReferenceConfig(hold_time=2.0, blend_time=6.0, blend_order=2)
    for t_end in (2.0, 8.0):
        j_in, _ = _num_derivs(c4, t_end - 0.01)
        j_out, _ = _num_derivs(c4, t_end + 0.01)
        assert np.max(np.abs(j_in - j_out)) < 5e-3
    # order of contact 4 at both ends: ds/dx = 630 x^4 (1 - x)^4 (derivatives 2-4 vanish)
    for x in (1e-3, 1.0 - 1e-3):
        y = min(x, 1.0 - x)
        assert ref.smoothstep_c4(x)[1] == pytest.approx(630.0 * y ** 4 * (1 - y) ** 4)
    # C2: at the end of the blend (8 s) the jerk jumps (at its start f - f(0) = 0 hides it)
    j2_in, _ = _num_derivs(c2, 8.0 - 0.01)
    j2_out, _ = _num_derivs(c2, 8.0 + 0.01)
    assert np.max(np.abs(j2_in - j2_out)) > 0.1


def test_c4_smoothstep_derivatives_are_analytic():
    for x in np.linspace(0.05, 0.95, 7):
        s, ds, dds = ref.smoothstep_c4(x)
        h = 1e-5
        sp, dsp, _ = ref.smoothstep_c4(x + h)
        sm, dsm, _ = ref.smoothstep_c4(x - h)
        assert ds == pytest.approx((sp - sm) / (2 * h), rel=1e-6)
        assert dds == pytest.approx((dsp - dsm) / (2 * h), rel=1e-5, abs=1e-6)
    assert ref.smoothstep_c4(0.5)[0] == pytest.approx(0.5)
    assert ref.smoothstep_c4(1.0) == (1.0, 0.0, 0.0)


def test_attitude_blend_starts_level_reaches_the_set_point_and_has_analytic_rates():
    cfg = ref.ReferenceConfig(euler_des=(0.0, 0.0, 0.3), attitude_blend_time=3.0,
                              blend_order=4)
    assert np.all(ref.sample(cfg, 0.0).euler_des == 0.0)
    for t in (0.5, 1.5, 2.9):
        r = ref.sample(cfg, t)
        h = 1e-5
        up, dn = ref.sample(cfg, t + h), ref.sample(cfg, t - h)
        np.testing.assert_allclose(r.euler_rate_des, (up.euler_des - dn.euler_des) / (2 * h),
                                   rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(r.euler_acc_des,
                                   (up.euler_rate_des - dn.euler_rate_des) / (2 * h),
                                   rtol=1e-5, atol=1e-8)
    after = ref.sample(cfg, 3.0)
    np.testing.assert_allclose(after.euler_des, [0.0, 0.0, 0.3])
    assert after.euler_rate_des is None
    # no blend: the set point at once (the paper)
    step = ref.ReferenceConfig(euler_des=(0.0, 0.0, 0.3))
    assert ref.sample(step, 0.0).euler_des[2] == 0.3


def test_bad_blend_order_is_rejected():
    with pytest.raises(ValueError, match='blend_order'):
        ref.ReferenceConfig(blend_order=3)
