"""payload_common.rotors: rotor geometry and the saturating allocation (thrust, roll/pitch,
yaw given up first)."""
import math

import numpy as np
from payload_common import rotors
import pytest

E3 = np.array([0.0, 0.0, 1.0])


def _geo(layout='x', f_max=12.5):
    return rotors.RotorGeometry(layout=layout, arm_length=0.45, yaw_coefficient=0.016,
                                thrust_max=f_max)


@pytest.mark.parametrize('layout', rotors.LAYOUTS)
def test_effectiveness_is_newton_euler_of_the_rotor_forces(layout):
    """Independent check: sum of r_j x (-f_j e3) plus the drag torques s_j k_m f_j e3."""
    geo = _geo(layout)
    start = math.pi / 4 if layout == 'x' else 0.0
    rng = np.random.default_rng(1)
    for _ in range(20):
        f = rng.uniform(0.0, 12.5, size=4)
        tau = np.zeros(3)
        for j in range(4):
            a = start + j * math.pi / 2
            r = 0.45 * np.array([math.cos(a), math.sin(a), 0.0])
            tau += np.cross(r, -f[j] * E3) + (1.0 if j % 2 == 0 else -1.0) * 0.016 * f[j] * E3
        thrust, torque = geo.wrench(f)
        assert thrust == pytest.approx(f.sum(), abs=1e-12)
        np.testing.assert_allclose(torque, tau, atol=1e-12)


def test_x_layout_signs_right_rotors_lifting_roll_left_front_rotors_pitch_up():
    geo = _geo('x')
    _, tau = geo.wrench([1.0, 1.0, 0.0, 0.0])          # front-right, back-right
    assert tau[0] < 0.0 and abs(tau[1]) < 1e-12
    _, tau = geo.wrench([1.0, 0.0, 0.0, 1.0])          # front-right, front-left
    assert tau[1] > 0.0 and abs(tau[0]) < 1e-12


def test_hover_shares_thrust_equally_and_feasible_requests_are_delivered_exactly():
    geo = _geo()
    alloc = rotors.allocate(geo, 22.0, np.zeros(3))
    np.testing.assert_allclose(alloc.rotor_thrust, [5.5] * 4, atol=1e-12)
    assert alloc.saturated == (False,) * 4
    alloc = rotors.allocate(geo, 22.0, [0.8, -0.5, 0.05])
    assert alloc.saturated == (False,) * 4
    thrust, tau = geo.wrench(alloc.rotor_thrust)
    assert thrust == pytest.approx(22.0, abs=1e-12)
    np.testing.assert_allclose(tau, [0.8, -0.5, 0.05], atol=1e-12)
    # an allocated command, allocated again, is not reported as cut (round-off)
    again = rotors.allocate(geo, alloc.thrust, alloc.torque)
    assert again.saturated == (False,) * 4


def test_random_requests_stay_within_rotor_limits_and_match_the_delivered_wrench():
    geo = _geo()
    rng = np.random.default_rng(2)
    for _ in range(500):
        req_t = rng.uniform(-10.0, 70.0)
        req_tau = rng.normal(scale=[5.0, 5.0, 0.5])
        alloc = rotors.allocate(geo, req_t, req_tau)
        assert np.all(alloc.rotor_thrust >= 0.0) and np.all(alloc.rotor_thrust <= 12.5)
        thrust, tau = geo.wrench(alloc.rotor_thrust)
        assert thrust == pytest.approx(alloc.thrust, abs=1e-9)
        np.testing.assert_allclose(tau, alloc.torque, atol=1e-9)


def test_priorities_yaw_given_up_first_then_roll_pitch_scaled_thrust_kept():
    geo = _geo()
    # big yaw on top of a feasible roll: roll delivered, yaw cut
    alloc = rotors.allocate(geo, 22.0, [1.0, 0.0, 35.0])
    assert alloc.saturated == (False, False, False, True)
    assert alloc.thrust == 22.0 and alloc.torque[0] == pytest.approx(1.0)
    assert 0.0 < alloc.torque[2] < 35.0
    # too much roll/pitch: scaled with its direction kept, thrust kept, yaw cut
    alloc = rotors.allocate(geo, 22.0, [30.0, -15.0, 0.2])
    assert alloc.saturated == (False, True, True, True)
    assert alloc.thrust == 22.0
    assert alloc.torque[0] / alloc.torque[1] == pytest.approx(-2.0)
    assert 0.0 <= alloc.torque[2] < 0.2                # what room is left, if any
    # thrust clipped to [0, 4 f_max]
    assert rotors.allocate(geo, 80.0, np.zeros(3)).thrust == 50.0
    assert rotors.allocate(geo, -3.0, np.zeros(3)).saturated[0]


def test_torque_max_at_half_collective():
    geo = _geo('x')
    roll, pitch, yaw = geo.torque_max
    assert roll == pytest.approx(12.5 / 2 * 4 * 0.45 / math.sqrt(2))
    assert pitch == pytest.approx(roll)
    assert yaw == pytest.approx(12.5 / 2 * 4 * 0.016)
    alloc = rotors.allocate(geo, 25.0, [roll, 0.0, 0.0])
    assert not alloc.saturated[1]
    assert rotors.allocate(geo, 25.0, [roll * 1.01, 0.0, 0.0]).saturated[1]


@pytest.mark.parametrize('kw', [dict(layout='h'), dict(arm_length=0.0),
                                dict(yaw_coefficient=-1.0), dict(thrust_max=float('nan'))])
def test_bad_geometry_is_rejected(kw):
    args = dict(layout='x', arm_length=0.45, yaw_coefficient=0.016, thrust_max=12.5)
    args.update(kw)
    with pytest.raises(ValueError):
        rotors.RotorGeometry(**args)
