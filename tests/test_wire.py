"""payload_common.wire produces rclpy's CDR layout (rclpy reads it back to the same message)
and decodes rclpy's and rosbags' bytes."""
import struct

import numpy as np
import pytest

from payload_common import wire

pytestmark = pytest.mark.ros
serialization = pytest.importorskip('rclpy.serialization')


def _vec(rng, n):
    return [float(v) for v in rng.normal(size=n) * 10]


def _cases(rng):
    """(codec, values, rclpy message) triples with the same content."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from payload_msgs.msg import DroneCommand, LinkSetpoint, PayloadRadio, PayloadState
    from payload_msgs.msg import RelativeMeasurement
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    def header(msg, values, frame):
        values.update(sec=int(rng.integers(0, 2 ** 31 - 1)),
                      nanosec=int(rng.integers(0, 10 ** 9)), frame_id=frame)
        msg.header.stamp.sec, msg.header.stamp.nanosec = values['sec'], values['nanosec']
        msg.header.frame_id = frame

    def v3(obj, vals):
        obj.x, obj.y, obj.z = vals

    def q4(obj, vals):
        obj.x, obj.y, obj.z, obj.w = vals

    out = []
    m, v = PayloadState(), {}
    header(m, v, 'world_ned')
    v.update(step=int(rng.integers(0, 2 ** 40)), position=_vec(rng, 3),
             orientation=_vec(rng, 4), velocity_world=_vec(rng, 3),
             acceleration_world=_vec(rng, 3), angular_velocity_body=_vec(rng, 3),
             angular_acceleration_body=_vec(rng, 3))
    m.step = v['step']
    v3(m.pose.position, v['position'])
    q4(m.pose.orientation, v['orientation'])
    for name in ('velocity_world', 'acceleration_world', 'angular_velocity_body',
                 'angular_acceleration_body'):
        v3(getattr(m, name), v[name])
    out.append((wire.PAYLOAD_STATE, v, m))

    m, v = RelativeMeasurement(), {}
    header(m, v, 'world_ned')
    v.update(step=7, drone_index=3, relative_position_world=_vec(rng, 3),
             relative_acceleration_world=_vec(rng, 3))
    m.step, m.drone_index = 7, 3
    v3(m.relative_position_world, v['relative_position_world'])
    v3(m.relative_acceleration_world, v['relative_acceleration_world'])
    out.append((wire.RELATIVE_MEASUREMENT, v, m))

    m, v = LinkSetpoint(), {}
    header(m, v, 'world_ned')
    v.update(step=9, drone_index=2, q_des_world=_vec(rng, 3), dq_des_world=_vec(rng, 3),
             force_des=12.5)
    m.step, m.drone_index, m.force_des = 9, 2, 12.5
    v3(m.q_des_world, v['q_des_world'])
    v3(m.dq_des_world, v['dq_des_world'])
    out.append((wire.LINK_SETPOINT, v, m))

    m, v = PayloadRadio(), {}
    header(m, v, 'world_ned')
    v.update(seq=int(rng.integers(0, 2 ** 40)), step=int(rng.integers(0, 2 ** 40)),
             drone_index=3, position=_vec(rng, 3), orientation=_vec(rng, 4),
             velocity_world=_vec(rng, 3), acceleration_world=_vec(rng, 3),
             angular_velocity_body=_vec(rng, 3), angular_acceleration_body=_vec(rng, 3),
             q_des_world=_vec(rng, 3), dq_des_world=_vec(rng, 3), force_des=13.25)
    m.seq, m.step, m.drone_index, m.force_des = v['seq'], v['step'], 3, 13.25
    v3(m.pose.position, v['position'])
    q4(m.pose.orientation, v['orientation'])
    for name in ('velocity_world', 'acceleration_world', 'angular_velocity_body',
                 'angular_acceleration_body', 'q_des_world', 'dq_des_world'):
        v3(getattr(m, name), v[name])
    out.append((wire.PAYLOAD_RADIO, v, m))

    m, v = DroneCommand(), {}
    header(m, v, 'drone_4/base_link_frd')
    v.update(step=11, drone_index=4, thrust=21.0)
    m.step, m.drone_index, m.thrust = 11, 4, 21.0
    for name in ('torque_body', 'force_des_world', 'attitude_des_euler', 'q_hat_world',
                 'dq_hat_world'):
        v[name] = _vec(rng, 3)
        v3(getattr(m, name), v[name])
    out.append((wire.DRONE_COMMAND, v, m))

    m, v = Imu(), {}
    header(m, v, 'drone_1/base_link_frd')
    v.update(orientation=_vec(rng, 4), angular_velocity=_vec(rng, 3),
             linear_acceleration=_vec(rng, 3), orientation_covariance=_vec(rng, 9),
             angular_velocity_covariance=_vec(rng, 9),
             linear_acceleration_covariance=_vec(rng, 9))
    q4(m.orientation, v['orientation'])
    v3(m.angular_velocity, v['angular_velocity'])
    v3(m.linear_acceleration, v['linear_acceleration'])
    m.orientation_covariance = np.array(v['orientation_covariance'])
    m.angular_velocity_covariance = np.array(v['angular_velocity_covariance'])
    m.linear_acceleration_covariance = np.array(v['linear_acceleration_covariance'])
    out.append((wire.IMU, v, m))

    m, v = Odometry(), {}
    header(m, v, 'world_ned')
    v.update(child_frame_id='drone_2/base_link_frd', position=_vec(rng, 3),
             orientation=_vec(rng, 4), linear=_vec(rng, 3), angular=_vec(rng, 3),
             pose_covariance=_vec(rng, 36), twist_covariance=_vec(rng, 36))
    m.child_frame_id = v['child_frame_id']
    v3(m.pose.pose.position, v['position'])
    q4(m.pose.pose.orientation, v['orientation'])
    v3(m.twist.twist.linear, v['linear'])
    v3(m.twist.twist.angular, v['angular'])
    m.pose.covariance = np.array(v['pose_covariance'])
    m.twist.covariance = np.array(v['twist_covariance'])
    out.append((wire.ODOMETRY, v, m))

    m, v = PoseStamped(), {}
    header(m, v, 'world_ned')
    v.update(position=_vec(rng, 3), orientation=_vec(rng, 4))
    v3(m.pose.position, v['position'])
    q4(m.pose.orientation, v['orientation'])
    out.append((wire.POSE_STAMPED, v, m))

    m, v = Clock(), {'sec': 5, 'nanosec': 123}
    m.clock.sec, m.clock.nanosec = 5, 123
    out.append((wire.CLOCK, v, m))
    return out


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_encode_is_rclpy_bytes_and_decodes_back(seed):
    for codec, values, msg in _cases(np.random.default_rng(seed)):
        data = codec.encode(values)
        theirs = serialization.serialize_message(msg)
        # Same layout; padding bytes are not initialised by rclpy, so compare content.
        assert len(data) == len(theirs), codec.type_name
        assert serialization.deserialize_message(data, type(msg)) == msg, codec.type_name
        decoded = codec.decode(theirs)
        for key, value in values.items():
            got = decoded[key]
            assert (list(got) if isinstance(got, tuple) else got) == value, (codec.type_name,
                                                                             key)


def test_rosbags_reads_the_bytes():
    from payload_bringup.bagio import typestore
    store = typestore()
    for codec, values, msg in _cases(np.random.default_rng(5)):
        ros = store.deserialize_cdr(codec.encode(values), codec.type_name)
        again = codec.decode(bytes(store.serialize_cdr(ros, codec.type_name)))
        assert again == codec.decode(codec.encode(values)), codec.type_name


def test_other_frame_length_still_decodes():
    v = {'sec': 1, 'nanosec': 2, 'frame_id': 'a_much_longer_frame_name_than_usual', 'step': 3,
         'drone_index': 1, 'relative_position_world': [1.0, 2.0, 3.0],
         'relative_acceleration_world': [4.0, 5.0, 6.0]}
    out = wire.RELATIVE_MEASUREMENT.decode(wire.RELATIVE_MEASUREMENT.encode(v))
    assert out['relative_acceleration_world'] == (4.0, 5.0, 6.0)
    assert out['frame_id'] == v['frame_id']


def test_garbage_is_a_wire_error():
    with pytest.raises(wire.WireError):
        wire.DRONE_COMMAND.decode(b'\x00\x01\x00\x00\x01')
    with pytest.raises(wire.WireError):
        wire.DRONE_COMMAND.decode(b'\x01\x00\x00\x00' + bytes(100))
    with pytest.raises(wire.WireError, match='expected 3 values'):
        wire.DRONE_COMMAND.encode({'torque_body': [1.0]})


# --- the codecs against the message definitions -----------------------------------------

_PRIMITIVE = {'i32': 'int32', 'u32': 'uint32', 'u64': 'uint64', 'u8': 'uint8',
              'f64': 'float64', 'str': 'string'}


def _definition_primitives(store, msgtype: str, sequence_length: int = None) -> list:
    """The primitive types of ``msgtype``'s definition, flattened in order (fixed layout);
    a sequence of messages counts as ``sequence_length`` elements after its uint32 count."""
    from rosbags.typesys.base import Nodetype
    out = []
    for _name, (nodetype, detail) in store.fielddefs[msgtype][1]:
        if nodetype == Nodetype.BASE:
            out.append(detail[0])
        elif nodetype == Nodetype.NAME:
            out += _definition_primitives(store, detail)
        elif nodetype == Nodetype.ARRAY:
            (sub_type, sub_detail), length = detail
            one = ([sub_detail[0]] if sub_type == Nodetype.BASE
                   else _definition_primitives(store, sub_detail))
            out += one * length
        elif nodetype == Nodetype.SEQUENCE and sequence_length is not None:
            (sub_type, sub_detail), _bound = detail
            assert sub_type == Nodetype.NAME, f'{msgtype}: a sequence of primitives'
            out += ['uint32'] + _definition_primitives(store, sub_detail) * sequence_length
        else:
            raise AssertionError(f'{msgtype}: a sequence has no fixed layout')
    return out


def _codec_primitives(codec) -> list:
    out = []
    for kind, _name, count, _off in codec._walk(tuple(1 for _ in codec.string_fields()))[1]:
        out += [_PRIMITIVE[kind]] * (1 if kind == 'str' else count)
    return out


@pytest.fixture(scope='module')
def store():
    from payload_bringup.bagio import typestore
    return typestore()


@pytest.mark.parametrize('codec', list(wire.ALL.values()), ids=lambda c: c.type_name)
def test_codec_fields_are_the_message_definition(store, codec):
    """Same primitive types in the same order as the .msg definition: the same CDR layout."""
    assert _codec_primitives(codec) == _definition_primitives(store, codec.type_name)


def test_tf_message_codec_is_the_definition(store):
    """/tf of the moving frames: a TFMessage of a fixed number of transforms."""
    for n in (1, 5):
        assert _codec_primitives(wire.tf_message(n)) == _definition_primitives(
            store, 'tf2_msgs/msg/TFMessage', sequence_length=n)
    assert _codec_primitives(wire.tf_message(4)) != _definition_primitives(
        store, 'tf2_msgs/msg/TFMessage', sequence_length=5)


def test_tf_message_codec_against_rosbags_and_the_array_path(store):
    """Encoded transforms read back with rosbags; encode_array (t_ns sets every stamp)
    gives the bytes of encode; decode_array's t_ns is the first stamp."""
    rng = np.random.default_rng(11)
    codec = wire.tf_message(3)
    strings = {}
    for j in range(3):
        strings.update({f'{j}.frame_id': 'world_ned', f'{j}.child_frame_id': f'frame_{j}'})
    n = 4
    t_ns = rng.integers(0, 2 ** 60, n)
    vals = {'t_ns': t_ns, 'transforms': 3}
    for j in range(3):
        vals[f'{j}.translation'] = rng.normal(size=(n, 3))
        vals[f'{j}.rotation'] = rng.normal(size=(n, 4))
    rows = codec.encode_array(n, vals, strings)
    for k in range(n):
        one = {**strings, 'transforms': 3}
        for j in range(3):
            one.update({f'{j}.{key}': v for key, v in wire.stamp_fields(t_ns[k]).items()})
            one[f'{j}.translation'] = vals[f'{j}.translation'][k].tolist()
            one[f'{j}.rotation'] = vals[f'{j}.rotation'][k].tolist()
        data = codec.encode(one)
        assert rows[k].tobytes() == data
        msg = store.deserialize_cdr(data, codec.type_name)
        assert [t.child_frame_id for t in msg.transforms] == ['frame_0', 'frame_1', 'frame_2']
        for j, tf in enumerate(msg.transforms):
            assert tf.header.stamp.sec * 10 ** 9 + tf.header.stamp.nanosec == t_ns[k]
            r = tf.transform.rotation
            assert [r.x, r.y, r.z, r.w] == one[f'{j}.rotation']
    dec = codec.decode_array([r.tobytes() for r in rows])
    np.testing.assert_array_equal(dec['t_ns'], t_ns)
    np.testing.assert_array_equal(dec['2.translation'], vals['2.translation'])


def test_definition_check_can_fail(store):
    swapped = wire.Codec('payload_msgs/msg/LinkSetpoint', [
        ('stamp',), ('str', 'frame_id'), ('u8', 'drone_index'), ('u64', 'step'),
        ('f64', 'q_des_world', 3), ('f64', 'dq_des_world', 3), ('f64', 'force_des', 1)])
    assert _codec_primitives(swapped) != _definition_primitives(store, swapped.type_name)


# --- many messages at once (the bag writer and reader) ----------------------------------

def _random_arrays(codec, n, rng):
    vals = {'t_ns': rng.integers(0, 2 ** 60, n)}   # sec within int32
    for kind, name, count, _off in codec._walk(tuple(1 for _ in codec.string_fields()))[1]:
        if kind == 'f64':
            vals[name] = (rng.normal(size=(n, count)) * 10.0 ** rng.integers(-300, 300, (n, 1)))
            vals[name] = vals[name][:, 0] if count == 1 else vals[name]
        elif kind == 'u64':
            vals[name] = rng.integers(0, 2 ** 63, n, dtype=np.uint64)
        elif kind == 'u8':
            vals[name] = rng.integers(0, 256, n)
    return vals


@pytest.mark.parametrize('codec', list(wire.ALL.values()), ids=lambda c: c.type_name)
def test_array_path_equals_the_scalar_path(codec):
    rng = np.random.default_rng(3)
    n = 20
    vals = _random_arrays(codec, n, rng)
    first = next((k for k in vals if k != 't_ns'), None)
    if first is not None and vals[first].dtype.kind == 'f':
        vals[first].flat[0] = np.nan
    strings = {s: f'frame_{s}' for s in codec.string_fields()}
    rows = codec.encode_array(n, vals, strings)
    datas = []
    for k in range(n):
        one = {**strings, **wire.stamp_fields(vals['t_ns'][k])}
        one.update({name: (v[k].tolist() if np.ndim(v[k]) else v[k].item())
                    for name, v in vals.items() if name != 't_ns'})
        assert rows[k].tobytes() == codec.encode(one), (codec.type_name, k)
        datas.append(rows[k].tobytes())
    # other string lengths in the same decode call (another layout, even the same size)
    other = {**strings, **{s: 'x' * (5 + i) for i, s in enumerate(codec.string_fields())}}
    datas.append(codec.encode_array(1, {k: v[:1] for k, v in vals.items()}, other)[0].tobytes())
    dec = codec.decode_array(datas)
    np.testing.assert_array_equal(dec['t_ns'][:n], vals['t_ns'])
    assert dec['t_ns'][n] == vals['t_ns'][0]
    for name, v in vals.items():
        np.testing.assert_array_equal(dec[name][:n], np.asarray(v).astype(dec[name].dtype))
        np.testing.assert_array_equal(dec[name][n], np.asarray(v)[0].astype(dec[name].dtype))


def test_array_errors_are_wire_errors():
    with pytest.raises(wire.WireError, match='no numeric field'):
        wire.DRONE_COMMAND.encode_array(2, {'torque': np.zeros((2, 3))})
    good = wire.ODOMETRY.encode({'frame_id': 'world_ned', 'child_frame_id': 'payload_frd'})
    with pytest.raises(wire.WireError):
        wire.ODOMETRY.decode_array([good[:300]])
    with pytest.raises(wire.WireError, match='little-endian'):
        wire.ODOMETRY.decode_array([b'\x01\x00\x00\x00' + good[4:]])


@pytest.mark.parametrize('codec', list(wire.ALL.values()), ids=lambda c: c.type_name)
def test_missing_fields_encode_as_zeros_and_arrays_as_floats(codec):
    """The generated encoders: a missing field is zeros, an array may be a numpy array,
    a list or a tuple (ints too), and a wrong length is an error."""
    strings = {s: 'frame' for s in codec.string_fields()}
    zeros, given = dict(strings), dict(strings)
    for kind, name, count, _off in codec._walk(tuple(6 for _ in strings))[1]:
        if kind == 'f64' and count > 1:
            zeros[name] = np.zeros(count)
            given[name] = list(range(count))
    assert codec.encode(strings) == codec.encode(zeros)
    as_floats = {k: (np.asarray(v, dtype=float) if isinstance(v, list) else v)
                 for k, v in given.items()}
    assert codec.encode(given) == codec.encode(as_floats) == codec.encode(
        {k: (tuple(v) if isinstance(v, list) else v) for k, v in given.items()})
    arrays = [k for k, v in given.items() if isinstance(v, list)]
    if arrays:
        with pytest.raises(wire.WireError, match='expected'):
            codec.encode({**given, arrays[-1]: given[arrays[-1]][:-1]})


# --- the unpacker's field positions (drone_agent.agent_endpoint) -------------------------

@pytest.mark.parametrize('seed', [0, 1])
def test_unpacked_index_is_where_the_unpacker_puts_each_field(seed):
    for codec, values, _msg in _cases(np.random.default_rng(seed)):
        data = codec.encode(values)
        decoded = codec.decode(data)
        strings = {s: decoded[s] for s in codec.string_fields()}
        flat = codec.unpacker(strings)(data)
        assert flat is not None, codec.type_name
        for kind, name, count, _off in codec._walk(
                tuple(1 for _ in codec.string_fields()))[1]:
            if kind == 'str':
                continue
            i = codec.unpacked_index(name)
            want = decoded[name]
            assert list(flat[i:i + count]) == (list(want) if isinstance(want, tuple)
                                               else [want]), (codec.type_name, name)
    with pytest.raises(KeyError, match='no numeric field'):
        wire.IMU.unpacked_index('frame_id')


# --- packers (constant strings and fields, the rest positional) ----------------------------

def _packer_case(codec, rng):
    """``(fixed, free, values)``: random strings; each numeric field constant (zeros, -0.0,
    other values, a missing array) or free at random; ``values`` all of them for encode."""
    fixed, values = {}, {}
    for kind, name, count, _off in codec._walk(tuple(1 for _ in codec.string_fields()))[1]:
        if kind == 'str':
            fixed[name] = values[name] = 'f' * int(rng.integers(0, 12))
            continue
        if kind == 'f64':
            value = _vec(rng, count)
            if rng.random() < 0.3:
                value[int(rng.integers(0, count))] = -0.0
            value = value if count > 1 else value[0]
        else:
            value = int(rng.integers(0, 200 if kind == 'u8' else 2 ** 31))
        choice = rng.integers(0, 4)
        if choice == 0:     # a constant: zeros (pad bytes) or a missing array
            value = None if count > 1 and rng.random() < 0.5 else (
                [0.0] * count if count > 1 else 0 * value)
            fixed[name] = value
        elif choice == 1:   # a constant with non-zero bytes
            fixed[name] = value
        if value is not None:
            values[name] = value
    free = [values[n] for n in codec.free_fields(fixed)]
    return fixed, free, values


@pytest.mark.parametrize('codec', list(wire.ALL.values()) + [wire.tf_message(2)],
                         ids=lambda c: c.type_name)
def test_packer_is_encode(codec):
    rng = np.random.default_rng(7)
    for _ in range(40):
        fixed, free, values = _packer_case(codec, rng)
        pack = codec.packer(fixed)
        free = [np.asarray(v).tolist() if isinstance(v, list) and rng.random() < 0.5 else v
                for v in free]
        assert pack(*free) == codec.encode(values), (fixed, free)


def test_packer_errors():
    with pytest.raises(wire.WireError, match='must be fixed'):
        wire.IMU.packer({})
    with pytest.raises(wire.WireError, match='no fields'):
        wire.IMU.packer({'frame_id': 'a', 'orientaton': None})
    with pytest.raises(wire.WireError, match='expected 9 values'):
        wire.IMU.packer({'frame_id': 'a', 'orientation_covariance': [1.0]})
    pack = wire.CLOCK.packer({})
    assert pack(3, 4) == wire.CLOCK.encode({'sec': 3, 'nanosec': 4})
    with pytest.raises(struct.error):
        wire.RELATIVE_MEASUREMENT.packer({'frame_id': 'w'})(1, 2, 3, 4, [1.0, 2.0], [3.0])
    assert wire.ODOMETRY.free_fields({'pose_covariance': None}) == [
        'sec', 'nanosec', 'position', 'orientation', 'linear', 'angular', 'twist_covariance']


@pytest.mark.parametrize('codec', list(wire.ALL.values()) + [wire.tf_message(2)],
                         ids=lambda c: c.type_name)
def test_unpacker_is_decode_for_its_layout_and_none_otherwise(codec):
    rng = np.random.default_rng(8)
    for _ in range(10):
        _fixed, _free, values = _packer_case(codec, rng)
        strings = {n: values[n] for n in codec.string_fields()}
        data = codec.encode(values)
        decoded = codec.decode(data)
        flat = []
        for name in codec.free_fields(strings):
            v = decoded[name]
            flat += list(v) if isinstance(v, tuple) else [v]
        unpack = codec.unpacker(strings)
        assert unpack(data) == tuple(flat)
        assert unpack(data + b'\x00') is None and unpack(data[:-1]) is None
        assert unpack(b'\x01\x00' + data[2:]) is None
        if strings:   # another string length: not this layout (decode reads it)
            longer = {n: s + 'xyzw' for n, s in strings.items()}
            assert unpack(codec.encode({**values, **longer})) is None
