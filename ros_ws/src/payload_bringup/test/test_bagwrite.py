"""Tests of payload_bringup.bagwrite: CDR templates, the bag contract, fast == slow writer."""
import numpy as np
from payload_bringup import bagio, bagwrite, graph
from payload_common import frames, params, so3
import pytest
from rosbags.rosbag2 import Reader
import synthetic_flight

SPECS = (bagwrite.ODOMETRY, bagwrite.POSE_STAMPED, bagwrite.LINK_SETPOINT,
         bagwrite.DRONE_COMMAND, bagwrite.CLOCK)


@pytest.fixture(scope='module')
def store():
    return bagio.typestore()


@pytest.fixture(scope='module')
def flat():
    return params.defaults()


@pytest.fixture(scope='module')
def log():
    return synthetic_flight.synthetic_log(400)


def proto(store, spec):
    return {
        'nav_msgs/msg/Odometry': lambda: bagwrite.odometry_msg(store, 'drone_3/base_link_frd'),
        'geometry_msgs/msg/PoseStamped': lambda: bagwrite.pose_stamped_msg(store),
        'payload_msgs/msg/LinkSetpoint': lambda: bagwrite.link_setpoint_msg(store, 2),
        'payload_msgs/msg/DroneCommand': lambda: bagwrite.drone_command_msg(store, 4),
        'rosgraph_msgs/msg/Clock': lambda: bagwrite.clock_msg(store),
    }[spec.msgtype]()


def random_values(spec, n, rng):
    t_ns = np.sort(rng.integers(0, 2 ** 40, n))
    vals = {name: rng.normal(size=(n, len(paths))) * 10.0 ** rng.integers(-300, 300, (n, 1))
            for name, paths in spec.floats.items()}
    for name in spec.uints:
        vals[name] = rng.integers(0, 2 ** 63, n, dtype=np.uint64)
    return t_ns, vals


@pytest.mark.parametrize('spec', SPECS, ids=lambda s: s.msgtype.split('/')[-1])
def test_patched_bytes_decode_to_the_values(store, spec):
    """deserialize_cdr of every patched message gives exactly the values written."""
    rng = np.random.default_rng(1)
    lay = bagwrite.find_layout(store, spec, proto(store, spec))
    t_ns, vals = random_values(spec, 50, rng)
    if spec.floats:
        vals[next(iter(spec.floats))][3, 0] = np.nan
    rows = bagwrite.encode(lay, t_ns, vals)
    assert rows.shape == (50, lay.size)
    for k in range(50):
        msg = store.deserialize_cdr(rows[k].tobytes(), spec.msgtype)
        sec, nsec = (bagwrite._get(msg, p) for p in spec.stamp)
        assert sec * 10 ** 9 + nsec == t_ns[k]
        for name, paths in spec.floats.items():
            got = [bagwrite._get(msg, p) for p in paths]
            np.testing.assert_array_equal(got, vals[name][k])
        for name, (path, _dt) in spec.uints.items():
            assert bagwrite._get(msg, path) == int(vals[name][k])
        # and the constant part is what rosbags serializes for the same values
        assert store.serialize_cdr(msg, spec.msgtype) == rows[k].tobytes()
    dec = bagwrite.decode(lay, rows)
    np.testing.assert_array_equal(dec['t_ns'], t_ns)
    for name in spec.floats:
        np.testing.assert_array_equal(dec[name].reshape(50, -1), vals[name])


def test_layout_key_reads_string_lengths(store):
    lay = bagwrite.find_layout(store, bagwrite.ODOMETRY, bagwrite.odometry_msg(store, 'abc'))
    raw = np.frombuffer(lay.template, dtype=np.uint8)[None, :]
    key = bagwrite.layout_key(raw, bagwrite.ODOMETRY)
    assert key.tolist() == [[len('world_ned') + 1, len('abc') + 1]]


def test_fast_path_is_byte_identical_to_writer_write(tmp_path, log, flat):
    """Chunk boundaries, indexes, summary and metadata equal rosbags' own per-message path."""
    (tmp_path / 'a').mkdir()
    (tmp_path / 'b').mkdir()
    bagwrite.write_flight(tmp_path / 'a' / 'bag', log, flat, fast=True)
    bagwrite.write_flight(tmp_path / 'b' / 'bag', log, flat, fast=False)
    fast = (tmp_path / 'a' / 'bag' / 'bag.mcap').read_bytes()
    slow = (tmp_path / 'b' / 'bag' / 'bag.mcap').read_bytes()
    assert len(fast) > 2 * bagwrite.CHUNK_LIMIT      # several chunks are closed
    assert fast == slow
    assert ((tmp_path / 'a' / 'bag' / 'metadata.yaml').read_text()
            == (tmp_path / 'b' / 'bag' / 'metadata.yaml').read_text())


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
    from payload_bringup import analyze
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
    sp = seen['/drone_4/link_setpoint'][0][1]
    assert (sp.header.frame_id, sp.drone_index) == ('world_ned', 4)


def test_log_of_a_short_flight_writes_its_rows(tmp_path, flat):
    log = synthetic_flight.synthetic_log(50).head(17)
    counts = bagwrite.write_flight(tmp_path / 'bag', log, flat, clock=False)
    assert '/clock' not in counts
    assert counts['/drone_3/cmd'] == 17


@pytest.mark.ros
def test_rclpy_deserializes_the_patched_bytes(store):
    """rclpy (rosidl's C deserializer) reads the patched bytes back to the same values."""
    import importlib

    from rclpy.serialization import deserialize_message
    rng = np.random.default_rng(2)
    for spec in SPECS:
        pkg, kind, name = spec.msgtype.split('/')
        cls = getattr(importlib.import_module(f'{pkg}.{kind}'), name)
        lay = bagwrite.find_layout(store, spec, proto(store, spec))
        t_ns, vals = random_values(spec, 10, rng)
        rows = bagwrite.encode(lay, t_ns, vals)
        for k in range(10):
            msg = deserialize_message(rows[k].tobytes(), cls)
            sec, nsec = (bagwrite._get(msg, p) for p in spec.stamp)
            assert sec * 10 ** 9 + nsec == t_ns[k]
            for fname, paths in spec.floats.items():
                got = [bagwrite._get(msg, p) for p in paths]
                np.testing.assert_array_equal(got, vals[fname][k])
            for fname, (path, _dt) in spec.uints.items():
                assert bagwrite._get(msg, path) == int(vals[fname][k])
        if spec.strings:
            assert msg.header.frame_id == bagwrite._get(proto(store, spec), 'header.frame_id')
