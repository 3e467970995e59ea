"""The agent's message handling (drone_agent.agent_endpoint): the lockstep fast path gives
the general path's command bytes and rejections for the same messages."""
import math

from drone_agent import agent_endpoint as ae
from drone_agent import agent_io
from drone_agent import agent_runner as ar
from drone_agent import config as agent_config
from drone_agent import radio_fallback as rf
import numpy as np
from payload_common import params as schema
from payload_common import wire
import pytest

DT, DT_NS, L = 0.005, 5_000_000, 2.0
RHO = np.array([1.0, 0.0, 0.0])
Q = np.array([-0.25, 0.0, math.sqrt(1 - 0.25 ** 2)])


def _endpoint(fast: bool, controller: str = 'tracking', index: int = 1) -> ae.AgentEndpoint:
    flat = {**schema.defaults(), 'controller': controller}
    cfg, dt = agent_config.build(flat, index)
    runner = ar.AgentRunner(cfg, dt, rf.build(flat), ar.LOCKSTEP)
    assert (runner.flat is not None) == (cfg.backend == 'compiled')
    if not fast:
        runner.flat = None        # the general path of the same law
    return ae.AgentEndpoint(runner, index, DT_NS)


def _messages(k: int, rng, index: int = 1) -> dict:
    """One step's three messages (plausible values: a drone hanging on its link)."""
    stamp = wire.stamp_fields(k * DT_NS)
    rel = {**stamp, 'frame_id': 'world_ned', 'step': k, 'drone_index': index,
           'relative_position_world': tuple(RHO - L * Q + 0.01 * rng.normal(size=3)),
           'relative_acceleration_world': tuple(0.05 * rng.normal(size=3))}
    q = np.array([0.01, -0.02, 0.0, 1.0]) + 0.01 * rng.normal(size=4)
    imu = {**stamp, 'frame_id': 'drone_1/base_link_frd',
           'orientation': tuple(q / np.linalg.norm(q)),
           'angular_velocity': tuple(0.02 * rng.normal(size=3))}
    qo = np.array([0.0, 0.0, 0.01, 1.0]) + 0.005 * rng.normal(size=4)
    radio = {**stamp, 'frame_id': 'world_ned', 'seq': k, 'step': k, 'drone_index': index,
             'position': (0.1 * k * DT, 0.0, -1.0), 'orientation': tuple(qo / np.linalg.norm(qo)),
             'velocity_world': (0.1, 0.0, 0.0),
             'acceleration_world': tuple(0.1 * rng.normal(size=3)),
             'angular_velocity_body': tuple(0.01 * rng.normal(size=3)),
             'angular_acceleration_body': tuple(0.01 * rng.normal(size=3)),
             'q_des_world': tuple(Q + 0.01 * rng.normal(size=3)),
             'dq_des_world': tuple(0.01 * rng.normal(size=3)), 'force_des': 14.0 + 0.01 * k}
    data = {'relative': wire.RELATIVE_MEASUREMENT.encode(rel), 'imu': wire.IMU.encode(imu),
            'radio': wire.PAYLOAD_RADIO.encode(radio)}
    return data, {'relative': rel, 'imu': imu, 'radio': radio}


def _both(pair, slot, data):
    """Feed one message to both endpoints: the same result, or the same rejection."""
    got = []
    for ep in pair:
        try:
            got.append(ep.on_message(slot, data)[0])
        except ae.Rejected as exc:
            got.append(('rejected', str(exc)))
    assert got[0] == got[1], (slot, got)
    return got[0]


def _feed(ep, steps) -> list:
    """Each step's messages in one of three orders, and every 7th step the simulator's
    re-request (its IMU again): what ``ep`` returns for each."""
    orders = [('relative', 'imu', 'radio'), ('radio', 'imu', 'relative'),
              ('imu', 'radio', 'relative')]
    out = []
    for k, data in enumerate(steps):
        out.append([ep.on_message(slot, data[slot])[0] for slot in orders[k % 3]])
        if k % 7 == 0:
            out[-1].append(ep.on_message('imu', data['imu'])[0])
    return out


@pytest.mark.parametrize('controller', ['tracking', 'paper'])
def test_the_fast_path_gives_the_general_paths_command_bytes(controller, monkeypatch):
    rng = np.random.default_rng(3)
    steps = [_messages(k, rng)[0] for k in range(300)]
    general = []   # the general path's decoding: never taken by good messages on the fast one
    for codec in (wire.RELATIVE_MEASUREMENT, wire.IMU, wire.PAYLOAD_RADIO):
        monkeypatch.setattr(codec, 'decode', lambda data, c=codec: general.append(c))
    fast = _endpoint(True, controller)
    got = _feed(fast, steps)
    monkeypatch.undo()
    assert fast.fast and general == []
    slow = _endpoint(False, controller)
    assert not slow.fast
    assert got == _feed(slow, steps)
    for k, outs in enumerate(got):
        assert outs[0] is None and outs[1] is None and outs[2] is not None
        assert outs[3:] == outs[2:3] * (k % 7 == 0)
        cmd = wire.DRONE_COMMAND.decode(outs[2])
        assert cmd['step'] == k and cmd['drone_index'] == 1 and math.isfinite(cmd['thrust'])
    assert fast.runner.counts == slow.runner.counts
    assert fast.runner.counts[rf.FRESH] == 300
    assert fast.runner.radio_received == 300 and fast.runner.radio_lost == 0
    np.testing.assert_array_equal(fast.runner.state.buf, slow.runner.state.buf)


BAD = [  # (slot, field, value, reason)
    ('relative', 'relative_acceleration_world', (math.nan, 0.0, 0.0), 'must be finite'),
    ('relative', 'relative_position_world', (0.0, math.inf, 0.0), 'must be finite'),
    ('relative', 'drone_index', 2, 'for drone 2'),
    ('imu', 'orientation', (0.0, 0.0, 0.0, 2.0), 'unit quaternion'),
    ('imu', 'angular_velocity', (0.0, 0.0, math.nan), 'must be finite'),
    ('radio', 'q_des_world', (0.0, 0.0, 0.0), 'q_des_world is zero'),
    ('radio', 'force_des', -3.0, 'force_des must be >= 0'),
    ('radio', 'force_des', math.inf, 'force_des'),
    ('radio', 'angular_velocity_body', (math.nan, 0.0, 0.0), 'must be finite'),
    ('radio', 'orientation', (0.0, 0.0, 0.0, 0.5), 'unit quaternion'),
    ('radio', 'drone_index', 3, 'for drone 3'),
]


@pytest.mark.parametrize('slot,field,value,reason', BAD,
                         ids=[f'{b[0]}-{b[1]}-{b[2]}' for b in BAD])
def test_a_bad_message_is_rejected_alike_and_never_stored(slot, field, value, reason):
    pair = (_endpoint(True), _endpoint(False))
    rng = np.random.default_rng(5)
    for k in range(3):
        data, values = _messages(k, rng)
        if k == 1:
            codec = {'relative': wire.RELATIVE_MEASUREMENT, 'imu': wire.IMU,
                     'radio': wire.PAYLOAD_RADIO}[slot]
            got = _both(pair, slot, codec.encode({**values[slot], field: value}))
            assert got[0] == 'rejected' and reason in got[1], got
        for s in ae.SLOTS:
            out = _both(pair, s, data[s])
        assert out is not None   # the good message of the step completes it


def test_bytes_that_are_not_the_message_are_rejected_alike():
    pair = (_endpoint(True), _endpoint(False))
    data, _ = _messages(0, np.random.default_rng(1))
    for slot in ae.SLOTS:
        for bad in (data[slot][:20], b'\x01\x00' + data[slot][2:], b''):
            got = _both(pair, slot, bad)
            assert got[0] == 'rejected' and ('CDR' in got[1] or 'bytes' in got[1]), got


def test_values_whose_sum_overflows_take_the_general_path_and_match_it():
    """Finite floats whose one-sum check overflows: the fast path's check says no, the
    general path accepts them (every element is finite), and both compute alike."""
    pair = (_endpoint(True), _endpoint(False))
    data, values = _messages(0, np.random.default_rng(2))
    rel = {**values['relative'], 'relative_acceleration_world': (1e308, 1e308, 0.0)}
    assert _both(pair, 'relative', wire.RELATIVE_MEASUREMENT.encode(rel)) is None
    _both(pair, 'imu', data['imu'])
    _both(pair, 'radio', data['radio'])


def test_a_kernel_refusal_falls_back_to_the_references_error():
    """FlatStep refuses what AgentInputs refuses; the runner then builds the reference
    inputs, which raise the reference's error (nothing advanced)."""
    ep = _endpoint(True)
    runner = ep.runner
    data, values = _messages(0, np.random.default_rng(4))
    before = runner.state.buf.copy()
    _seq, stamp, radio = agent_io.radio_flat(wire.PAYLOAD_RADIO.decode(data['radio']), 1)
    zero_q = radio[:16] + (0.0, 0.0, 0.0) + radio[19:]
    assert runner.flat(runner.state, agent_io.relative_flat(
        wire.RELATIVE_MEASUREMENT.decode(data['relative']), 1),
        agent_io.imu_flat(wire.IMU.decode(data['imu'])), zero_q) is None
    runner.on_flat('relative', stamp, agent_io.relative_flat(
        wire.RELATIVE_MEASUREMENT.decode(data['relative']), 1))
    runner.on_flat('imu', stamp, agent_io.imu_flat(wire.IMU.decode(data['imu'])))
    with pytest.raises(ValueError, match='q_des_world must be non-zero'):
        runner.on_flat('radio', stamp, zero_q, 0)
    np.testing.assert_array_equal(runner.state.buf, before)


def test_the_fast_path_is_lockstep_and_compiled_only():
    flat = {**schema.defaults(), 'controller': 'tracking'}
    cfg, dt = agent_config.build(flat, 2)
    assert ar.AgentRunner(cfg, dt, rf.build(flat), ar.REALTIME).flat is None
    ref, _ = agent_config.build({**flat, 'control.backend': 'reference'}, 2)
    assert ar.AgentRunner(ref, dt, rf.build(flat), ar.LOCKSTEP).flat is None
    base, _ = agent_config.build({**flat, 'controller': 'baseline'}, 2)
    assert ar.AgentRunner(base, dt, rf.build(flat), ar.LOCKSTEP).flat is None


def test_messages_of_another_layout_take_the_general_path_and_match_it():
    """Other frame ids than the simulator's and the controller's (another string length):
    no struct layout of the fast path fits, the general path decodes them, same bytes."""
    pair = (_endpoint(True), _endpoint(False))
    rng = np.random.default_rng(6)
    codecs = {'relative': wire.RELATIVE_MEASUREMENT, 'imu': wire.IMU,
              'radio': wire.PAYLOAD_RADIO}
    for k in range(5):
        _data, values = _messages(k, rng)
        for slot in ae.SLOTS:
            out = _both(pair, slot, codecs[slot].encode(
                {**values[slot], 'frame_id': 'another_frame_of_another_length'}))
        assert out is not None
