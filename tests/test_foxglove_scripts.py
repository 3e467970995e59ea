"""The Foxglove layout's error plots (issue 13, item 3): its user scripts, checked on a bag.

Foxglove's Plot panel cannot subtract one topic from another, so the layout carries two user
scripts (``payload_bringup/viewers/scripts``, embedded by ``tools/gen_foxglove_layout.py``)
that derive, from recorded ground truth, the payload position error (``/sim/payload/odom``
minus ``/payload/reference``, world_ned) and the formation error of the analysis
(``| |x_B (p_1 - p_2)| - r_x |``, ``| |y_B (p_3 - p_4)| - r_y |``, and the smallest drone
distance). They are compiled and run here (tests/foxglove_scripts.py) on the messages of an
in-process bag, in log-time order as Foxglove feeds them, and compared with the flight log
to 1e-9: the position error with ``pos - ref_pos``, the formation error with its definition
written out here in numpy (rotation matrices, not the script's quaternion formula) and the
drone distance with ``payload_bringup.metrics.drone_distance_min``.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

import foxglove_scripts as fs
from payload_common import params, so3

INPUT_TOPICS = ['/sim/payload/odom', '/payload/reference'] + [
    f'/sim/drone_{i}/odom' for i in range(1, 5)]


@pytest.fixture(scope='module')
def flight(tmp_path_factory):
    from payload_bringup import bagwrite, inprocess
    flat = params.resolve({'duration_s': 1.0})
    log = inprocess.run(flat)
    assert not log.failure
    bag = tmp_path_factory.mktemp('fox') / 'bag'
    bagwrite.write_flight(bag, log, flat)
    return log, flat, fs.bag_events(bag, INPUT_TOPICS)


def _by_step(log, messages) -> dict:
    row = {int(t): k for k, t in enumerate(log.t_ns)}
    out = {}
    for m in messages:
        s = m['header']['stamp']
        out[row[s['sec'] * 1_000_000_000 + s['nanosec']]] = m
    return out


def _formation_truth(log, r_x, r_y):
    rot = np.array([so3.quat_to_rot(q) for q in log.quat])
    p = np.asarray(log.drone_pos)
    d12 = np.einsum('nji,nj->ni', rot, p[:, 0] - p[:, 1])
    d34 = np.einsum('nji,nj->ni', rot, p[:, 2] - p[:, 3])
    return np.abs(np.abs(d12[:, 0]) - r_x), np.abs(np.abs(d34[:, 1]) - r_y)


def test_layout_embeds_the_scripts_and_the_formation_defaults():
    done = subprocess.run([sys.executable, str(fs.ROOT / 'tools' / 'gen_foxglove_layout.py'),
                           '--check'], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    layout = json.loads(fs.LAYOUT.read_text())
    defaults = params.resolve({})
    assert layout['globalVariables']['formation_r_x_m'] == defaults['formation.r_x']
    assert layout['globalVariables']['formation_r_y_m'] == defaults['formation.r_y']
    assert set(fs.layout_scripts(layout)) == {'payload_position_error', 'formation_error'}


def test_position_error_script_equals_the_log(flight):
    log, _flat, events = flight
    out = fs.run(fs.layout_scripts()['payload_position_error'], events)
    assert out['output'] == '/studio_script/payload_position_error_world_ned'
    got = _by_step(log, out['messages'])
    assert sorted(got) == list(range(log.steps))    # one per step, every step paired
    err = np.asarray(log.pos[:log.steps]) - np.asarray(log.ref_pos[:log.steps])
    for k, m in got.items():
        np.testing.assert_allclose([m['x_m'], m['y_m'], m['z_m']], err[k], atol=1e-9, rtol=0)
        assert m['norm_m'] == pytest.approx(np.linalg.norm(err[k]), abs=1e-9)
        assert m['header']['frame_id'] == 'world_ned'


@pytest.mark.parametrize('r_x, r_y', [('default', 'default'), (2.5, 3.4)])
def test_formation_error_script_equals_the_definition(flight, r_x, r_y):
    from payload_bringup import metrics
    log, flat, events = flight
    if r_x == 'default':
        globals_ = json.loads(fs.LAYOUT.read_text())['globalVariables']
        r_x, r_y = flat['formation.r_x'], flat['formation.r_y']
    else:
        globals_ = {'formation_r_x_m': r_x, 'formation_r_y_m': r_y}
    out = fs.run(fs.layout_scripts()['formation_error'], events, globals_)
    assert out['output'] == '/studio_script/formation_error'
    got = _by_step(log, out['messages'])
    assert sorted(got) == list(range(log.steps))
    e12, e34 = _formation_truth(log, r_x, r_y)
    dmin = metrics.drone_distance_min(np.asarray(log.drone_pos[:log.steps]))
    for k, m in got.items():
        assert m['err_12_m'] == pytest.approx(e12[k], abs=1e-9)
        assert m['err_34_m'] == pytest.approx(e34[k], abs=1e-9)
        assert m['min_drone_distance_m'] == pytest.approx(dmin[k], abs=1e-9)


def test_scripts_pair_by_stamp_in_any_order(flight):
    """Graph bags are in receive order: a step's inputs may come in any order, interleaved
    with the next step's; the outputs are the same."""
    log, _flat, events = flight
    rng = np.random.default_rng(0)
    shuffled = list(events[:600])
    for i in range(0, len(shuffled) - 8, 8):
        block = shuffled[i:i + 8]
        shuffled[i:i + 8] = [block[j] for j in rng.permutation(len(block))]
    for name, glob in (('payload_position_error', {}),
                       ('formation_error', {'formation_r_x_m': 3.0, 'formation_r_y_m': 3.0})):
        src = fs.layout_scripts()[name]
        want = {json.dumps(m['header']): m for m in fs.run(src, events[:600], glob)['messages']}
        got = {json.dumps(m['header']): m for m in fs.run(src, shuffled, glob)['messages']}
        assert got.keys() <= want.keys() and len(got) >= len(want) - 2
        for key, m in got.items():
            assert m == want[key]


def test_formation_script_refuses_a_missing_distance(flight):
    import dukpy
    _log, _flat, events = flight
    with pytest.raises(dukpy.JSRuntimeError, match='formation_r_y_m'):
        fs.run(fs.layout_scripts()['formation_error'], events[:10], {'formation_r_x_m': 3.0})


def test_the_checks_can_fail(flight):
    """A drone 1e-6 m off in the bag's events is found in the formation output."""
    log, flat, events = flight
    bad = json.loads(json.dumps(events))
    ev = next(e for e in bad if e['topic'] == '/sim/drone_1/odom')
    ev['message']['pose']['pose']['position']['x'] += 1e-6
    globals_ = {'formation_r_x_m': flat['formation.r_x'],
                'formation_r_y_m': flat['formation.r_y']}
    out = fs.run(fs.layout_scripts()['formation_error'], bad, globals_)
    got = _by_step(log, out['messages'])
    e12, e34 = _formation_truth(log, flat['formation.r_x'], flat['formation.r_y'])
    with pytest.raises(AssertionError):
        for k, m in got.items():
            assert m['err_12_m'] == pytest.approx(e12[k], abs=1e-9)
