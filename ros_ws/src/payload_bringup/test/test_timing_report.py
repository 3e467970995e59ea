"""Tests of the report's timing section (payload_bringup.timing_report), synthetic data."""
from types import SimpleNamespace

import numpy as np
from payload_bringup import metrics
from payload_bringup import timing_report as tr
import pytest


def _series(t, e34):
    """Drones 3-4 apart by 3 m + e34 along y_B, drones 1-2 exactly 3 m along x_B."""
    n = t.size
    p = np.zeros((n, 4, 3))
    p[:, 0, 0], p[:, 1, 0] = 1.5, -1.5
    p[:, 2, 1], p[:, 3, 1] = 1.5 + e34, -1.5
    return metrics.FlightSeries(t=t, pos_world=np.zeros((n, 3)),
                                att_payload=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
                                pos_ref_world=np.zeros((n, 3)), pos_drone_world=p)


def test_outages_from_command_gaps():
    t = np.arange(0.0, 30.0, 0.005)
    stamps = {1: t, 3: np.concatenate([t[t < 20.0], t[t >= 23.0]]), 4: t[t < 25.0]}
    outs = tr.outages(stamps, t_end_s=30.0)
    assert len(outs) == 2
    assert outs[0]['drone'] == 3 and outs[0]['last_s'] == pytest.approx(19.995)
    assert outs[0]['first_s'] == pytest.approx(23.0) and outs[0]['gap_s'] == pytest.approx(3.005)
    assert outs[1]['drone'] == 4 and outs[1]['first_s'] is None


def test_recovery_time_is_when_the_error_stays_below_the_bound():
    t = np.arange(0.0, 10.0, 0.5)
    err = np.array([0.0] * 4 + [0.2, 0.3, 0.1, 0.04, 0.06, 0.04] + [0.01] * 10)
    assert tr.recovery_time(t, err, 2.5) == pytest.approx(4.5)
    assert tr.recovery_time(t, err, 5.0) == pytest.approx(5.0)
    assert tr.recovery_time(t, np.full(t.size, 0.1), 0.0) is None
    assert tr.recovery_time(t, err, 11.0) is None


def test_outage_rows_and_markdown():
    t = np.arange(0.0, 40.0, 0.01)
    e34 = np.where((t > 20.0) & (t < 28.0), 0.12 * np.sin(np.pi * (t - 20.0) / 8.0), 0.0)
    series = _series(t, e34)
    outs = [{'drone': 3, 'last_s': 20.0, 'first_s': 22.5, 'gap_s': 2.5}]
    rows = tr.outage_rows(series, outs, 3.0, 3.0)
    assert rows[0]['peak_m'] == pytest.approx(0.12, abs=1e-4)
    # sin > 0.05/0.12 until t = 28 - 8 asin(5/12)/pi
    expected = 28.0 - 8.0 * np.arcsin(0.05 / 0.12) / np.pi
    assert rows[0]['recovered_s'] == pytest.approx(expected, abs=0.011)
    assert rows[0]['recovery_after_s'] == pytest.approx(expected - 22.5, abs=0.011)
    msg = SimpleNamespace(node='/drone_3/drone_agent', timing='realtime', samples=100,
                          latency_median_ms=0.5, latency_p99_ms=1.5, latency_max_ms=3.0,
                          input_names=['radio'], input_age_median_ms=[5.0],
                          input_age_p99_ms=[10.0], input_age_max_ms=[300.0],
                          counter_names=['radio_lost', 'fallback_hold'],
                          counter_values=[4, 2])
    summaries = tr.node_summaries({'/drone_3/drone_agent/timing': [msg]})
    s = summaries['/drone_3/drone_agent']
    assert s['latency_ms'] == (0.5, 1.5, 3.0) and s['counters']['radio_lost'] == 4
    lines = '\n'.join(tr.markdown(summaries, None, rows))
    assert '| /drone_3/drone_agent | realtime | 100 | 0.500 / 1.500 / 3.000 |' in lines
    assert 'radio 5.00 / 10.00 / 300.00' in lines and 'radio_lost 4' in lines
    assert 'agent 3 silent from t = 20.00 s' in lines and 'peak formation error 12.0 cm' in lines


def test_outage_figure(tmp_path):
    t = np.arange(0.0, 10.0, 0.01)
    series = _series(t, np.zeros(t.size))
    rows = tr.outage_rows(series, [{'drone': 3, 'last_s': 2.0, 'first_s': 4.0,
                                    'gap_s': 2.0}], 3.0, 3.0)
    status = {'t': t, 'age': np.zeros((t.size, 4)), 'mode': np.zeros((t.size, 4))}
    path = tr.outage_figure(series, status, rows, 3.0, 3.0, tmp_path)
    assert path.is_file() and path.stat().st_size > 1000
    assert tr.outage_figure(series, status, [], 3.0, 3.0, tmp_path) is None


def test_from_bag_and_section_read_the_timing_topics(tmp_path):
    """NodeTiming and CommandStatus as serialized CDR (as the recorder stores them) -> the
    report's timing section, with the outage of drone 3 and its figure."""
    from payload_bringup import bagio
    store = bagio.typestore()
    t = store.types
    stamp = t['builtin_interfaces/msg/Time']
    header = t['std_msgs/msg/Header']

    def timing(node, lat):
        return store.serialize_cdr(t[tr.NODE_TIMING_TYPE](
            header=header(stamp=stamp(sec=5, nanosec=0), frame_id=''), node=node,
            timing='realtime', samples=100, latency_median_ms=lat, latency_p99_ms=2 * lat,
            latency_max_ms=3 * lat, input_names=['radio'],
            input_age_median_ms=np.array([5.0]), input_age_p99_ms=np.array([10.0]),
            input_age_max_ms=np.array([200.0]), counter_names=['radio_lost'],
            counter_values=np.array([7], dtype=np.uint64)), tr.NODE_TIMING_TYPE)

    def status(sec, mode3):
        u4 = np.array([0, 0, 3, 0], dtype=np.uint64)
        return store.serialize_cdr(t[tr.COMMAND_STATUS_TYPE](
            header=header(stamp=stamp(sec=sec, nanosec=0), frame_id=''), step=200 * sec,
            command_age=np.array([0.0, 0.0, 0.6 * mode3, 0.0]),
            mode=np.array([0, 0, mode3, 0], dtype=np.uint8), hold_ticks=u4, level_ticks=u4,
            hold_events=u4, level_events=u4, late_ticks=4), tr.COMMAND_STATUS_TYPE)

    raw = {'/drone_3/drone_agent/timing': (tr.NODE_TIMING_TYPE,
                                           [timing('/drone_3/drone_agent', 9.0),
                                            timing('/drone_3/drone_agent', 0.5)]),
           '/payload_sim/timing': (tr.NODE_TIMING_TYPE, [timing('/payload_sim', 0.2)]),
           tr.STATUS_TOPIC: (tr.COMMAND_STATUS_TYPE, [status(1, 0), status(2, 2)])}
    ts = np.arange(0.0, 10.0, 0.005)
    cmd = {i: np.round(ts * 1e9).astype(np.int64) for i in (1, 2, 4)}
    cmd[3] = cmd[1][(ts < 3.0) | (ts >= 4.0)]
    timing_data = tr.from_bag(raw, store, cmd)
    s = timing_data['summaries']
    assert set(s) == {'/drone_3/drone_agent', '/payload_sim'}
    assert s['/drone_3/drone_agent']['latency_ms'] == (0.5, 1.0, 1.5)   # the last message
    assert s['/drone_3/drone_agent']['counters'] == {'radio_lost': 7}
    assert timing_data['status']['late_ticks'] == 4
    assert timing_data['status']['level_events'] == [0, 0, 3, 0]
    np.testing.assert_array_equal(timing_data['status_series']['mode'][:, 2], [0, 2])
    series = _series(ts, np.where((ts > 3.0) & (ts < 5.0), 0.2, 0.01))
    lines, fig = tr.section(series, timing_data, 3.0, 3.0, tmp_path)
    text = '\n'.join(lines)
    assert '## Timing' in text and '| /payload_sim | realtime |' in text
    assert 'outage: agent 3 silent from t = 3.00 s' in text and 'late simulator ticks 4' in text
    assert fig is not None and fig.is_file()
    assert tr.section(series, {'summaries': {}}, 3.0, 3.0) == ([], None)
