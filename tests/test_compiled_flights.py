"""The compiled simulator core flies the reference's flights (sim.backend, payload_sim).

In-process flights (payload_bringup.inprocess) with ``sim.backend: reference`` and
``compiled`` from the same parameters and seed: every ground-truth state signal of the
flight log agrees to 1e-12 (absolute) at every step. The 60 s paper scenario with the
rotor model (the defaults) is ``slow``; 3 s with ideal actuators, and 3 s with four
different drones, run in the unit suite. The kernels one by one:
ros_ws/src/payload_sim/test/test_compiled.py.
"""
import pathlib

import numpy as np
import pytest
from payload_bringup import inprocess
from payload_common import params as schema

TOL = 1e-12
ROOT_YAML = (pathlib.Path(__file__).resolve().parents[1] / 'ros_ws' / 'src' / 'payload_bringup'
             / 'config' / 'payload_transport.yaml')
# Ground-truth state signals of a flight log (payload_bringup.flightlog)
STATE_SIGNALS = ('pos', 'vel', 'quat', 'omega_body', 'drone_pos', 'drone_vel', 'drone_quat',
                 'drone_omega_body', 'q', 'dq')


def _flights(overrides: dict) -> tuple:
    logs = []
    for backend in ('reference', 'compiled'):
        flat = schema.load_files([ROOT_YAML], dict(overrides, **{'sim.backend': backend}))
        logs.append(inprocess.run(flat))
    return logs


def _assert_flights_equal(ref, out, steps: int):
    assert not ref.failure and not out.failure, (ref.failure, out.failure)
    assert ref.steps == out.steps == steps
    worst = {}
    for name in STATE_SIGNALS:
        a, b = getattr(out, name), getattr(ref, name)
        worst[name] = float(np.abs(a - b).max())
    assert max(worst.values()) <= TOL, worst
    # the flight moved: the comparison is not of two resting states
    assert float(np.abs(ref.pos - ref.pos[0]).max()) > 1e-3


@pytest.mark.slow
def test_flight_60s_paper_scenario_compiled_equals_reference():
    """60 s, seed 0, the paper scenario with the rotor model (the defaults)."""
    ref, out = _flights({'duration_s': 60.0})
    _assert_flights_equal(ref, out, 12001)


def test_flight_ideal_actuators_compiled_equals_reference():
    ref, out = _flights({'duration_s': 3.0, 'actuators.enabled': False})
    _assert_flights_equal(ref, out, 601)


def test_flight_different_drones_compiled_equals_reference():
    """Mix 0 of the mixed-drone sweep (tools/robustness.py, ``--sweep mixed``). The
    drones' body rates are the most sensitive state: in the start-up transient the agents'
    attitude loops amplify the round-off of the two summation orders (BLAS vs the kernels'
    written order; each eq. (1) evaluation agrees to ~1e-15 relative); over mixes 0-3 the
    largest difference was 2.2e-13, 5.7e-13, 6.8e-14 and 7.1e-12 rad/s (docs/results.md)."""
    ref, out = _flights({'duration_s': 3.0, 'drones.mass': [1.162, 0.772, 1.247, 0.847],
                         'drones.inertia_scale': [0.784, 0.824, 0.768, 1.225],
                         'payload.mass': 6.89, 'payload.inertia_diag': [1.14374] * 3})
    _assert_flights_equal(ref, out, 601)
