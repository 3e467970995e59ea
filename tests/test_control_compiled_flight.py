"""The compiled payload controller flies the reference's flights (control.backend,
payload_controller.control_compiled).

In-process flights (payload_bringup.inprocess) with ``control.backend: reference`` and
``compiled`` from the same parameters and seed, the simulator's backend the same: every
ground-truth state signal of the flight log (payload, drones, links) and the controller's
set-points agree to 1e-9 at every step over 10 s (the hold, the blends and the attitude
blend of ``tracking``, then the sinusoids). The controller step one by one:
ros_ws/src/payload_controller/test/test_control_compiled.py.
"""
import pathlib

import numpy as np
import pytest
from payload_bringup import inprocess
from payload_common import params as schema

TOL = 1e-9
ROOT_YAML = (pathlib.Path(__file__).resolve().parents[1] / 'ros_ws' / 'src' / 'payload_bringup'
             / 'config' / 'payload_transport.yaml')
# Ground-truth state signals of a flight log (payload_bringup.flightlog), then the
# controller's outputs
STATE_SIGNALS = ('pos', 'vel', 'quat', 'omega_body', 'drone_pos', 'drone_vel', 'drone_quat',
                 'drone_omega_body', 'q', 'dq')
SETPOINTS = ('ref_pos', 'ref_quat', 'q_des', 'dq_des', 'force_des')


def _flights(overrides: dict) -> tuple:
    logs = []
    for backend in ('reference', 'compiled'):
        flat = schema.load_files([ROOT_YAML], dict(overrides, **{'control.backend': backend}))
        logs.append(inprocess.run(flat))
    return logs


def _assert_flights_equal(ref, out, steps: int) -> dict:
    assert not ref.failure and not out.failure, (ref.failure, out.failure)
    assert ref.steps == out.steps == steps
    worst = {}
    for name in STATE_SIGNALS + SETPOINTS:
        a, b = getattr(out, name), getattr(ref, name)
        worst[name] = float(np.abs(a - b).max())
    assert max(worst.values()) <= TOL, worst
    # the flight moved: the comparison is not of two resting states
    assert float(np.abs(ref.pos - ref.pos[0]).max()) > 1e-2
    return worst


@pytest.mark.parametrize('overrides', [
    {'controller': 'tracking'},
    {'controller': 'tracking', 'gains.tracking.dxd_source': 'levant',
     'gains.tracking.formation_mode': 'exact'},
], ids=['tracking', 'tracking+levant+exact'])
def test_flight_10s_compiled_controller_equals_reference(overrides):
    """10 s, seed 0, the rotor model (the defaults); the configuration as it flies, and with
    the other dx_d source and formation mode."""
    ref, out = _flights({'duration_s': 10.0, **overrides})
    _assert_flights_equal(ref, out, 2001)


def test_diverging_flight_fails_alike():
    """The paper's gains diverge in this simulation (at 4.05 s): the compiled controller
    follows the reference to round-off up to there (measured: 1.4e-10 at the last step, the
    round-off growing with the divergence) and refuses the same step with the reference's
    error."""
    ref, out = _flights({'duration_s': 10.0, 'controller': 'paper'})
    assert ref.failure and out.failure
    assert ref.steps == out.steps and ref.steps > 400
    prefix = ref.failure.split('(k =')[0]
    assert 'non-finite link set-points' in prefix and out.failure.startswith(prefix)
    worst = max(float(np.abs(getattr(out, s) - getattr(ref, s)).max()) for s in STATE_SIGNALS)
    assert worst <= TOL
