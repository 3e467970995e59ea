"""Tests of the analysis (bag -> series, metrics, gaps, truncation), the report and its CLI."""
import dataclasses
import shutil

import numpy as np
from payload_bringup import analyze, bagio, bagwrite, fly, metrics, report
from payload_common import params, wire
import pytest
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
import synthetic_flight

N = 400


@pytest.fixture(scope='module')
def flat():
    values = params.defaults()
    # non-default geometry and targets: they must come from /sim/params, not the defaults
    values.update({'link.length': 2.5, 'payload.joint_offset_x': 0.8,
                   'formation.r_x': 2.9, 'formation.r_y': 3.2, 'seed': 7})
    return values


@pytest.fixture(scope='module')
def log(flat):
    return synthetic_flight.synthetic_log(N, flat=flat)


@pytest.fixture(scope='module')
def bag(tmp_path_factory, log, flat):
    path = tmp_path_factory.mktemp('bags') / 'flight'
    bagwrite.write_flight(path, log, flat)
    return path


def log_series(log) -> metrics.FlightSeries:
    return metrics.FlightSeries(
        t=log.t, pos_world=log.pos, att_payload=log.quat, pos_ref_world=log.ref_pos,
        pos_drone_world=log.drone_pos, q1_world=log.q[:, 0], q1_est_world=log.q_hat[:, 0],
        q1_des_world=log.q_des[:, 0], dq1_world=log.dq[:, 0], dq1_est_world=log.dq_hat[:, 0],
        thrust=log.thrust, torque_body=log.torque_body)


def copy_bag(src, dst, drop=(), keep_steps=None):
    """Copy a bag with rosbags, leaving out topics (and steps after keep_steps)."""
    store = bagio.typestore()
    with Reader(src) as reader, Writer(dst, version=9,
                                       storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
                 for c in reader.connections if c.topic not in drop}
        for conn, ts, data in reader.messages():
            if conn.id in conns and (keep_steps is None or ts < keep_steps * 5_000_000):
                writer.write(conns[conn.id], ts, data)


def assert_series_close(got, want, atol=1e-12):
    for f in dataclasses.fields(want):
        w = getattr(want, f.name)
        g = getattr(got, f.name)
        if w is None:
            assert g is None, f.name
            continue
        np.testing.assert_allclose(g, w, rtol=0, atol=atol, err_msg=f.name)


def test_load_series_gives_back_the_log(bag, log, flat):
    series, info = analyze.load_series(bag)
    assert info['reader'] == 'rosbag2' and info['warnings'] == []
    assert info['params_from_bag'] and info['params'] == flat
    assert info['n_steps'] == N
    assert_series_close(series, log_series(log))
    np.testing.assert_array_equal(series.t, log.t_ns[:N] * 1e-9)


def test_metrics_from_bag_equal_metrics_from_log(bag, log, flat, tmp_path, capsys):
    t_from = analyze.settled_from(log.t)
    assert t_from == pytest.approx(0.5 * log.t[-1])          # a 2 s flight: half of it
    want = metrics.compute_metrics(log_series(log), r_x=flat['formation.r_x'],
                                   r_y=flat['formation.r_y'], t_from=t_from)
    got = report.report(bag, figures=True, out_dir=tmp_path / 'rep')
    assert want.startup_sag is not None and want.yaw_overshoot is None   # reference.yaw = 0
    for f in dataclasses.fields(want):
        if getattr(want, f.name) is None:
            assert getattr(got, f.name) is None, f.name
            continue
        np.testing.assert_allclose(getattr(got, f.name), getattr(want, f.name), rtol=1e-12,
                                   atol=1e-14, err_msg=f.name)
    out = capsys.readouterr().out
    assert 'payload position error RMS' in out and 'settled window t >= ' in out
    text = (tmp_path / 'rep' / 'report.md').read_text()
    assert '| payload position error RMS |' in text
    assert 'controller: tracking, seed: 7' in text and 'link length 2.5 m' in text
    assert 'half the flight' in text
    for name in ('fig04_payload_position.png', 'fig06_q1.png', 'fig10_rel_pos_34.png',
                 'thrust.png'):
        assert (tmp_path / 'rep' / name).stat().st_size > 1000
        assert f'({name})' in text
    # the flight in 3D (payload_bringup.animation), shown in the report: an animated GIF of
    # GIF_FRAMES frames that are not all alike, small, and the overview figure
    from PIL import Image, ImageChops
    from payload_bringup import animation
    gif = tmp_path / 'rep' / 'flight.gif'
    assert '![flight](flight.gif)' in text and '![overview3d](overview3d.png)' in text
    assert 10_000 < gif.stat().st_size < 3_000_000
    with Image.open(gif) as im:
        assert im.format == 'GIF' and im.n_frames == animation.GIF_FRAMES
        assert im.size == animation.GIF_SIZE_PX
        first = im.convert('RGB')
        im.seek(im.n_frames - 1)
        assert ImageChops.difference(first, im.convert('RGB')).getbbox() is not None
    assert (tmp_path / 'rep' / 'overview3d.png').stat().st_size > 10_000


def test_default_report_dir_is_beside_the_bag(bag):
    assert report.report_dir(bag) == bag.parent / 'flight_report'
    assert report.report_dir(bag / 'flight.mcap') == bag / 'flight_report'


def test_missing_drone_3_odometry(bag, log, flat, tmp_path, capsys):
    dst = tmp_path / 'no_d3'
    copy_bag(bag, dst, drop=('/sim/drone_3/odom',))
    series, info = analyze.load_series(dst)
    assert any('no /sim/drone_3/odom: formation metrics of drones 3-4' in w
               for w in info['warnings'])
    assert np.isnan(series.pos_drone_world[:, 2]).all()
    np.testing.assert_allclose(series.q1_world, log.q[:, 0], rtol=0, atol=1e-12)
    m = report.report(dst, figures=False)
    assert m.formation_err_y_max is None
    full = report.report(bag, figures=False)
    for name in ('pos_err_rms', 'formation_err_x_max', 'q1_err_rms', 'thrust_max',
                 'euler_max_abs'):
        assert getattr(m, name) == getattr(full, name), name
    err = capsys.readouterr().err
    assert 'no /sim/drone_3/odom: formation metrics of drones 3-4' in err
    assert 'n/a' in (dst.parent / 'no_d3_report' / 'report.md').read_text()


def test_missing_commands_and_reference(bag, tmp_path):
    dst = tmp_path / 'few'
    copy_bag(bag, dst, drop=('/drone_2/cmd', '/payload/reference', '/sim/params'))
    m = report.report(dst, figures=False)
    assert m is not None
    assert m.thrust_max is None and m.pos_err_rms is None
    assert m.q1_err_rms is not None and m.formation_err_x_max is not None
    _series, info = analyze.load_series(dst)
    text = ' | '.join(info['warnings'])
    assert 'no /drone_2/cmd' in text and 'no /payload/reference' in text
    assert 'no /sim/params' in text


def test_commands_missing_on_some_steps(bag, log, flat, tmp_path):
    """A command topic that ends early: metrics over the steps that have all commands."""
    store = bagio.typestore()
    dst = tmp_path / 'gaps'
    with Reader(bag) as reader, Writer(dst, version=9,
                                       storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
                 for c in reader.connections}
        for conn, ts, data in reader.messages():
            if conn.topic == '/drone_4/cmd' and ts >= 300 * 5_000_000:
                continue
            writer.write(conns[conn.id], ts, data)
    series, info = analyze.load_series(dst)
    assert info['n_steps'] == N and np.isnan(series.thrust[300:, 3]).all()
    assert any('thrust: present on 300 of 400 steps' in w for w in info['warnings'])
    m = analyze.flight_metrics(series, info)
    t_from = analyze.settled_from(log.t)
    sel = np.arange(N) < 300
    sub = metrics.FlightSeries(
        t=log.t[sel], pos_world=log.pos[sel], att_payload=log.quat[sel],
        pos_ref_world=log.ref_pos[sel], pos_drone_world=log.drone_pos[sel],
        thrust=log.thrust[sel], torque_body=log.torque_body[sel])
    want = metrics.compute_metrics(sub, flat['formation.r_x'], flat['formation.r_y'], t_from)
    assert m.thrust_max == want.thrust_max and m.torque_abs_max_settled == pytest.approx(
        want.torque_abs_max_settled, rel=1e-15)


def test_truncated_bag_is_read_up_to_the_last_complete_chunk(bag, log, tmp_path, capsys):
    dst = tmp_path / 'killed'
    dst.mkdir()
    data = (bag / 'flight.mcap').read_bytes()
    # 60 % of the bytes: the steps (the scene of the whole flight follows them, bagwrite)
    (dst / 'killed.mcap').write_bytes(data[:int(0.6 * len(data))])
    assert not (dst / 'metadata.yaml').exists()
    with pytest.raises(Exception):
        Reader(dst).open()
    series, info = analyze.load_series(dst)
    assert info['reader'] == 'mcap-stream'
    rec = info['recovery'][0]
    assert not rec['complete'] and rec['chunks'] >= 1
    n = info['n_steps']
    assert 0 < n < 0.75 * N
    # the complete chunks hold whole steps: every recovered step equals the log
    np.testing.assert_allclose(series.pos_world, log.pos[:n], rtol=0, atol=0)
    np.testing.assert_allclose(series.q1_world, log.q[:n, 0], rtol=0, atol=1e-12)
    assert any(w.startswith('truncated bag') and 'complete chunks' in w
               for w in info['warnings'])
    assert fly.analyze_main([str(dst), '--no-figures']) == 0
    assert 'truncated bag' in (tmp_path / 'killed_report' / 'report.md').read_text()
    assert 'recovered' in capsys.readouterr().err


def test_complete_mcap_file_without_metadata(bag, log, tmp_path):
    dst = tmp_path / 'nometa'
    dst.mkdir()
    shutil.copy(bag / 'flight.mcap', dst / 'nometa.mcap')
    series, info = analyze.load_series(dst)
    assert info['reader'] == 'mcap-stream' and info['recovery'][0]['complete']
    assert not any(w.startswith('truncated') for w in info['warnings'])
    assert_series_close(series, log_series(log))


def test_cli_exit_codes(bag, tmp_path, capsys):
    empty = tmp_path / 'empty'
    empty.mkdir()
    assert fly.analyze_main([str(empty)]) == 1
    assert 'not a rosbag2 MCAP bag' in capsys.readouterr().err
    garbage = tmp_path / 'garbage'
    garbage.mkdir()
    (garbage / 'garbage.mcap').write_bytes(np.random.default_rng(0).bytes(5000))
    assert fly.analyze_main([str(garbage)]) == 1
    assert 'analyze: error:' in capsys.readouterr().err
    (garbage / 'metadata.yaml').write_text('not: [a, rosbag2')
    assert fly.analyze_main([str(garbage), '--no-figures']) == 1
    no_truth = tmp_path / 'no_truth'
    copy_bag(bag, no_truth, drop=('/sim/payload/odom',))
    assert fly.analyze_main([str(no_truth), '--no-figures']) == 1
    assert 'no /sim/payload/odom' in capsys.readouterr().err
    assert fly.analyze_main([str(tmp_path / 'does_not_exist')]) == 2
    assert fly.analyze_main([]) == 2
    assert fly.analyze_main([str(bag), '--bogus']) == 2
    assert fly.analyze_main(['--help']) == 0
    out = tmp_path / 'out'
    assert fly.analyze_main([str(bag), '--no-figures', '--out', str(out)]) == 0
    assert (out / 'report.md').is_file() and not list(out.glob('*.png'))


def test_fly_analyze_subcommand(bag, tmp_path, capsys):
    assert fly.main(['analyze', str(bag), '--no-figures', '--out', str(tmp_path)]) == 0
    assert (tmp_path / 'report.md').is_file()
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        fly.main(['analyze', '--help'])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith('usage: fly analyze [-h]')
    with pytest.raises(SystemExit) as exc:
        fly.main(['--help'])
    assert 'analyze' in capsys.readouterr().out
    assert fly.main(['analyze', str(tmp_path / 'nothing_here')]) == 2


def test_inprocess_flight_round_trip(tmp_path):
    """A real (short) in-process flight: the bag's true q_1 equals the simulator's."""
    from payload_bringup import inprocess
    flat = params.defaults()
    flat['duration_s'] = 1.0
    log = inprocess.run(flat, max_steps=100)
    assert log.steps == 101 and not log.failure
    bagwrite.write_flight(tmp_path / 'bag', log, flat)
    series, info = analyze.load_series(tmp_path / 'bag')
    assert info['warnings'] == []
    np.testing.assert_allclose(series.q1_world, log.q[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(series.dq1_world, log.dq[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(series.thrust, log.thrust)


@pytest.mark.ros
def test_bag_of_rclpy_serialized_messages(tmp_path, log, flat):
    """A recorder-style bag (bytes from rclpy's serializer) decodes through the fast path."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from payload_msgs.msg import DroneCommand
    from rclpy.serialization import serialize_message
    store = bagio.typestore()
    path = tmp_path / 'rclpy_bag'
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        c_odom = writer.add_connection('/sim/payload/odom', 'nav_msgs/msg/Odometry',
                                       typestore=store)
        c_ref = writer.add_connection('/payload/reference', 'geometry_msgs/msg/PoseStamped',
                                      typestore=store)
        c_cmd = writer.add_connection('/drone_1/cmd', 'payload_msgs/msg/DroneCommand',
                                      typestore=store)
        for k in range(50):
            t_ns = int(log.t_ns[k])
            o = Odometry()
            o.header.stamp.sec, o.header.stamp.nanosec = divmod(t_ns, 10 ** 9)
            o.header.frame_id, o.child_frame_id = 'world_ned', 'payload_frd'
            p = o.pose.pose
            p.position.x, p.position.y, p.position.z = (float(v) for v in log.pos[k])
            (p.orientation.x, p.orientation.y, p.orientation.z,
             p.orientation.w) = (float(v) for v in log.quat[k])
            writer.write(c_odom, t_ns, serialize_message(o))
            r = PoseStamped()
            r.header = o.header
            r.pose.position.x, r.pose.position.y, r.pose.position.z = (
                float(v) for v in log.ref_pos[k])
            r.pose.orientation.w = 1.0
            writer.write(c_ref, t_ns, serialize_message(r))
            c = DroneCommand()
            c.header.stamp = o.header.stamp
            c.header.frame_id = 'drone_1/base_link_frd'
            c.step, c.drone_index, c.thrust = k, 1, float(log.thrust[k, 0])
            c.q_hat_world.x, c.q_hat_world.y, c.q_hat_world.z = (
                float(v) for v in log.q_hat[k, 0])
            writer.write(c_cmd, t_ns, serialize_message(c))
    # the wire codec's array path itself (not the rosbags fallback) reads rclpy's bytes
    dec = wire.ODOMETRY.decode_array([serialize_message(o)])
    np.testing.assert_array_equal(dec['position'][0], log.pos[49])
    series, info = analyze.load_series(path)
    np.testing.assert_array_equal(series.pos_world, log.pos[:50])
    np.testing.assert_array_equal(series.att_payload, log.quat[:50])
    np.testing.assert_array_equal(series.pos_ref_world, log.ref_pos[:50])
    np.testing.assert_array_equal(series.q1_est_world, log.q_hat[:50, 0])
    np.testing.assert_array_equal(series.thrust[:, 0], log.thrust[:50, 0])
    assert any('no /sim/drone_3/odom' in w for w in info['warnings'])
