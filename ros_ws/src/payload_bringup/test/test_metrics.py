"""Tests of payload_bringup.metrics on synthetic series with known answers."""
import numpy as np
from payload_bringup import metrics
from payload_common import so3
import pytest


def synthetic(n=2001, t_end=20.0):
    """Payload yawed by a constant angle, known errors in every channel."""
    t = np.linspace(0.0, t_end, n)
    ref = np.stack([1.2 * np.sin(0.2 * np.pi * t), 4.2 * np.cos(0.1 * np.pi * t),
                    np.full(n, -0.5)], axis=1)
    pos = ref.copy()
    # error: 0.3 m in x before 10 s, then a +-0.02 m square wave in y (RMS = max = 0.02)
    pos[t < 10.0, 0] += 0.3
    sq = 0.02 * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    pos[t >= 10.0, 1] += sq[t >= 10.0]
    yaw = 0.5
    roll = np.where(t < 10.0, 0.2, 0.01 * np.sin(t))   # big roll only in the transient
    rot = np.stack([so3.euler_zyx_to_rot([r, 0.0, yaw]) for r in roll])
    quat = np.stack([so3.rot_to_quat(r) for r in rot])
    # drones: in payload frame, 1-2 are 3.1 m apart on x, 3-4 are 2.95 m apart on y
    sep_x = np.where(t >= 10.0, 3.1, 2.0)
    p_b = np.zeros((n, 4, 3))
    p_b[:, 0, 0] = sep_x / 2
    p_b[:, 1, 0] = -sep_x / 2
    p_b[:, 2, 1] = 2.95 / 2
    p_b[:, 3, 1] = -2.95 / 2
    p_b[:, :, 2] = -1.9
    drones = pos[:, None, :] + np.einsum('nij,nkj->nki', rot, p_b)
    q1 = np.tile([-0.25, 0.0, np.sqrt(1 - 0.0625)], (n, 1))
    q1_est = q1 + np.array([0.0, 0.0, 0.01])            # |error| = 0.01 everywhere
    dq1 = np.zeros((n, 3))
    dq1_est = dq1 + np.array([0.03, 0.04, 0.0])         # |error| = 0.05
    thrust = np.tile([20.0, 21.0, 22.0, 23.0], (n, 1))
    thrust[0, 2] = 80.0                                  # start-up spike
    torque = np.zeros((n, 4, 3))
    torque[0, 1, 2] = -12.0
    torque[t >= 10.0, 3, 0] = 0.5
    return dict(t=t, pos_world=pos, att_payload=quat, pos_ref_world=ref,
                pos_drone_world=drones, q1_world=q1, q1_est_world=q1_est, dq1_world=dq1,
                dq1_est_world=dq1_est, thrust=thrust, torque_body=torque), rot


def test_known_answers():
    data, _rot = synthetic()
    m = metrics.compute_metrics(data, r_x=3.0, r_y=3.0, t_from=10.0)
    assert m.n_samples == 1001
    assert m.pos_err_rms == pytest.approx(0.02, rel=1e-12)
    assert m.pos_err_max == pytest.approx(0.02, rel=1e-12)
    np.testing.assert_allclose(m.pos_err_rms_axis, [0.0, 0.02, 0.0], atol=1e-12)
    assert m.euler_max_abs[0] == pytest.approx(0.01, abs=1e-6)
    assert m.euler_max_abs[1] == pytest.approx(0.0, abs=1e-12)
    assert m.euler_max_abs[2] == pytest.approx(0.5, abs=1e-12)
    assert m.euler_max_abs_all[0] == pytest.approx(0.2, abs=1e-12)
    assert m.formation_err_x_max == pytest.approx(0.1, abs=1e-12)
    assert m.formation_err_y_max == pytest.approx(0.05, abs=1e-12)
    assert m.q1_err_rms == pytest.approx(0.01, rel=1e-12)
    assert m.dq1_err_rms == pytest.approx(0.05, rel=1e-12)
    assert (m.thrust_min, m.thrust_max) == (20.0, 80.0)
    assert m.torque_abs_max == 12.0
    assert m.torque_abs_max_settled == 0.5
    assert m.startup_sag == pytest.approx(0.3, rel=1e-12)    # the 0.3 m before 10 s
    assert m.yaw_overshoot is None and m.yaw_settling_time is None
    # closest pair: 1-3 (and 1-4, 2-3, 2-4): before 10 s sqrt(1^2 + 1.475^2), after
    # sqrt(1.55^2 + 1.475^2); 1-2 (2 m, then 3.1 m) and 3-4 (2.95 m) are farther
    assert m.drone_distance_min == pytest.approx(np.hypot(1.0, 1.475), rel=1e-12)
    assert m.drone_distance_min_settled == pytest.approx(np.hypot(1.55, 1.475), rel=1e-12)


def test_yaw_response_overshoot_and_settling():
    """A yaw that rises to 0.33 rad (10 % past 0.3) and is within 0.03 rad from 4 s on."""
    t = np.linspace(0.0, 10.0, 1001)
    yaw = np.where(t < 2.0, 0.15 * t, 0.3 + 0.03 * np.exp(-(t - 2.0)) * np.cos(2.0 * (t - 2)))
    yaw[(t > 3.0) & (t < 4.0)] = 0.25                 # 0.05 off: not settled before 4 s
    over, settle = metrics.yaw_response(t, yaw, 0.3)
    assert over == pytest.approx(0.1, rel=1e-9)
    assert settle == pytest.approx(4.0, abs=1e-9)
    over, settle = metrics.yaw_response(t, -yaw, -0.3)   # sign of the set point
    assert over == pytest.approx(0.1, rel=1e-9) and settle == pytest.approx(4.0, abs=1e-9)
    assert metrics.yaw_response(t, 0.2 * np.ones_like(t), 0.3) == (0.0, None)
    with pytest.raises(ValueError, match='nonzero'):
        metrics.yaw_response(t, yaw, 0.0)


def test_yaw_metrics_in_compute_metrics():
    data, _rot = synthetic()                  # constant yaw 0.5
    m = metrics.compute_metrics(data, t_from=10.0, yaw_set=0.48)
    assert m.yaw_overshoot == pytest.approx(0.02 / 0.48, rel=1e-6)
    assert m.yaw_settling_time == 0.0


def test_actuator_metrics_time_saturated_and_max_commanded_vs_applied():
    n = 401
    t = np.arange(n) * 0.005
    thrust_cmd = np.full((n, 4), 20.0)
    thrust_cmd[10, 2] = 60.0
    thrust_app = np.minimum(thrust_cmd, 50.0)
    torque_cmd = np.zeros((n, 4, 3))
    torque_cmd[:40, 0, 0] = 9.0                       # 40 steps = 0.2 s of a roll cut
    torque_app = np.clip(torque_cmd, -7.0, 7.0)
    sat = np.zeros((n, 4, 4))
    sat[:40, 0, 1] = 1.0
    sat[10, 2, 0] = 1.0
    sat[11, 3, 3] = np.nan                            # no applied value: not saturated
    fig = metrics.actuator_metrics(t, thrust_cmd, torque_cmd, thrust_app, torque_app, sat)
    expect = np.zeros((4, 4))
    expect[0, 1], expect[2, 0] = 0.2, 0.005
    np.testing.assert_allclose(fig['saturated_s'], expect, atol=1e-12)
    assert fig['cmd_max'][0, 1] == 9.0 and fig['applied_max'][0, 1] == 7.0
    assert fig['cmd_max'][2, 0] == 60.0 and fig['applied_max'][2, 0] == 50.0
    table = metrics.actuator_table(fig)
    assert '| 1 | roll | 0.200 | 9 N m | 7 N m |' in table
    assert len(table.splitlines()) == 2 + 16


def test_drone_distance_min_takes_every_pair():
    p = np.zeros((3, 4, 3))
    p[:, :, 0] = [0.0, 10.0, 20.0, 30.0]
    p[1, 3] = [20.0, 0.5, 0.0]       # drones 3-4 (indices 2, 3) 0.5 m apart at sample 1
    p[2, 1] = [0.0, 0.0, -0.3]       # drones 1-2 0.3 m apart at sample 2 (vertical)
    np.testing.assert_allclose(metrics.drone_distance_min(p), [10.0, 0.5, 0.3], atol=1e-12)


def test_rotation_matrix_input_and_frame_matters():
    data, rot = synthetic()
    m_q = metrics.compute_metrics(data)
    m_r = metrics.compute_metrics(dict(data, att_payload=rot))
    assert m_r.formation_err_x_max == pytest.approx(m_q.formation_err_x_max, abs=1e-12)
    assert m_r.euler_max_abs == pytest.approx(m_q.euler_max_abs, abs=1e-12)
    # ignoring the payload yaw would give a different (wrong) formation error
    wrong = metrics.compute_metrics(dict(data, att_payload=np.tile(np.eye(3), (2001, 1, 1))))
    assert abs(wrong.formation_err_x_max - m_q.formation_err_x_max) > 0.1


def test_optional_series_missing_and_formatting():
    data, _ = synthetic()
    for key in ('q1_world', 'q1_est_world', 'dq1_world', 'dq1_est_world', 'thrust',
                'torque_body'):
        data.pop(key)
    m = metrics.compute_metrics(metrics.FlightSeries(**data))
    assert m.q1_err_rms is None and m.thrust_max is None and m.torque_abs_max is None
    table = metrics.format_table(m)
    md = metrics.format_markdown(m)
    assert 'payload position error RMS' in table and 'n/a' in table
    assert md.startswith('| metric | value | unit |')
    assert md.count('\n') == len(metrics.UNITS) + 2
    assert '| m |' in md


def test_validation():
    data, _ = synthetic()
    with pytest.raises(ValueError, match='t_from'):
        metrics.compute_metrics(data, t_from=100.0)
    with pytest.raises(ValueError, match='pos_drone_world'):
        metrics.FlightSeries(**dict(data, pos_drone_world=np.zeros((2001, 3, 3))))
    with pytest.raises(ValueError, match='thrust'):
        metrics.FlightSeries(**dict(data, thrust=np.zeros((5, 4))))
    with pytest.raises(ValueError, match='increasing'):
        metrics.FlightSeries(**dict(data, t=data['t'][::-1]))


def test_write_figures(tmp_path):
    pytest.importorskip('matplotlib')
    from payload_bringup import plots
    data, _ = synthetic(n=401)
    data['q1_des_world'] = data['q1_world']
    paths = plots.write_figures(data, tmp_path, r_x=3.0, r_y=3.0)
    names = sorted(p.name for p in paths)
    assert len(names) == 8
    for p in paths:
        assert p.stat().st_size > 1000
        assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    for key in ('q1_world', 'dq1_world', 'torque_body', 'thrust'):
        data.pop(key)
    fewer = plots.write_figures(data, tmp_path / 'few')
    assert len(fewer) == 4


def test_markdown_rows_keep_three_columns():
    """Labels such as 'max |Euler|' must not split a Markdown table row."""
    t = np.linspace(0.0, 20.0, 401)
    series = metrics.FlightSeries(
        t=t, pos_world=np.zeros((t.size, 3)), att_payload=np.tile([0.0, 0.0, 0.0, 1.0],
                                                                  (t.size, 1)),
        pos_ref_world=np.zeros((t.size, 3)), pos_drone_world=np.zeros((t.size, 4, 3)))
    text = metrics.format_markdown(metrics.compute_metrics(series))
    for line in text.splitlines():
        assert line.replace('\\|', '').count('|') == 4, line


def test_a_figure_on_a_used_page_equals_it_on_a_new_one(tmp_path):
    """plots._Page is drawn again for each figure of its shape: nothing of the figures
    before (curves, limits, legend, labels, title) is left in the next one."""
    pytest.importorskip('matplotlib')
    from payload_bringup import plots
    from PIL import Image
    data, _ = synthetic(n=401)
    data['q1_des_world'] = data['q1_world']
    series = metrics.FlightSeries.from_mapping(data)
    paths = plots.write_figures(series, tmp_path / 'all', r_x=3.0, r_y=3.0)
    specs = plots.figures(series, r_x=3.0, r_y=3.0)
    assert [p.name for p in paths] == [name for name, _t, _r in specs]
    for name, title, rows in specs[1:]:
        alone = plots._Page(len(rows)).draw(tmp_path / name, series.t, title, rows)
        a = np.asarray(Image.open(alone))
        b = np.asarray(Image.open(tmp_path / 'all' / name))
        assert np.array_equal(a, b), name
    first = np.asarray(Image.open(tmp_path / 'all' / specs[0][0]))
    second = np.asarray(Image.open(tmp_path / 'all' / specs[1][0]))
    assert first.shape == second.shape and not np.array_equal(first, second)
