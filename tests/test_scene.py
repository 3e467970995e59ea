"""The scene core (payload_common.scene) and its CDR encoding (payload_common.scene_cdr):
geometry from the parameters, and bytes equal to rclpy's serializer / readable by rosbags."""
import dataclasses
import math

import numpy as np
import pytest
from payload_common import frames, params, scene, scene_cdr, so3


def _cfg(**over):
    return scene.SceneConfig.from_params({**params.defaults(), **over})


def _pose(seed=0):
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=3)
    quat = so3.rot_to_quat(so3.euler_zyx_to_rot(rng.uniform(-0.5, 0.5, 3)))
    drones = rng.normal(size=(4, 3))
    dquat = np.array([so3.rot_to_quat(so3.euler_zyx_to_rot(rng.uniform(-0.5, 0.5, 3)))
                      for _ in range(4)])
    return pos, quat, drones, dquat


def _by_ns(markers):
    return {(m.ns, m.id): m for m in markers}


def test_payload_box_has_the_mass_and_inertia_of_the_parameters():
    m, a, b, c = 5.0, 0.6, 1.0, 0.3
    j = [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12]
    np.testing.assert_allclose(scene.payload_box_size(m, j), [a, b, c], rtol=1e-12)
    # the paper's 5 kg, 0.83 kg m^2 payload is a cube of about 1 m
    np.testing.assert_allclose(scene.payload_box_size(5.0, [0.83] * 3),
                               [math.sqrt(6 * 0.83 / 5)] * 3)
    # no box has these moments: edges clipped, still positive and finite
    edges = scene.payload_box_size(1.0, [1.0, 0.1, 0.1])
    assert np.all(edges > 0) and np.all(np.isfinite(edges))
    with pytest.raises(ValueError, match='positive'):
        scene.payload_box_size(0.0, [1.0, 1.0, 1.0])


def test_actual_markers_follow_the_ground_truth_and_the_parameters():
    cfg = _cfg(**{'payload.joint_offset_x': 0.7, 'payload.joint_offset_y': 0.4,
                  'actuators.arm_length': 0.25, 'viz.rotor_radius': 0.1,
                  'viz.line_width': 0.02})
    pos, quat, drones, dquat = _pose()
    trail = np.arange(12.0).reshape(4, 3)
    ms = _by_ns(scene.actual_markers(cfg, pos, quat, drones, dquat, trail))
    r_o = so3.quat_to_rot(quat)
    rho = np.array([[0.7, 0, 0], [-0.7, 0, 0], [0, 0.4, 0], [0, -0.4, 0]])
    joints = pos + rho @ r_o.T     # Assumption-1, written out independently
    links = ms[('links', 0)].points.reshape(4, 2, 3)
    np.testing.assert_allclose(links[:, 0], joints, atol=1e-15)
    np.testing.assert_array_equal(links[:, 1], drones)
    np.testing.assert_allclose(ms[('payload_joints', 0)].points, joints, atol=1e-15)
    box = ms[('payload', 0)]
    np.testing.assert_array_equal(box.position, pos)
    np.testing.assert_array_equal(box.orientation, quat)
    assert box.type == scene.CUBE
    np.testing.assert_allclose(box.scale, scene.payload_box_size(5.0, [0.83] * 3))
    for i in range(4):
        body = ms[('drones', i + 1)]
        np.testing.assert_array_equal(body.position, drones[i])
        r_i = so3.quat_to_rot(dquat[i])
        for j in range(4):
            rotor = ms[('rotors', 4 * i + j + 1)]
            rel = r_i.T @ (rotor.position - drones[i])   # in the drone's FRD frame
            assert abs(np.linalg.norm(rel) - 0.25) < 1e-12 and abs(rel[2]) < 1e-12
            assert abs(abs(rel[0]) - abs(rel[1])) < 1e-12      # 'x' layout: at 45 deg
            assert rotor.scale[0] == pytest.approx(0.2)
            np.testing.assert_array_equal(rotor.orientation, dquat[i])
    np.testing.assert_array_equal(ms[('payload_trail', 0)].points, trail)
    assert all(m.frame_id == frames.WORLD_NED for m in ms.values())
    assert ms[('links', 0)].scale[0] == 0.02
    assert len({(m.ns, m.id) for m in ms.values()}) == len(ms)   # ids unique per ns


def test_desired_links_point_from_the_joints_along_minus_q_des():
    cfg = _cfg()
    pos, quat, _drones, _ = _pose(1)
    q_des = np.array([[0.2, 0.0, 0.98], [-0.2, 0.0, 0.98], [0.0, 0.2, 0.98],
                      [0.0, -0.2, 0.98]])
    q_des /= np.linalg.norm(q_des, axis=1, keepdims=True)
    path = np.ones((5, 3))
    ms = _by_ns(scene.desired_markers(cfg, pos, quat, q_des, [1.0, 2.0, 3.0], path))
    seg = ms[('links_desired', 0)].points.reshape(4, 2, 3)
    np.testing.assert_allclose(seg[:, 0] - seg[:, 1], 2.0 * q_des, atol=1e-14)  # l = 2 m
    np.testing.assert_allclose(ms[('drones_desired', 0)].points, seg[:, 1])
    np.testing.assert_array_equal(ms[('reference', 0)].position, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(ms[('reference_path', 0)].points, path)
    actual = {m.color for m in scene.actual_markers(cfg, *_pose(), np.zeros((1, 3)))}
    assert not actual & {m.color for m in ms.values()}   # colours separate the two


def test_trail_and_reference_window():
    cfg = _cfg(**{'viz.period_steps': 10, 'viz.trail_s': 0.2})     # 20 Hz: 5 samples
    dt_ns = 5_000_000
    assert cfg.window_samples(dt_ns) == 5
    trail = scene.Trail(cfg, dt_ns)
    positions = np.arange(30.0).reshape(10, 3)
    for j, p in enumerate(positions):
        got = trail.add(10 * j, p)
        trail.add(10 * j, p + 100.0)          # a re-published step is not added twice
        np.testing.assert_array_equal(got, scene.trail_from_positions(cfg, dt_ns, positions, j))
    assert got.shape == (5, 3)
    np.testing.assert_array_equal(got[-1], positions[-1])
    win = scene.reference_window(lambda t: [t, 0.0, 0.0], 20, dt_ns, cfg)
    np.testing.assert_allclose(win[:, 0], [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3])
    calls = []

    def at(t):
        calls.append(t)
        return [t, 2.0 * t, -t]
    sliding = scene.ReferenceWindow(at, dt_ns, cfg)
    for k in (0, 10, 20, 20, 30, 200, 210, 190):   # a repeated step, a jump, a step back
        np.testing.assert_array_equal(sliding(k), scene.reference_window(at, k, dt_ns, cfg))
    n_calls = len(calls)
    sliding(220)                    # steps 180..260: only 260 is new
    assert len(calls) == n_calls + 1


def test_transforms_of_the_moving_frames():
    pos, quat, drones, dquat = _pose()
    tfs = scene.truth_transforms(pos, quat, drones, dquat)
    children = ['payload_frd'] + [f'drone_{i}/base_link_frd' for i in range(1, 5)]
    assert [(t.parent, t.child) for t in tfs] == [('world_ned', c) for c in children]
    np.testing.assert_array_equal(tfs[3].translation, drones[2])
    np.testing.assert_array_equal(tfs[3].rotation, dquat[2])


def _scene_bytes():
    cfg = _cfg()
    pos, quat, drones, dquat = _pose()
    markers = scene.actual_markers(cfg, pos, quat, drones, dquat, np.zeros((0, 3))) + \
        scene.desired_markers(cfg, pos, quat, np.eye(3)[[2, 2, 2, 2]], pos, np.ones((3, 3)))
    t_ns = 12_345_000_000 + 5_000_000
    return (cfg, markers, scene.truth_transforms(pos, quat, drones, dquat), t_ns,
            scene_cdr.encode_marker_array(markers, t_ns),
            scene_cdr.encode_tf_message(scene.truth_transforms(pos, quat, drones, dquat),
                                        t_ns))


def _marker_array_field_by_field(markers, t_ns: int) -> bytes:
    """The MarkerArray CDR written one field at a time (scene_cdr._Writer): the reference
    for the one-pack-per-marker encoder."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    w = scene_cdr._Writer()
    w.u32(len(markers))
    for m in markers:
        w.header(sec, nsec, m.frame_id)
        w.string(m.ns)
        w.pack(4, 'iii', int(m.id), int(m.type), scene_cdr.ADD)
        w.f64_array(np.concatenate([np.asarray(m.position, dtype=float).reshape(3),
                                    np.asarray(m.orientation, dtype=float).reshape(4),
                                    np.asarray(m.scale, dtype=float).reshape(3)]))
        w.pack(4, 'ffff', *(float(c) for c in m.color))
        w.pack(4, 'iI', 0, 0)
        w.pack(1, 'B', 0)
        points = np.asarray(m.points, dtype=float).reshape(-1, 3)
        w.u32(points.shape[0])
        if points.shape[0]:
            w.f64_array(points)
        w.u32(0)
        w.buf += scene_cdr._TAIL
    return bytes(w.buf)


@pytest.mark.parametrize('n_trail', [0, 1, 2, 5])
def test_marker_array_bytes_equal_the_field_by_field_writing(n_trail):
    """Every start offset modulo 8 and point count: strings of odd lengths shift them."""
    cfg = _cfg()
    pos, quat, drones, dquat = _pose()
    trail = np.arange(3.0 * n_trail).reshape(-1, 3)
    markers = scene.actual_markers(cfg, pos, quat, drones, dquat, trail) + \
        scene.desired_markers(cfg, pos, quat, np.eye(3)[[2, 2, 2, 2]], pos, trail)
    odd = [dataclasses.replace(m, ns=m.ns + 'x' * j, frame_id='f' * (j + 1))
           for j, m in enumerate(markers)]
    for ms in (markers, odd, odd[::-1], odd[1:]):
        t_ns = 3_000_000_007 + len(ms)
        assert scene_cdr.encode_marker_array(ms, t_ns) == _marker_array_field_by_field(ms, t_ns)


def test_cdr_reads_back_with_rosbags():
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    _cfg_, markers, tfs, t_ns, data, tf_data = _scene_bytes()
    arr = store.deserialize_cdr(data, 'visualization_msgs/msg/MarkerArray')
    assert len(arr.markers) == len(markers)
    for got, want in zip(arr.markers, markers):
        assert (got.ns, got.id, got.type, got.action) == (want.ns, want.id, want.type, 0)
        assert got.header.frame_id == 'world_ned'
        assert got.header.stamp.sec * 10 ** 9 + got.header.stamp.nanosec == t_ns
        np.testing.assert_array_equal(
            [got.pose.position.x, got.pose.position.y, got.pose.position.z], want.position)
        np.testing.assert_array_equal(
            np.array([[p.x, p.y, p.z] for p in got.points]).reshape(-1, 3), want.points)
        np.testing.assert_allclose([got.color.r, got.color.g, got.color.b, got.color.a],
                                   want.color, rtol=1e-7)
    tf = store.deserialize_cdr(tf_data, 'tf2_msgs/msg/TFMessage')
    assert [t.child_frame_id for t in tf.transforms] == [t.child for t in tfs]
    r = tf.transforms[1].transform.rotation
    np.testing.assert_array_equal([r.x, r.y, r.z, r.w], tfs[1].rotation)


@pytest.mark.ros
def test_cdr_equals_rclpy_serialization():
    """Same length as rclpy's bytes and the same message when rclpy reads them (rclpy
    leaves its alignment padding uninitialised, so the padding bytes themselves differ)."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point, TransformStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import ColorRGBA
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import Marker, MarkerArray
    _cfg_, markers, tfs, t_ns, data, tf_data = _scene_bytes()
    stamp = Time(sec=t_ns // 10 ** 9, nanosec=t_ns % 10 ** 9)
    msgs = []
    for m in markers:
        msg = Marker(ns=m.ns, id=m.id, type=m.type, action=Marker.ADD)
        msg.header.stamp = stamp
        msg.header.frame_id = m.frame_id
        (msg.pose.position.x, msg.pose.position.y, msg.pose.position.z) = map(float, m.position)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = map(float, m.orientation)
        msg.scale.x, msg.scale.y, msg.scale.z = map(float, m.scale)
        msg.color = ColorRGBA(**{k: float(np.float32(c)) for k, c in zip('rgba', m.color)})
        msg.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                      for p in np.asarray(m.points).reshape(-1, 3)]
        msgs.append(msg)
    want = MarkerArray(markers=msgs)
    assert len(serialize_message(want)) == len(data)
    assert deserialize_message(data, MarkerArray) == want
    out = []
    for t in tfs:
        msg = TransformStamped(child_frame_id=t.child)
        msg.header.stamp = stamp
        msg.header.frame_id = t.parent
        tr = msg.transform.translation
        tr.x, tr.y, tr.z = map(float, t.translation)
        r = msg.transform.rotation
        r.x, r.y, r.z, r.w = map(float, t.rotation)
        out.append(msg)
    want = TFMessage(transforms=out)
    assert len(serialize_message(want)) == len(tf_data)
    assert deserialize_message(tf_data, TFMessage) == want


def _scenes(m, seed=0):
    """``m`` random scenes: poses (non-unit quaternions too), set-points, trails and
    windows of changing lengths (0 .. 6 points)."""
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(m, 3)) * 5.0
    quat = rng.normal(size=(m, 4))
    drones = rng.normal(size=(m, 4, 3)) * 3.0
    dquat = rng.normal(size=(m, 4, 4))
    q_des = rng.normal(size=(m, 4, 3))
    ref = rng.normal(size=(m, 3))
    trails = [rng.normal(size=(int(rng.integers(0, 7)), 3)) for _ in range(m)]
    windows = [rng.normal(size=(int(rng.integers(0, 7)), 3)) for _ in range(m)]
    t_ns = 1_000_000_000 * rng.integers(0, 100, m) + rng.integers(0, 1_000_000_000, m)
    return pos, quat, drones, dquat, q_des, ref, trails, windows, t_ns


def _fields(m):
    arrays = (m.position, m.orientation, m.points)
    return (m.ns, m.id, m.type, tuple(m.scale), tuple(m.color), m.frame_id,
            *(np.asarray(v, dtype=float).tobytes() for v in arrays))


@pytest.mark.parametrize('over', [{}, {'actuators.layout': 'plus', 'viz.line_width': 0.013,
                                       'viz.rotor_radius': 0.31, 'payload.mass': 3.0}])
def test_marker_rows_are_the_per_scene_markers_bit_for_bit(over):
    """actual_marker_rows / desired_marker_rows and their encoding: in every scene the
    per-step functions' markers, values and bytes (what the graph's nodes publish)."""
    cfg = _cfg(**over)
    m = 40
    pos, quat, drones, dquat, q_des, ref, trails, windows, t_ns = _scenes(m)
    actual = scene.actual_marker_rows(cfg, pos, quat, drones, dquat, trails)
    desired = scene.desired_marker_rows(cfg, pos, quat, q_des, ref, windows)
    enc_a = scene_cdr.encode_marker_arrays(actual, t_ns)
    enc_d = scene_cdr.encode_marker_arrays(desired, t_ns)
    tfs = scene_cdr.encode_tf_messages(*scene.truth_transform_rows(pos, quat, drones, dquat),
                                       t_ns)
    assert len(enc_a) == len(enc_d) == len(tfs) == m
    for j in range(m):
        per_a = scene.actual_markers(cfg, pos[j], quat[j], drones[j], dquat[j], trails[j])
        per_d = scene.desired_markers(cfg, pos[j], quat[j], q_des[j], ref[j], windows[j])
        assert [_fields(r.row(j)) for r in actual] == [_fields(mk) for mk in per_a]
        assert [_fields(r.row(j)) for r in desired] == [_fields(mk) for mk in per_d]
        assert enc_a[j] == scene_cdr.encode_marker_array(per_a, int(t_ns[j]))
        assert enc_d[j] == scene_cdr.encode_marker_array(per_d, int(t_ns[j]))
        assert tfs[j] == scene_cdr.encode_tf_message(
            scene.truth_transforms(pos[j], quat[j], drones[j], dquat[j]), int(t_ns[j]))


def _rows_of(per_scene, uniform=True):
    """MarkerRows of scenes of markers with the same structure: points stacked where
    ``uniform`` and their count is the same in every scene, else a list."""
    rows = []
    for i, first in enumerate(per_scene[0]):
        ms = [s[i] for s in per_scene]
        pts = [np.asarray(mk.points, dtype=float).reshape(-1, 3) for mk in ms]
        if uniform and len({len(p) for p in pts}) == 1:
            pts = np.stack(pts)
        rows.append(scene.MarkerRows(
            first.ns, first.id, first.type, first.scale, first.color,
            position=np.stack([np.asarray(mk.position, dtype=float) for mk in ms]),
            orientation=np.stack([np.asarray(mk.orientation, dtype=float) for mk in ms]),
            points=pts, frame_id=first.frame_id))
    return rows


@pytest.mark.parametrize('order', ['as drawn', 'odd strings', 'reversed', 'lists only'])
def test_marker_arrays_equal_the_message_of_each_scene(order):
    """Every start offset modulo 8 (strings of odd lengths), a marker of changing point
    count first (so every one after it is packed per scene) or last, point lists of one
    count: each message is encode_marker_array's."""
    cfg = _cfg()
    m = 9
    pos, quat, drones, dquat, q_des, ref, trails, windows, t_ns = _scenes(m, seed=3)
    per_scene = []
    for j in range(m):
        ms = scene.actual_markers(cfg, pos[j], quat[j], drones[j], dquat[j], trails[j]) + \
            scene.desired_markers(cfg, pos[j], quat[j], q_des[j], ref[j], windows[j])
        if order == 'odd strings':
            ms = [dataclasses.replace(mk, ns=mk.ns + 'x' * i, frame_id='f' * (i + 1))
                  for i, mk in enumerate(ms)]
        elif order == 'reversed':
            ms = ms[::-1]
        per_scene.append(ms)
    rows = _rows_of(per_scene, uniform=order != 'lists only')
    got = scene_cdr.encode_marker_arrays(rows, t_ns)
    for j in range(m):
        assert got[j] == scene_cdr.encode_marker_array(per_scene[j], int(t_ns[j]))
    one = _rows_of([ms[:1] for ms in per_scene[:1]], uniform=order != 'lists only')
    assert scene_cdr.encode_marker_arrays(one, t_ns[:1]) == \
        [scene_cdr.encode_marker_array(per_scene[0][:1], int(t_ns[0]))]
    assert scene_cdr.encode_marker_arrays(rows, np.zeros(0, dtype=np.int64)) == []


def test_reference_windows_are_the_sliding_windows():
    cfg = _cfg(**{'viz.period_steps': 10, 'viz.trail_s': 0.2})     # 5 samples back
    dt_ns = 5_000_000

    def at(t):
        return [t, 2.0 * t, -t]
    sliding = scene.ReferenceWindow(at, dt_ns, cfg)
    windows = scene.reference_windows(at, 12, dt_ns, cfg)
    assert len(windows) == 12
    for j, win in enumerate(windows):
        assert np.array_equal(win, sliding(10 * j))
