"""The graph in real time (``timing: realtime``, docs/realtime.md): the simulator paced to
the wall clock, every node on its own trigger; a killed agent respawned mid-flight.

Short flights on one host, with the ground-truth bounds of the lockstep graph test for
their length; the 60 s figures of the issue are measured separately (docs/realtime.md),
never in a timed test. ``PAYLOAD_REALTIME_FACTOR`` (default 0.25) sets
``sim.realtime_factor``: it slows the clock, it loosens no bound (the radio deadline is
scaled with it). The default is a quarter of the wall clock because this project's 2-core
machines cannot keep the graph at 200 Hz: the seven node processes take about 11 ms of CPU
per 5 ms control step (``<bag>_run/summary.yaml``, docs/realtime.md "CPU per step"), so at
factor 1 the simulator falls behind, the radio goes stale and the flight is lost. On a
machine that can keep the pace, ``PAYLOAD_REALTIME_FACTOR=1`` flies these tests at the
wall clock.
"""
import os
import time

import numpy as np
import pytest

from payload_bringup import analyze, fly, graph, metrics, timing_report
from payload_common import params

pytestmark = [pytest.mark.ros, pytest.mark.graph]
FACTOR = float(os.environ.get('PAYLOAD_REALTIME_FACTOR', '0.25'))
KILL_GAP_PERIODS = 2.5   # the kill test's outage: a gap of more than this (below)


def _flat(**over):
    base = params.load_files([fly.default_params_file()], {})
    return params.load_files([fly.default_params_file()], {
        'timing': 'realtime', 'sim.realtime_factor': FACTOR,
        'radio.deadline_s': base['radio.deadline_s'] / FACTOR, **over})


def _counters(summary: dict) -> dict:
    return summary['counters']


def _outage_of(bag, flat) -> str:
    """The outage row of a failed kill flight (what to look at first), from its bag."""
    try:
        series, info = analyze.load_series(bag)
        outs = timing_report.outages(info['timing']['cmd_stamps_s'], float(series.t[-1]),
                                     min_gap_s=KILL_GAP_PERIODS / flat['rate_hz'])
    except Exception as exc:  # a diagnostic only: the bag of a lost flight may be short
        return f'(no outage: {type(exc).__name__}: {exc})'
    try:
        rows = timing_report.outage_rows(series, outs, flat['formation.r_x'],
                                         flat['formation.r_y'])
    except Exception as exc:
        return f'outages: {outs} (no recovery row: {type(exc).__name__}: {exc})'
    return f'outages: {rows}'


def test_realtime_flight_keeps_its_pace_and_meets_the_bounds(ros_domain_id, tmp_path):
    """14 s of the paper scenario (tracking) in real time: the flight takes its sim time in
    wall time (the simulator never waits, so never less), the ground truth meets the
    lockstep graph test's bounds for t >= 10 s, every node reports its timing in the bag,
    and the agents flew on fresh or extrapolated radio samples, never the hold."""
    flat = _flat(duration_s=14.0, controller='tracking', seed=3)
    bag = tmp_path / 'bag'
    t0 = time.monotonic()
    assert graph.fly(flat, [], {}, bag, progress=False) == 0
    assert time.monotonic() - t0 >= 14.0 / FACTOR  # paced, not faster than its clock
    series, info = analyze.load_series(bag)
    assert info['topics']['/sim/payload/odom'] == 2801
    # the steps of every ground-truth topic: all but the payload samples the controller
    # skipped (and so has no /payload/reference for) when it fell behind (onboard queue of
    # 2, docs/realtime.md); it counts them
    skipped = info['timing']['summaries']['/payload_controller']['counters']['samples_skipped']
    assert info['n_steps'] == 2801 - skipped
    m = metrics.compute_metrics(series, r_x=flat['formation.r_x'], r_y=flat['formation.r_y'],
                                t_from=10.0)
    assert m.pos_err_max <= 0.06
    assert max(m.euler_max_abs) <= 0.02
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.05
    s = info['timing']['summaries']
    agents = [f'/drone_{i}/drone_agent' for i in range(1, 5)]
    assert set(s) == {'/payload_sim', '/payload_controller', *agents}
    assert s['/payload_sim']['timing'] == 'realtime' and s['/payload_sim']['samples'] == 2801
    period_ms = 1e3 / flat['rate_hz']
    for name in agents:
        c = _counters(s[name])
        assert c['fallback_hold'] == 0 and c['fallback_none'] <= 5, (name, c)
        assert c['fallback_fresh'] + c['fallback_extrapolated'] >= s[name]['samples'] - 5
        assert s[name]['ages_ms']['radio'][0] <= 2 * period_ms, s[name]
    st = info['timing']['status']
    assert st['level_events'] == [0, 0, 0, 0], st
    assert len(info['timing']['status_series']['t']) >= 2800 // flat['sim.clock_period_steps']


def test_killed_agent_is_respawned_and_the_formation_recovers(ros_domain_id, tmp_path,
                                                              capfd):
    """--kill 3@20 in real time (the issue's kill time): agent 3 is SIGKILLed, the graph
    respawns it from its warm standby, the drone's own flight controller flies it meanwhile,
    the restarted agent joins mid-flight from its initial states (its first own-weight
    estimate from the drone's attitude, agent_control step 8) and the formation error of
    drones 3-4 is back under 5 cm within 10 s of its first command; the flight goes on to
    the end and exits 0. Not at 6 s, in the trajectory's early manoeuvre: there one of
    eight graph flights with the take-over was lost (a CI run, the respawn 0.215 s of sim
    time there against 0.04-0.06 s in the others), though in process none of 90 restarts
    is (tests/test_agent_outages.py, docs/realtime.md)."""
    flat = _flat(duration_s=28.0, controller='tracking', seed=4)
    bag = tmp_path / 'bag'
    rc = graph.fly(flat, [], {}, bag, progress=False, kills=[(3, 20.0)])
    err = capfd.readouterr().err
    assert rc == 0, f'{err}\n{_outage_of(bag, flat)}'
    assert 'SIGKILL to drone_3' in err and 'respawning it (1/3)' in err, err
    assert (tmp_path / 'bag_run' / 'logs' / 'drone_3.1.log').is_file()
    series, info = analyze.load_series(bag)
    timing = info['timing']
    # At factor 0.25 the respawn's wall time is a quarter in sim time: 25 ms measured with
    # SCHED_FIFO, under the report's OUTAGE_MIN_S; a live agent's largest gap here is one
    # period, so more than 2.5 periods is an outage.
    outs = timing_report.outages(timing['cmd_stamps_s'], float(series.t[-1]),
                                 min_gap_s=KILL_GAP_PERIODS / flat['rate_hz'])
    assert [o['drone'] for o in outs] == [3], outs
    o = outs[0]
    assert 19.9 <= o['last_s'] <= 20.5 and o['first_s'] is not None, o
    rows = timing_report.outage_rows(series, outs, flat['formation.r_x'], flat['formation.r_y'])
    assert rows[0]['recovery_after_s'] is not None and rows[0]['recovery_after_s'] <= 10.0, rows
    st = timing['status']
    assert st['level_events'][:2] == [0, 0] and st['level_events'][3] == 0, st
    assert np.isfinite(series.pos_world).all()
