#!/usr/bin/env python3
"""Radio loss sweep on separate hosts: how the scheme flies when the radio drops packets.

Each case is one ``./fly --timing realtime --hosts netns --controller tracking --duration 60``
flight (root; real time; one flight at a time under ``/tmp/payload_heavy.lock``), at radio
loss 0, 5, 10, 20 and 30 %, and with outages of all radio links of 0.5 s and 2 s from sim
time 20 s. Metrics from ground truth, t >= 10 s (payload_bringup.analyze): position RMS,
max |Euler|, formation error; the agents' fallbacks used (their NodeTiming counters in the
bag), the radio packets dropped (``<bag>_run/radio.json``) and, for the outages, the time
after the end of the outage until the formation error stays below 5 cm.

Writes ``docs/loss_sweep.md`` (table, commands) and ``docs/loss_sweep.png`` (figure), and
the raw results to ``docs/loss_sweep.json``.

    tools/loss_sweep.py                       # the whole sweep (7 flights, ~10 min)
    tools/loss_sweep.py --cases loss0.1 outage0.5 --duration 20 --out /tmp/sweep
    tools/loss_sweep.py --timing lockstep     # the same on the lockstep graph (RELIABLE)
"""
from __future__ import annotations

import argparse
import fcntl
import json
import math
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
LOSSES = (0.0, 0.05, 0.10, 0.20, 0.30)
OUTAGES = (0.5, 2.0)
OUTAGE_AT_S = 20.0
T_FROM_S = 10.0
RECOVERED_M = 0.05
LOCK = '/tmp/payload_heavy.lock'


def cases() -> dict:
    out = {f'loss{p:g}': {'loss': p, 'outage_s': None} for p in LOSSES}
    out.update({f'outage{d:g}': {'loss': 0.0, 'outage_s': d} for d in OUTAGES})
    return out


def fly_argv(case: dict, bag: pathlib.Path, duration: float, timing: str,
             sets: tuple = ()) -> list:
    argv = [str(ROOT / 'fly'), '--hosts', 'netns', '--controller', 'tracking',
            '--duration', f'{duration:g}', '--bag', str(bag), '--no-figures', '--quiet']
    for item in sets:   # --set NAME=VALUE, passed through (e.g. sim.realtime_factor)
        argv += ['--set', item]
    if timing != 'lockstep':
        argv += ['--timing', timing]
    if case['loss']:
        argv += ['--radio-loss', f'{case["loss"]:g}']
    if case['outage_s']:
        argv += ['--radio-outage', f'{OUTAGE_AT_S:g}:{case["outage_s"]:g}']
    return argv


def fallbacks(info: dict) -> dict:
    """Sum over the agents of each fallback counter of their last NodeTiming message
    (``info['timing']['summaries']`` of payload_bringup.analyze.load_series)."""
    summaries = (info.get('timing') or {}).get('summaries') or {}
    total: dict = {}
    for node, s in summaries.items():
        if 'agent' not in node and 'drone' not in node:
            continue
        for name, n in s['counters'].items():
            total[name] = total.get(name, 0) + n
    return total


def case_metrics(bag: pathlib.Path, case: dict) -> dict:
    import numpy as np

    from payload_bringup import analyze, timing_report
    series, info = analyze.load_series(bag)
    t_from = analyze.settled_from(series.t)     # 10 s, or half of a shorter flight
    m = analyze.flight_metrics(series, info, t_from)
    flat = info['params']
    r_x, r_y = float(flat['formation.r_x']), float(flat['formation.r_y'])
    e12, e34 = timing_report.formation_errors(series, r_x, r_y)
    err = np.maximum(e12, e34)
    out = {'t_end_s': float(series.t[-1]), 't_from_s': t_from, 'pos_rms_m': m.pos_err_rms,
           'euler_max_rad': float(max(m.euler_max_abs)),
           'formation_max_m': float(max(m.formation_err_x_max, m.formation_err_y_max))}
    if case['outage_s']:
        end = OUTAGE_AT_S + case['outage_s']
        rec = timing_report.recovery_time(series.t, err, end)
        out['recovered_after_s'] = None if rec is None else rec - end
        out['formation_peak_m'] = float(np.nanmax(err[series.t >= OUTAGE_AT_S]))
    radio_json = pathlib.Path(str(bag) + '_run') / 'radio.json'
    if radio_json.is_file():
        radio = json.loads(radio_json.read_text())
        down = [v['radio_down'] for k, v in radio['links'].items() if k.startswith('drone_')]
        pk = sum(d['packets'] for d in down)
        out['radio_down_dropped'] = sum(d['loss_drops'] + d['outage_drops'] for d in down)
        out['radio_down_packets'] = pk
        out['radio_down_drop_frac'] = out['radio_down_dropped'] / pk if pk else math.nan
    try:
        out['fallbacks'] = fallbacks(info)
    except Exception as exc:  # noqa: BLE001 - a bag without timing still gives metrics
        out['fallbacks'] = {'error': f'{type(exc).__name__}: {exc}'}
    return out


def run_case(name: str, case: dict, out_dir: pathlib.Path, duration: float, timing: str,
             lock: bool, sets: tuple = ()) -> dict:
    bag = out_dir / f'bag_{name}_{time.strftime("%H%M%S")}'
    argv = fly_argv(case, bag, duration, timing, sets)
    print('loss_sweep: ' + ' '.join(argv[1:]), flush=True)
    fd = os.open(LOCK, os.O_RDWR | os.O_CREAT, 0o666) if lock else None
    try:
        if fd is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
        t0 = time.monotonic()
        proc = subprocess.run(argv, capture_output=True, text=True)
        wall = time.monotonic() - t0
    finally:
        if fd is not None:
            os.close(fd)
    (out_dir / f'{name}.log').write_text(proc.stdout + proc.stderr)
    row = {'case': name, **case, 'exit': proc.returncode, 'wall_s': round(wall, 1),
           'command': './fly ' + ' '.join(argv[1:]).replace(str(out_dir), '<out>')}
    if bag.exists():
        try:
            row.update(case_metrics(bag, case))
        except Exception as exc:  # noqa: BLE001 - report the case as failed, go on
            row['error'] = f'{type(exc).__name__}: {exc}'
    print(f'loss_sweep: {name}: exit {proc.returncode}, ' + ', '.join(
        f'{k} {v:.4g}' if isinstance(v, float) else f'{k} {v}' for k, v in row.items()
        if k in ('pos_rms_m', 'euler_max_rad', 'formation_max_m', 'recovered_after_s',
                 'radio_down_drop_frac')), flush=True)
    return row


def _fb_text(fb) -> str:
    if not isinstance(fb, dict) or not fb:
        return '-'
    if 'error' in fb:
        return 'n/a'
    return ', '.join(f'{k} {v}' for k, v in sorted(fb.items()) if v) or '0'


def write_docs(rows: list, out_dir: pathlib.Path, duration: float, timing: str,
               command: str) -> None:
    def f(v, fmt):
        return '-' if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)
    lines = ['# Radio loss sweep (separate hosts)', '',
             f'{duration:g} s `tracking` flights, `--timing {timing}`, every host in a network '
             'namespace of its own (`--hosts netns`), faults on the radio links only '
             '(payload <-> drone_i, nftables; docs/netns.md). Ground truth, t >= '
             f'{T_FROM_S:g} s (half the flight if shorter). Outages: all radio links from '
             f'sim {OUTAGE_AT_S:g} s; '
             '"recovered" = time after the end of the outage until the formation error '
             f'stays below {RECOVERED_M * 100:g} cm. Drops: radio packets payload -> drones '
             'dropped / seen (nftables counters).', '',
             f'Made with `{command}` (root, one flight at a time under the heavy lock).', '',
             '| case | exit | flown [s] | position RMS [m] | max abs Euler [rad] | formation '
             'max [m] | recovered [s] | radio drops | fallbacks used |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append(
            f'| {r["case"]} | {r["exit"]} | {f(r.get("t_end_s"), ".1f")} | '
            f'{f(r.get("pos_rms_m"), ".4f")} | {f(r.get("euler_max_rad"), ".4f")} | '
            f'{f(r.get("formation_max_m"), ".4f")} | {f(r.get("recovered_after_s"), ".2f")} '
            f'| {f(r.get("radio_down_drop_frac"), ".3f")} | {_fb_text(r.get("fallbacks"))} |')
    lines += ['', '![loss sweep](loss_sweep.png)', '']
    (out_dir / 'loss_sweep.md').write_text('\n'.join(lines))
    (out_dir / 'loss_sweep.json').write_text(json.dumps(rows, indent=1) + '\n')
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return
    loss = sorted((r for r in rows if r['case'].startswith('loss') and 'pos_rms_m' in r),
                  key=lambda r: r['loss'])
    if not loss:
        return
    for r in rows:
        fb = r.get('fallbacks')
        r['fallbacks_used'] = sum(v for k, v in fb.items() if k.startswith('fallback_')
                                  and k != 'fallback_fresh') \
            if isinstance(fb, dict) and 'error' not in fb else math.nan
    x = [100 * r['loss'] for r in loss]
    fig, ax = plt.subplots(1, 4, figsize=(15, 3.4))
    for a, key, label in ((ax[0], 'pos_rms_m', 'position RMS [m]'),
                          (ax[1], 'euler_max_rad', 'max |Euler| [rad]'),
                          (ax[2], 'formation_max_m', 'formation error max [m]'),
                          (ax[3], 'fallbacks_used', 'agent steps not on a fresh radio sample')):
        a.plot(x, [r[key] for r in loss], 'o-')
        for r in rows:
            if r['case'].startswith('outage') and key in r:
                a.axhline(r[key], ls='--', lw=0.8, color='gray')
                a.annotate(f'outage {r["outage_s"]:g} s', (x[-1], r[key]), fontsize=7,
                           ha='right', va='bottom', color='gray')
        a.set_xlabel('radio loss [%]')
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
    fig.suptitle(f'{duration:g} s tracking flights on separate hosts, --timing {timing} '
                 f'(t >= {T_FROM_S:g} s)', fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / 'loss_sweep.png', dpi=110)


def main(argv=None) -> int:
    global OUTAGE_AT_S
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--cases', nargs='*', default=None, help=f'subset of {list(cases())}')
    parser.add_argument('--duration', type=float, default=60.0)
    parser.add_argument('--timing', default='realtime', help='realtime (default) or lockstep')
    parser.add_argument('--out', default=str(ROOT / 'docs'), help='where the docs go')
    parser.add_argument('--outage-at', type=float, default=OUTAGE_AT_S, metavar='S',
                        help='sim time the outages start [s]')
    parser.add_argument('--no-lock', action='store_true', help='do not take the heavy lock')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='a parameter for every flight (./fly --set), e.g. '
                             'sim.realtime_factor=0.5 on a machine that cannot keep 200 Hz')
    args = parser.parse_args(argv)
    OUTAGE_AT_S = args.outage_at
    if os.geteuid() != 0:
        print('loss_sweep: needs root (./fly --hosts netns)', file=sys.stderr)
        return 2
    todo = cases()
    names = args.cases or list(todo)
    unknown = [n for n in names if n not in todo]
    if unknown:
        print(f'loss_sweep: unknown cases {unknown}; known: {list(todo)}', file=sys.stderr)
        return 2
    out_dir = pathlib.Path(args.out)
    runs = out_dir / 'loss_sweep_runs' if out_dir != ROOT / 'docs' else \
        pathlib.Path('/tmp') / f'loss_sweep_{time.strftime("%Y%m%d_%H%M%S")}'
    runs.mkdir(parents=True, exist_ok=True)
    rows = [run_case(n, todo[n], runs, args.duration, args.timing, not args.no_lock,
                     tuple(args.set)) for n in names]
    command = 'tools/loss_sweep.py' + (f' --cases {" ".join(names)}' if args.cases else '') \
        + (f' --duration {args.duration:g}' if args.duration != 60.0 else '') \
        + (f' --timing {args.timing}' if args.timing != 'realtime' else '') \
        + (f' --outage-at {args.outage_at:g}' if args.outage_at != 20.0 else '') \
        + ''.join(f' --set {item}' for item in args.set)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_docs(rows, out_dir, args.duration, args.timing, command)
    print(f'loss_sweep: wrote {out_dir / "loss_sweep.md"} (runs in {runs})')
    return 0 if all(r['exit'] == 0 for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
