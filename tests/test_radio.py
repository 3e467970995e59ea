"""The radio link: controller's PayloadRadio values -> CDR -> the agent's RadioSample, with
the checks of the agent's decoder (no ROS)."""
from types import SimpleNamespace

from drone_agent import agent_io
import numpy as np
from payload_common import conversions as cv
from payload_common import so3
from payload_common import wire
from payload_controller.radio import radio_values, RadioPackers
import pytest


def _state(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return {'sec': 12, 'nanosec': 345_000_000, 'frame_id': 'world_ned', 'step': 2469,
            'position': tuple(rng.normal(size=3)), 'orientation': tuple(q),
            'velocity_world': tuple(rng.normal(size=3)),
            'acceleration_world': tuple(rng.normal(size=3)),
            'angular_velocity_body': tuple(rng.normal(size=3)),
            'angular_acceleration_body': tuple(rng.normal(size=3))}


def _link(rng, force=15.5):
    return SimpleNamespace(q_des_world=rng.normal(size=3), dq_des_world=rng.normal(size=3),
                           force_des=force)


def test_round_trip_keeps_the_sample_and_its_stamp():
    rng = np.random.default_rng(0)
    state, link = _state(rng), _link(rng)
    data = wire.PAYLOAD_RADIO.encode(radio_values(state, link, 3, 77))
    seq, s = agent_io.radio_sample(wire.PAYLOAD_RADIO.decode(data), 3)
    assert seq == 77 and s.stamp_ns == 12_345_000_000
    np.testing.assert_array_equal(s.R_world_payload, so3.quat_to_rot(
        np.array(state['orientation'])))
    np.testing.assert_array_equal(s.omega_payload_frd, state['angular_velocity_body'])
    np.testing.assert_array_equal(s.domega_payload_frd, state['angular_acceleration_body'])
    np.testing.assert_array_equal(s.q_des_world, link.q_des_world)
    np.testing.assert_array_equal(s.dq_des_world, link.dq_des_world)
    assert s.force_des == 15.5
    back = wire.PAYLOAD_RADIO.decode(data)
    assert back['step'] == 2469 and back['position'] == state['position']


@pytest.mark.parametrize('change, match', [
    ({'drone_index': 2}, 'for drone 2'),
    ({'force_des': -1.0}, 'force_des'),
    ({'force_des': float('nan')}, 'force_des'),
    ({'q_des_world': (0.0, 0.0, 0.0)}, 'zero'),
    ({'orientation': (0.0, 0.0, 0.0, 2.0)}, 'orientation'),
    ({'angular_velocity_body': (0.0, float('inf'), 0.0)}, 'angular_velocity'),
])
def test_bad_radio_messages_are_rejected(change, match):
    rng = np.random.default_rng(1)
    values = radio_values(_state(rng), _link(rng), 3, 1)
    values.update(change)
    msg = wire.PAYLOAD_RADIO.decode(wire.PAYLOAD_RADIO.encode(values))
    with pytest.raises(cv.BadMessage, match=match):
        agent_io.radio_sample(msg, 3)


def test_onboard_fields():
    rel = {'drone_index': 4, 'relative_position_world': (1.0, 2.0, 3.0),
           'relative_acceleration_world': (0.1, 0.2, 0.3)}
    f = agent_io.relative_fields(rel, 4)
    np.testing.assert_array_equal(f['rel_pos_world'], [1.0, 2.0, 3.0])
    with pytest.raises(cv.BadMessage, match='for drone 4'):
        agent_io.relative_fields(rel, 1)
    imu = agent_io.imu_fields({'orientation': (0.0, 0.0, 0.0, 1.0),
                               'angular_velocity': (0.5, 0.0, 0.0)})
    np.testing.assert_array_equal(imu['R_world_drone'], np.eye(3))


def test_radio_packers_send_the_bytes_of_radio_values():
    """The node's encoder (RadioPackers) against wire.PAYLOAD_RADIO.encode of radio_values:
    links as arrays (the compiled law), tuples and numpy scalars; several samples."""
    rng = np.random.default_rng(4)
    packers = RadioPackers()
    for seq in (0, 1, 2 ** 40 + 3):
        state = _state(rng)
        state['step'], state['nanosec'] = seq + 5, int(rng.integers(0, 10 ** 9))
        links = [_link(rng, force=f) for f in (15.5, np.float64(3.25), 7, 0.0)]
        links[1].q_des_world = tuple(links[1].q_des_world.tolist())
        links[2].dq_des_world = np.asarray(rng.normal(size=(4, 3)))[2]   # a row view
        expected = [wire.PAYLOAD_RADIO.encode(radio_values(state, link, i, seq))
                    for i, link in enumerate(links, start=1)]
        assert packers.encode(state, links, seq) == expected
    assert wire.PAYLOAD_RADIO.decode(expected[3])['drone_index'] == 4
