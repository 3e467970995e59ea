"""Timing section of the flight report: per node latency, input ages, losses, fallbacks;
the outage and recovery of a drone whose agent was killed (no ROS; reads decoded bag data).

Sources in the bag:

- ``/<node>/timing`` (payload_msgs/NodeTiming, cumulative, about once per second and once at
  the end): the last message of each node gives its trigger-to-publish latency (median,
  p99, max), the age of each input when used, and its counters (radio samples lost,
  deadline misses, late ticks, fallbacks);
- ``/sim/command_status`` (payload_msgs/CommandStatus): command age and flight-controller
  mode of each drone over time;
- ``/drone_<i>/cmd`` stamps: an agent's outage is a gap in its commands longer than
  :data:`OUTAGE_MIN_S`; its restart is the first command after the gap.

Recovery (docs/realtime.md): after the restarted agent's first command, the first time from
which the formation error of the drone's pair (1-2 along x_B for drones 1, 2; 3-4 along y_B
for drones 3, 4) stays below :data:`RECOVERED_M` to the end of the flight.
"""
from __future__ import annotations

import pathlib

import numpy as np

from payload_bringup.metrics import relative_positions_payload

# [s] a gap in an agent's commands longer than this is an outage: 6 periods at 200 Hz. A
# live agent commands on every onboard sample (its largest gap: one period in the kill
# flights at factor 0.25, 20 ms in a 60 s flight on separate hosts at factor 1,
# docs/realtime.md); a respawn with the warm standby is 35-60 ms of sim time at factor
# 0.25 with the default scheduling, 25 ms with SCHED_FIFO (below this threshold: the kill
# test passes its own, tests/test_realtime_graph.py), about 0.1-0.25 s at factor 1.
OUTAGE_MIN_S = 0.03
RECOVERED_M = 0.05      # [m] formation error below which the formation has recovered
STATUS_TOPIC = '/sim/command_status'


NODE_TIMING_TYPE = 'payload_msgs/msg/NodeTiming'
COMMAND_STATUS_TYPE = 'payload_msgs/msg/CommandStatus'


def from_bag(raw: dict, store, cmd_t_ns: dict) -> dict:
    """The timing data of a bag (``info['timing']`` of :func:`payload_bringup.analyze.
    load_series`).

    Parameters
    ----------
    raw : dict
        ``{topic: (msgtype, [serialized messages])}`` (payload_bringup.bagread).
    store
        The rosbags typestore (payload_bringup.bagio).
    cmd_t_ns : dict
        ``{drone index: (M,) int array of /drone_<i>/cmd stamps [ns]}``.

    Returns
    -------
    dict
        ``summaries`` (:func:`node_summaries` of the last ``~/timing`` of each node), ``status``
        (the last /sim/command_status as a dict of lists, or None), ``status_series`` (``t``
        [s], ``age`` (K, 4) [s], ``mode`` (K, 4), or None) and ``cmd_stamps_s``.
    """
    msgs = {t: [store.deserialize_cdr(datas[-1], NODE_TIMING_TYPE)]
            for t, (mtype, datas) in raw.items() if mtype == NODE_TIMING_TYPE and datas}
    out = {'summaries': node_summaries(msgs), 'status': None, 'status_series': None,
           'cmd_stamps_s': {i: np.sort(np.asarray(t, dtype=np.int64)) * 1e-9
                            for i, t in cmd_t_ns.items()}}
    mtype, datas = raw.get(STATUS_TOPIC, ('', []))
    if mtype == COMMAND_STATUS_TYPE and datas:
        st = [store.deserialize_cdr(d, COMMAND_STATUS_TYPE) for d in datas]
        last = st[-1]
        out['status'] = {n: [int(v) for v in getattr(last, n)] for n in (
            'hold_ticks', 'level_ticks', 'hold_events', 'level_events')}
        out['status']['late_ticks'] = int(last.late_ticks)
        out['status_series'] = {
            't': np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in st]),
            'age': np.array([np.asarray(m.command_age, dtype=float) for m in st]),
            'mode': np.array([np.asarray(m.mode, dtype=float) for m in st])}
    return out


def section(series, timing: dict, r_x: float, r_y: float, out_dir=None) -> tuple:
    """``(markdown lines, outage figure path or None)`` of the report's timing section
    (empty lines when the bag has no ``~/timing``: an in-process bag). ``out_dir``: where
    the figure goes (None: no figure)."""
    if not timing or not timing['summaries']:
        return [], None
    outs = outages(timing['cmd_stamps_s'], float(series.t[-1]))
    rows = outage_rows(series, outs, r_x, r_y)
    lines = markdown(timing['summaries'], timing['status'], rows)
    fig = None if out_dir is None else outage_figure(series, timing['status_series'], rows,
                                                     r_x, r_y, out_dir)
    return lines, fig


def timing_topic(node: str) -> str:
    """``~/timing`` of the node ``node`` (fully qualified name, leading slash optional)."""
    return '/' + node.strip('/') + '/timing'


def node_summaries(msgs: dict) -> dict:
    """``{node: summary}`` of the last NodeTiming message of each node.

    ``msgs``: ``{topic: [deserialised NodeTiming messages]}`` (any object with the fields).
    """
    out = {}
    for _topic, items in sorted(msgs.items()):
        if not items:
            continue
        m = items[-1]
        out[m.node] = {
            'timing': m.timing, 'samples': int(m.samples),
            'latency_ms': (float(m.latency_median_ms), float(m.latency_p99_ms),
                           float(m.latency_max_ms)),
            'ages_ms': {n: (float(a), float(b), float(c)) for n, a, b, c in zip(
                m.input_names, m.input_age_median_ms, m.input_age_p99_ms,
                m.input_age_max_ms)},
            'counters': {n: int(v) for n, v in zip(m.counter_names, m.counter_values)}}
    return out


def formation_errors(series, r_x: float, r_y: float) -> tuple:
    """``(err_12, err_34)`` [m], (N,): ``| |x_B(p_1 - p_2)| - r_x |``, ``| |y_B(p_3 - p_4)|
    - r_y |`` per step."""
    d12, d34 = relative_positions_payload(series)
    return np.abs(np.abs(d12[:, 0]) - r_x), np.abs(np.abs(d34[:, 1]) - r_y)


def outages(cmd_stamps_s: dict, t_end_s: float, min_gap_s: float = OUTAGE_MIN_S) -> list:
    """Outages of the agents from their command stamps: gaps longer than ``min_gap_s``.

    Parameters
    ----------
    cmd_stamps_s : dict
        ``{drone index: sorted (M,) array of /drone_<i>/cmd stamps [s]}``.
    t_end_s : float
        End of the flight [s] (an agent silent until then never came back).
    min_gap_s : float
        [s] sim time; the report's default :data:`OUTAGE_MIN_S`.

    Returns
    -------
    list of dict
        ``drone``, ``last_s`` (last command before the gap), ``first_s`` (first command
        after it, None if none), ``gap_s``.
    """
    out = []
    for i, t in sorted(cmd_stamps_s.items()):
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            continue
        gaps = np.diff(t)
        for j in np.flatnonzero(gaps > min_gap_s):
            out.append({'drone': i, 'last_s': float(t[j]), 'first_s': float(t[j + 1]),
                        'gap_s': float(gaps[j])})
        if t_end_s - t[-1] > min_gap_s:
            out.append({'drone': i, 'last_s': float(t[-1]), 'first_s': None,
                        'gap_s': float(t_end_s - t[-1])})
    return out


def recovery_time(t: np.ndarray, err: np.ndarray, from_s: float) -> float | None:
    """First time >= ``from_s`` after which ``err`` stays below :data:`RECOVERED_M` to the
    end (None if it never does)."""
    t = np.asarray(t)
    err = np.asarray(err)
    sel = t >= from_s
    if not sel.any():
        return None
    bad = np.flatnonzero(sel & ~(err < RECOVERED_M))
    if bad.size == 0:
        return float(t[sel][0])
    if bad[-1] + 1 >= t.size:
        return None
    return float(t[bad[-1] + 1])


def outage_rows(series, outs: list, r_x: float, r_y: float) -> list:
    """Each outage with the pair's peak formation error and its recovery (module doc)."""
    if not outs:
        return []
    e12, e34 = formation_errors(series, r_x, r_y)
    rows = []
    for o in outs:
        err = e12 if o['drone'] in (1, 2) else e34
        row = dict(o)
        if o['first_s'] is None:
            row.update(peak_m=float(np.nanmax(err[series.t >= o['last_s']])),
                       recovered_s=None, recovery_after_s=None)
        else:
            window = (series.t >= o['last_s'])
            row['peak_m'] = float(np.nanmax(err[window]))
            rec = recovery_time(series.t, err, o['first_s'])
            row['recovered_s'] = rec
            row['recovery_after_s'] = None if rec is None else rec - o['first_s']
        rows.append(row)
    return rows


def _f(v, fmt='.2f') -> str:
    return '-' if v is None else format(v, fmt)


def markdown(summaries: dict, status: dict | None, rows: list) -> list:
    """Lines of the report's timing section."""
    lines = ['## Timing', '']
    if not summaries:
        return lines + ['- no ~/timing messages in the bag', '']
    lines += ['| node | mode | samples | trigger-to-publish median / p99 / max [ms] | '
              'input ages median / p99 / max [ms] | counters |', '|---|---|---|---|---|---|']
    for node, s in summaries.items():
        ages = '; '.join(f'{n} {a:.2f} / {b:.2f} / {c:.2f}' for n, (a, b, c)
                         in s['ages_ms'].items()) or '-'
        counters = ', '.join(f'{n} {v}' for n, v in s['counters'].items()) or '-'
        lat = ' / '.join(f'{v:.3f}' for v in s['latency_ms'])
        lines.append(f'| {node} | {s["timing"]} | {s["samples"]} | {lat} | {ages} | '
                     f'{counters} |')
    lines.append('')
    if status:
        lines.append('- drones\' own flight controllers (last /sim/command_status): hold '
                     f'ticks {status["hold_ticks"]}, level ticks {status["level_ticks"]}, '
                     f'hold events {status["hold_events"]}, level events '
                     f'{status["level_events"]}, late simulator ticks {status["late_ticks"]}')
    for r in rows:
        if r['first_s'] is None:
            lines.append(f'- outage: agent {r["drone"]} silent from t = {r["last_s"]:.2f} s '
                         f'to the end; peak formation error {100 * r["peak_m"]:.1f} cm')
        else:
            lines.append(
                f'- outage: agent {r["drone"]} silent from t = {r["last_s"]:.2f} s, first '
                f'command of the restarted agent at t = {r["first_s"]:.2f} s (gap '
                f'{r["gap_s"]:.2f} s); peak formation error {100 * r["peak_m"]:.1f} cm; '
                f'below {100 * RECOVERED_M:g} cm for good from t = {_f(r["recovered_s"])} s, '
                f'{_f(r["recovery_after_s"])} s after the first command')
    lines.append('')
    return lines


def outage_figure(series, status_series: dict | None, rows: list, r_x: float, r_y: float,
                  out_dir) -> pathlib.Path | None:
    """``outage.png``: formation errors, and the killed drones' command ages and modes."""
    if not rows:
        return None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    e12, e34 = formation_errors(series, r_x, r_y)
    fig = Figure(figsize=(8.0, 6.0), dpi=110)
    FigureCanvasAgg(fig)
    fig.suptitle('agent outage and recovery')
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(series.t, 100 * e12, label='drones 1-2 (x_B)')
    ax1.plot(series.t, 100 * e34, label='drones 3-4 (y_B)')
    ax1.axhline(100 * RECOVERED_M, color='k', ls=':', lw=0.8)
    ax1.set_ylabel('formation error [cm]')
    for r in rows:
        ax1.axvspan(r['last_s'], r['first_s'] if r['first_s'] is not None else series.t[-1],
                    color='r', alpha=0.15)
        if r.get('recovered_s') is not None:
            ax1.axvline(r['recovered_s'], color='g', ls='--', lw=0.8)
    ax1.legend(loc='upper right')
    if status_series is not None:
        for i in sorted({r['drone'] for r in rows}):
            ax2.plot(status_series['t'], status_series['age'][:, i - 1],
                     label=f'drone {i} command age')
            ax2.step(status_series['t'], status_series['mode'][:, i - 1] * 0.25, where='post',
                     label=f'drone {i} mode x 0.25 (1 hold, 2 level)')
        ax2.set_ylabel('[s]')
        ax2.legend(loc='upper right')
    ax2.set_xlabel('time [s]')
    path = pathlib.Path(out_dir) / 'outage.png'
    fig.savefig(path)
    return path
