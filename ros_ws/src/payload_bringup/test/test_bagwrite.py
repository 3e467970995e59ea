"""Tests of payload_bringup.bagwrite: the bag contract, array encoding, fast == public path."""
import importlib
import pathlib

import numpy as np
from payload_bringup import analyze, bagcontract, bagio, bagwrite, graph, mcap_append
from payload_common import frames, params, so3, wire
import pytest
from rosbags.rosbag2 import Reader
import synthetic_flight

ROOT = pathlib.Path(__file__).resolve().parents[4]


@pytest.fixture(scope='module')
def store():
    return bagio.typestore()


@pytest.fixture(scope='module')
def flat():
    return params.defaults()


@pytest.fixture(scope='module')
def log():
    return synthetic_flight.synthetic_log(400)


def test_every_step_topic_encodes_what_rosbags_serializes(store, log):
    """Each contract topic's rows, read by rosbags, re-serialize to the same bytes."""
    for topic in bagcontract.step_topics():
        vals = bagwrite.step_values(log, topic)
        rows = topic.codec.encode_array(log.steps, vals, topic.strings)
        for k in (0, 17, log.steps - 1):
            data = rows[k].tobytes()
            msg = store.deserialize_cdr(data, topic.msgtype)
            assert store.serialize_cdr(msg, topic.msgtype) == data, topic.name


def test_fast_path_is_byte_identical_to_writer_write(tmp_path, log, flat):
    """Chunk boundaries, indexes, summary and metadata equal rosbags' own per-message path."""
    (tmp_path / 'a').mkdir()
    (tmp_path / 'b').mkdir()
    bagwrite.write_flight(tmp_path / 'a' / 'bag', log, flat, fast=True)
    bagwrite.write_flight(tmp_path / 'b' / 'bag', log, flat, fast=False)
    fast = (tmp_path / 'a' / 'bag' / 'bag.mcap').read_bytes()
    slow = (tmp_path / 'b' / 'bag' / 'bag.mcap').read_bytes()
    assert len(fast) > 2 * mcap_append.CHUNK_LIMIT      # several chunks are closed
    assert fast == slow
    assert ((tmp_path / 'a' / 'bag' / 'metadata.yaml').read_text()
            == (tmp_path / 'b' / 'bag' / 'metadata.yaml').read_text())


def test_fast_path_is_used_with_the_verified_rosbags_only(tmp_path, monkeypatch):
    """The private path runs with the rosbags of the lock, and falls back otherwise."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    lock = (ROOT / 'requirements.lock').read_text().splitlines()
    assert f'rosbags=={mcap_append.VERIFIED_ROSBAGS}' in lock
    with Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        assert mcap_append.ChunkAppender.for_writer(writer) is not None
        monkeypatch.setattr(mcap_append.metadata, 'version', lambda name: '0.11.10')
        assert mcap_append.ChunkAppender.for_writer(writer) is None


def test_bag_follows_the_contract(tmp_path, log, flat, store):
    bag = tmp_path / 'bag'
    counts = bagwrite.write_flight(bag, log, flat)
    contract = dict(entry.split(':') for entry in graph.contract_topics())
    contract['/sim/params'] = 'std_msgs/msg/String'
    with Reader(bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for topic, msgtype in types.items():
            assert contract[topic] == msgtype, topic
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        assert counts['/sim/payload/odom'] == 400 and counts['/sim/params'] == 1
        seen = {}
        for conn, ts, data in reader.messages():
            if conn.topic in seen and conn.topic not in ('/sim/drone_2/odom',):
                continue
            msg = store.deserialize_cdr(data, conn.msgtype)
            seen.setdefault(conn.topic, []).append((ts, msg))
    params_msg = seen['/sim/params'][0][1]
    assert analyze.parse_params(params_msg.data) == flat
    tf = seen['/tf_static'][0][1].transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == (frames.WORLD_ENU, frames.WORLD_NED)
    odom = seen['/sim/payload/odom'][0][1]
    assert (odom.header.frame_id, odom.child_frame_id) == ('world_ned', 'payload_frd')
    assert not np.any(odom.pose.covariance) and not np.any(odom.twist.covariance)
    # drone 2 at step k: child-frame velocity, bag time = header stamp = k / rate_hz
    for k in (0, 123, 399):
        ts, msg = seen['/sim/drone_2/odom'][k]
        assert msg.child_frame_id == 'drone_2/base_link_frd'
        assert ts == msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec == k * 5_000_000
        q = [msg.pose.pose.orientation.x, msg.pose.pose.orientation.y,
             msg.pose.pose.orientation.z, msg.pose.pose.orientation.w]
        np.testing.assert_array_equal(q, log.drone_quat[k, 1])
        lin = msg.twist.twist.linear
        v_world = so3.quat_to_rot(log.drone_quat[k, 1]) @ [lin.x, lin.y, lin.z]
        np.testing.assert_allclose(v_world, log.drone_vel[k, 1], rtol=0, atol=1e-13)
    cmd = seen['/drone_1/cmd'][0][1]
    assert (cmd.header.frame_id, cmd.drone_index, cmd.step) == ('drone_1/base_link_frd', 1, 0)
    assert cmd.thrust == log.thrust[0, 0] and cmd.q_hat_world.z == log.q_hat[0, 0, 2]
    sp = seen['/drone_4/radio'][0][1]
    assert (sp.header.frame_id, sp.drone_index, sp.seq, sp.step) == ('world_ned', 4, 0, 0)
    assert sp.force_des == log.force_des[0, 3]
    assert sp.acceleration_world.y == log.tx_acc[0, 1]
    assert sp.pose.orientation.w == log.tx_quat[0, 3]


def test_log_of_a_short_flight_writes_its_rows(tmp_path, flat):
    log = synthetic_flight.synthetic_log(50).head(17)
    counts = bagwrite.write_flight(tmp_path / 'bag', log, flat, clock=False)
    assert '/clock' not in counts
    assert counts['/drone_3/cmd'] == 17


@pytest.mark.ros
def test_rclpy_deserializes_the_array_encoded_bytes(log):
    """rclpy (rosidl's C deserializer) reads the writer's rows back to the same values."""
    from rclpy.serialization import deserialize_message
    for topic in bagcontract.step_topics():
        pkg, kind, name = topic.msgtype.split('/')
        cls = getattr(importlib.import_module(f'{pkg}.{kind}'), name)
        vals = bagwrite.step_values(log, topic)
        rows = topic.codec.encode_array(log.steps, vals, topic.strings)
        for k in (0, 250):
            msg = deserialize_message(rows[k].tobytes(), cls)
            stamp = msg.clock if topic.name == bagcontract.CLOCK else msg.header.stamp
            assert stamp.sec * 10 ** 9 + stamp.nanosec == log.t_ns[k]
            if topic.strings:
                assert msg.header.frame_id == topic.strings['frame_id']
            back = wire.ALL[topic.msgtype].decode(rows[k].tobytes())
            for field, value in vals.items():
                if field != 't_ns':
                    np.testing.assert_array_equal(np.ravel(back[field]),
                                                  np.ravel(np.asarray(value)[k]
                                                           if np.ndim(value) else value))


def test_appended_batches_are_byte_identical_to_writer_write(tmp_path, store):
    """The recorder's path (mcap_append.write_messages, one batch per poll, every message of a
    batch at one time) writes the bytes of Writer.write per message: the records, chunks
    closed where rosbags closes them, the message indexes, summary and metadata."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    rng = np.random.default_rng(3)
    names = ['/a', '/b', '/c']
    msgs = [(names[int(rng.integers(3))], bytes(rng.integers(0, 256, int(rng.integers(8, 3000)),
                                                             dtype=np.uint8)))
            for _ in range(3000)]
    batches, i, t = [], 0, 10 ** 9
    while i < len(msgs):
        n = int(rng.integers(0, 60))
        batches.append((t, msgs[i:i + n]))
        i, t = i + n, t + int(rng.integers(0, 3)) * 5_000_000
    paths = {}
    for fast in (True, False):
        (tmp_path / str(fast)).mkdir()
        path = tmp_path / str(fast) / 'bag'     # the name is in the bag's metadata
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        conns = {n: writer.add_connection(n, 'std_msgs/msg/String', typestore=store)
                 for n in names}
        appender = mcap_append.ChunkAppender.for_writer(writer) if fast else None
        assert (appender is not None) == fast
        for k, (t_ns, batch) in enumerate(batches):
            mcap_append.write_messages(writer, appender, [(conns[n], d) for n, d in batch],
                                       t_ns)
            if k % 40 == 39:
                writer.storage.close_chunk()      # the recorder's flush
        writer.close()
        paths[fast] = path
    fast, slow = ((paths[f] / 'bag.mcap').read_bytes() for f in (True, False))
    assert len(slow) > 2 * mcap_append.CHUNK_LIMIT
    assert fast == slow
    assert ((paths[True] / 'metadata.yaml').read_text()
            == (paths[False] / 'metadata.yaml').read_text())
