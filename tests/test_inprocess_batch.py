"""The in-process flight's fast path for the agents (payload_bringup.inprocess.agent_batch).

With ``control.backend: compiled`` the four agents run in one kernel call per step
(drone_agent.agent_compiled.AgentBatch) instead of four input constructions and four law
calls. The same kernel runs per agent on the same inputs, so the flight must be the same
bit for bit: every array of the flight log equal, not close. A bad input must end the
flight with the agents' own error, at the same step, on both paths.
"""
import pathlib

import numpy as np
import pytest
from payload_bringup import inprocess
from payload_common import params as schema
from payload_sim import simulator

ROOT_YAML = (pathlib.Path(__file__).resolve().parents[1] / 'ros_ws' / 'src' / 'payload_bringup'
             / 'config' / 'payload_transport.yaml')
MIXED = {'controller': 'tracking', 'drones.mass': [1.162, 0.772, 1.247, 0.847],
         'drones.inertia_scale': [0.784, 0.824, 0.768, 1.225]}


def _flat(**overrides):
    return schema.load_files([ROOT_YAML], overrides)


def _fly(flat, monkeypatch, batch: bool):
    """The flight on the fast path (``batch``) or on each agent's own path; returns the log
    and how many steps went through the batch."""
    calls = []
    real = inprocess.batch_step

    def counted(*args):
        calls.append(1)
        return real(*args)

    with monkeypatch.context() as m:
        m.setattr(inprocess, 'batch_step', counted)
        if not batch:
            m.setattr(inprocess, 'agent_batch', lambda cores: None)
        log = inprocess.run(flat)
    return log, len(calls)


def _arrays(log) -> dict:
    return {name: v for name, v in vars(log).items() if isinstance(v, np.ndarray)}


def _assert_same_log(a, b, rows=None):
    arrays_a, arrays_b = _arrays(a), _arrays(b)
    assert arrays_a.keys() == arrays_b.keys() and len(arrays_a) > 20
    for name, va in arrays_a.items():
        vb = arrays_b[name]
        if rows is not None:
            va, vb = va[:rows], vb[:rows]
        assert np.array_equal(va, vb, equal_nan=True), name


def test_fast_path_flies_each_agents_own_path_bit_for_bit(monkeypatch):
    flat = _flat(duration_s=5.0, **MIXED)
    fast, n_fast = _fly(flat, monkeypatch, batch=True)
    own, n_own = _fly(flat, monkeypatch, batch=False)
    assert not fast.failure and not own.failure
    assert fast.steps == own.steps == 1001
    assert n_fast == 1001 and n_own == 0           # each path is the one that ran
    _assert_same_log(fast, own)
    assert float(np.abs(fast.pos - fast.pos[0]).max()) > 1e-3      # the flight moved
    assert float(np.abs(fast.thrust[:, 0] - fast.thrust[:, 1]).max()) > 0.1   # drones differ


@pytest.mark.parametrize('field,drone', [('pos_rel_world', 2), ('acc_rel_world', 0)])
def test_bad_measurement_ends_both_paths_with_the_agents_error(monkeypatch, field, drone):
    """A NaN in one drone's relative measurement at step 300 (only the agents read it)."""
    flat = _flat(duration_s=3.0, controller='tracking')
    real = simulator.measure

    def measure(cfg, run):
        meas = real(cfg, run)
        if run.k == 300:
            getattr(meas.relative, field)[drone, 1] = np.nan
        return meas

    logs = []
    for batch in (True, False):
        with monkeypatch.context() as m:
            m.setattr(simulator, 'measure', measure)
            logs.append(_fly(flat, m, batch)[0])
    fast, own = logs
    name = {'pos_rel_world': 'rel_pos_world', 'acc_rel_world': 'rel_acc_world'}[field]
    assert fast.failure == own.failure
    assert fast.failure.startswith('step 300 ') and f'{name} must be finite' in fast.failure
    assert fast.steps == own.steps == 300
    _assert_same_log(fast, own, rows=300)


def test_only_compiled_agents_take_the_fast_path():
    compiled = inprocess.build(_flat(duration_s=1.0, **MIXED))
    batch = inprocess.agent_batch(compiled)
    assert batch is not None and batch.n == 4
    np.testing.assert_array_equal(batch.state[2], compiled.agent_states[2].buf)
    for flat in (_flat(duration_s=1.0, **{'control.backend': 'reference'}),
                 _flat(duration_s=1.0, controller='baseline')):
        assert inprocess.agent_batch(inprocess.build(flat)) is None
