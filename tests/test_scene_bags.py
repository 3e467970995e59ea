"""Every bag holds /tf and /viz/scene (issue 13, items 1-2), checked against the ground truth.

The bag is read back with rosbags (as any tool would) and compared with the flight log's
ground truth: the five moving frames of /tf and, in /viz/scene, the drones (bodies, link
ends), the joints (``p_o + R_o rho_i``, Assumption-1 written out here) and the payload, to
1e-9; the desired links end at ``joint - l q_i^d``; one scene every ``viz.period_steps``.
"""
import numpy as np
import pytest
from payload_common import params, so3


def _read(bag):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    out = {'/tf': [], '/viz/scene': []}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, _t, data in reader.messages(connections=conns):
            out[conn.topic].append(store.deserialize_cdr(data, conn.msgtype))
    return out


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _xyz(p):
    return np.array([p.x, p.y, p.z])


def check_scene_bag(bag, log, flat):
    """Assert the bag's /tf and /viz/scene against ``log`` (see module doc)."""
    msgs = _read(bag)
    period = flat['viz.period_steps']
    row = {int(t): k for k, t in enumerate(log.t_ns)}
    want_steps = [k for k in range(len(log.t_ns)) if k % period == 0]
    tf_steps = sorted({row[_ns(m.transforms[0].header.stamp)] for m in msgs['/tf']})
    assert tf_steps == want_steps
    for m in msgs['/tf']:
        k = row[_ns(m.transforms[0].header.stamp)]
        frames = {t.child_frame_id: t for t in m.transforms}
        assert set(frames) == {'payload_frd'} | {f'drone_{i}/base_link_frd' for i in range(1, 5)}
        assert {t.header.frame_id for t in m.transforms} == {'world_ned'}
        np.testing.assert_allclose(_xyz(frames['payload_frd'].transform.translation),
                                   log.pos[k], atol=1e-9, rtol=0)
        for i in range(4):
            tr = frames[f'drone_{i + 1}/base_link_frd'].transform
            np.testing.assert_allclose(_xyz(tr.translation), log.drone_pos[k, i], atol=1e-9,
                                       rtol=0)
            r = tr.rotation
            np.testing.assert_allclose([r.x, r.y, r.z, r.w], log.drone_quat[k, i], atol=1e-9)
    d1, d2 = flat['payload.joint_offset_x'], flat['payload.joint_offset_y']
    rho = np.array([[d1, 0, 0], [-d1, 0, 0], [0, d2, 0], [0, -d2, 0]], dtype=float)
    seen = {}
    for m in msgs['/viz/scene']:
        ms = {(x.ns, x.id): x for x in m.markers}
        k = row[_ns(m.markers[0].header.stamp)]
        assert {_ns(x.header.stamp) for x in m.markers} == {int(log.t_ns[k])}
        assert {x.header.frame_id for x in m.markers} == {'world_ned'}
        joints = log.pos[k] + rho @ so3.quat_to_rot(log.quat[k]).T
        if ('links', 0) in ms:
            seen.setdefault('actual', []).append(k)
            seg = np.array([_xyz(p) for p in ms[('links', 0)].points]).reshape(4, 2, 3)
            np.testing.assert_allclose(seg[:, 0], joints, atol=1e-9, rtol=0)
            np.testing.assert_allclose(seg[:, 1], log.drone_pos[k], atol=1e-9, rtol=0)
            np.testing.assert_allclose([_xyz(p) for p in ms[('payload_joints', 0)].points],
                                       joints, atol=1e-9, rtol=0)
            np.testing.assert_allclose(_xyz(ms[('payload', 0)].pose.position), log.pos[k],
                                       atol=1e-9, rtol=0)
            for i in range(4):
                np.testing.assert_allclose(_xyz(ms[('drones', i + 1)].pose.position),
                                           log.drone_pos[k, i], atol=1e-9, rtol=0)
            trail = np.array([_xyz(p) for p in ms[('payload_trail', 0)].points])
            np.testing.assert_allclose(trail[-1], log.pos[k], atol=1e-9, rtol=0)
        if ('links_desired', 0) in ms:
            seen.setdefault('desired', []).append(k)
            seg = np.array([_xyz(p) for p in ms[('links_desired', 0)].points]).reshape(4, 2, 3)
            np.testing.assert_allclose(seg[:, 0], joints, atol=1e-9, rtol=0)
            np.testing.assert_allclose(seg[:, 1], joints - flat['link.length'] * log.q_des[k],
                                       atol=1e-9, rtol=0)
            np.testing.assert_allclose(_xyz(ms[('reference', 0)].pose.position),
                                       log.ref_pos[k], atol=1e-9, rtol=0)
    assert sorted(set(seen['actual'])) == want_steps
    assert sorted(set(seen['desired'])) == want_steps


def test_inprocess_bag_has_tf_and_scene(tmp_path):
    from payload_bringup import bagwrite, inprocess
    flat = params.resolve({'duration_s': 0.6, 'viz.period_steps': 7})
    log = inprocess.run(flat)
    assert log.steps == 121 and not log.failure
    bag = tmp_path / 'bag'
    counts = bagwrite.write_flight(bag, log, flat)
    assert counts['/tf'] == 18 and counts['/viz/scene'] == 2 * 18   # steps 0, 7, .., 119
    check_scene_bag(bag, log, flat)


def test_the_check_can_fail(tmp_path):
    """A drone off by 1e-6 m in the log is found in the bag's markers."""
    from payload_bringup import bagwrite, inprocess
    flat = params.resolve({'duration_s': 0.1})
    log = inprocess.run(flat)
    bag = tmp_path / 'bag'
    bagwrite.write_flight(bag, log, flat)
    log.drone_pos[10, 2, 0] += 1e-6
    with pytest.raises(AssertionError):
        check_scene_bag(bag, log, flat)


def _per_step_scene(log, flat):
    """The scene of a flight built step by step with the functions the graph's simulator
    and controller nodes call (payload_common.scene, scene_cdr): the reference for the
    in-process writer, which builds all scenes at once."""
    from payload_bringup import scene_bag
    from payload_common import reference, scene, scene_cdr
    from payload_common.lockstep import dt_ns_from_rate
    from payload_controller import config as ctrl_config
    cfg = scene.SceneConfig.from_params(flat)
    ref_cfg = ctrl_config.build(flat)[0].reference
    dt_ns = dt_ns_from_rate(flat['rate_hz'])
    steps = scene_bag.scene_steps(log.steps, flat)
    window = scene.ReferenceWindow(lambda t: reference.sample(ref_cfg, t).pos_world, dt_ns,
                                   cfg)
    out = []
    for j, k in enumerate(steps):
        t_ns = int(log.t_ns[k])
        trail = scene.trail_from_positions(cfg, dt_ns, log.pos[steps], j)
        actual = scene.actual_markers(cfg, log.pos[k], log.quat[k], log.drone_pos[k],
                                      log.drone_quat[k], trail)
        desired = scene.desired_markers(cfg, log.pos[k], log.quat[k], log.q_des[k],
                                        log.ref_pos[k], window(k))
        tfs = scene.truth_transforms(log.pos[k], log.quat[k], log.drone_pos[k],
                                     log.drone_quat[k])
        out += [(scene_bag.TF, t_ns, scene_cdr.encode_tf_message(tfs, t_ns)),
                (scene_bag.SCENE, t_ns, scene_cdr.encode_marker_array(actual, t_ns)),
                (scene_bag.SCENE, t_ns, scene_cdr.encode_marker_array(desired, t_ns))]
    return out


@pytest.mark.parametrize('over', [{'viz.period_steps': 3, 'viz.trail_s': 0.1},
                                  {'viz.period_steps': 1, 'viz.trail_s': 0.02},
                                  {'viz.period_steps': 7}])
def test_the_writers_scene_is_the_per_step_scene_byte_for_byte(over):
    """All scenes at once (scene_bag.scene_messages) = the per-step construction, also while
    the trail and the reference window grow and once they are full."""
    from payload_bringup import inprocess, scene_bag
    flat = params.resolve({'duration_s': 0.6, **over})
    log = inprocess.run(flat)
    want = _per_step_scene(log, flat)
    assert len(want) == 3 * len(scene_bag.scene_steps(log.steps, flat))
    assert scene_bag.scene_messages(log, flat) == want
    k = scene_bag.scene_steps(log.steps, flat)[-2]
    log.drone_quat[k, 2, 1] += 1e-12     # the comparison sees one changed coordinate
    assert scene_bag.scene_messages(log, flat) != want
