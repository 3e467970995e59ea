"""The compiled control laws fly the reference's flights (control.backend).

In-process flights (payload_bringup.inprocess) with ``control.backend: reference`` and
``compiled`` from the same parameters and seed (the simulator's backend the same in both):
every ground-truth state signal of the flight log and the agents' commands agree at every
step. The two laws agree per step to ~1e-15 relative (drone_agent/test/
test_agent_compiled.py); in closed loop that round-off is what grows, so the bound is the
measured: 60 s paper scenario 3.4e-13 on the states (drone body rates), 1.3e-12 N m on
the torques; 5 s tracking mixed 1.1e-12 N m (docs/results.md).
The 60 s paper scenario (the defaults, the rotor model) is ``slow``; 5 s of ``tracking``
with four different drones runs in the unit suite.
"""
import pathlib

import numpy as np
import pytest
from payload_bringup import inprocess
from payload_common import params as schema

TOL = 1e-11
ROOT_YAML = (pathlib.Path(__file__).resolve().parents[1] / 'ros_ws' / 'src' / 'payload_bringup'
             / 'config' / 'payload_transport.yaml')
SIGNALS = ('pos', 'vel', 'quat', 'omega_body', 'drone_pos', 'drone_vel', 'drone_quat',
           'drone_omega_body', 'q', 'dq', 'thrust', 'torque_body')


def _flights(overrides: dict) -> tuple:
    logs = []
    for backend in ('reference', 'compiled'):
        flat = schema.load_files([ROOT_YAML], dict(overrides, **{'control.backend': backend}))
        logs.append(inprocess.run(flat))
    return logs


def _assert_flights_equal(ref, out, steps: int) -> dict:
    assert not ref.failure and not out.failure, (ref.failure, out.failure)
    assert ref.steps == out.steps == steps
    worst = {name: float(np.abs(getattr(out, name) - getattr(ref, name)).max())
             for name in SIGNALS}
    assert max(worst.values()) <= TOL, worst
    assert float(np.abs(ref.pos - ref.pos[0]).max()) > 1e-3     # the flight moved
    return worst


@pytest.mark.slow
def test_flight_60s_paper_scenario_compiled_laws_equal_reference():
    ref, out = _flights({'duration_s': 60.0})
    _assert_flights_equal(ref, out, 12001)


def test_flight_tracking_different_drones_compiled_laws_equal_reference():
    ref, out = _flights({'duration_s': 5.0, 'controller': 'tracking',
                         'drones.mass': [1.162, 0.772, 1.247, 0.847],
                         'drones.inertia_scale': [0.784, 0.824, 0.768, 1.225]})
    _assert_flights_equal(ref, out, 1001)
