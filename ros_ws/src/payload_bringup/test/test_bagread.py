"""Tests of payload_bringup.bagread: the codec path, its rosbags check and the slow path."""
import numpy as np
from payload_bringup import bagcontract, bagio, bagread, bagwrite
from payload_common import wire
import pytest
import synthetic_flight


@pytest.fixture(scope='module')
def store():
    return bagio.typestore()


@pytest.fixture(scope='module')
def log():
    return synthetic_flight.synthetic_log(60)


def _datas(topic, log):
    rows = topic.codec.encode_array(log.steps, bagwrite.step_values(log, topic), topic.strings)
    return [r.tobytes() for r in rows]


@pytest.mark.parametrize('topic', bagcontract.step_topics(), ids=lambda t: t.name)
def test_codec_path_equals_rosbags_path(store, log, topic):
    datas = _datas(topic, log)
    fast = bagread.decode_topic(store, topic.codec, datas)
    slow = bagread.decode_with_rosbags(store, topic.codec, datas)
    assert fast.keys() == slow.keys()
    for name in fast:
        np.testing.assert_array_equal(fast[name], slow[name])
        assert fast[name].dtype == slow[name].dtype, name


def test_a_codec_that_misreads_the_type_is_refused(store, log):
    topic = next(t for t in bagcontract.step_topics() if t.name == bagcontract.REFERENCE)
    # same size, another layout: the last float64 read as an integer
    wrong = wire.Codec(topic.msgtype, [('stamp',), ('str', 'frame_id'),
                                       ('f64', 'position', 3), ('f64', 'orientation', 3),
                                       ('u64', 'w_bits')])
    with pytest.raises(ValueError, match='disagrees with rosbags'):
        bagread.decode_topic(store, wrong, _datas(topic, log))


def test_big_endian_cdr_goes_through_rosbags(store):
    msg = store.deserialize_cdr(wire.POSE_STAMPED.encode(
        {'sec': 3, 'nanosec': 4, 'frame_id': 'world_ned', 'position': [1.0, 2.0, 3.0],
         'orientation': [0.0, 0.0, 0.0, 1.0]}), 'geometry_msgs/msg/PoseStamped')
    big = bytes(store.serialize_cdr(msg, 'geometry_msgs/msg/PoseStamped',
                                    little_endian=False))
    assert big[:2] == b'\x00\x00'
    dec = bagread.decode_topic(store, wire.POSE_STAMPED, [big])
    assert dec['t_ns'].tolist() == [3_000_000_004]
    np.testing.assert_array_equal(dec['position'], [[1.0, 2.0, 3.0]])
