#!/usr/bin/env python3
"""Side by side: ``paper``, ``tracking`` and the model-based ``baseline`` (docs/comparison.md).

The three controller configurations fly the same in-process scenarios (same simulator,
seed 0, 60 s): the paper's Sec. IV scenario (the ``nominal`` case) and the robustness
matrix of ``tools/robustness.py`` (drone masses 0.7-1.5 kg and inertias x0.5-x2 that no
scheme is told -- the baseline keeps its nominal ``gains.baseline.assumed_*`` model --,
and payloads 3-8 kg that every scheme is told). Gains of each configuration unchanged.

Per flight (ground truth; settled window t >= 10 s unless stated): flies the whole
duration?, payload position error RMS and max, max |Euler| of the payload, formation error
(max of the drones 1-2 / 3-4 separation errors), max |torque| over the whole run,
time with a saturated actuator (any drone, any axis, cut by the agent's own
allocation or by the vehicle's mixer; 0 with ideal actuators), and the minimum distance
between any two drones over the whole run.

Writes ``docs/comparison.md`` (the table, below the hand-written part, which is kept) and
one figure per metric into ``docs/comparison/``. Every finished flight is appended to a
JSON-lines file (``--rows``, default ``bags/compare/rows.jsonl``) so an interrupted run can
be rendered (``--render-only``) or resumed (cases already in the file are not flown again);
the rows of the run in docs/comparison.md are ``docs/comparison/rows.jsonl``. Usage::

    nice -n 10 .venv/bin/python tools/compare.py [--duration 60] [--workers 1]
        [--cases 0,1,...] [--configs paper,tracking,baseline] [--rows FILE] [--render-only]

``--cases``: indices into the case list (``--list`` prints it); default all, the
paper's scenario (index 0) first.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tools'))
import robustness  # noqa: E402  (adds the package sources to sys.path)

CONFIGS = ('paper', 'tracking', 'baseline')
COMMIT = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--short', 'HEAD'],
                        capture_output=True, text=True).stdout.strip()
T_FROM = robustness.T_FROM
# (key, column title, unit, scale to the unit, figure uses a log axis)
METRICS = (
    ('pos_rms', 'pos err RMS', 'cm', 100.0, True),
    ('pos_max', 'pos err max', 'cm', 100.0, True),
    ('euler', 'max abs Euler', 'rad', 1.0, True),
    ('form', 'formation err', 'cm', 100.0, True),
    ('tau_max', 'max abs torque (all t)', 'N m', 1.0, True),
    ('sat_s', 'time saturated', 's', 1.0, False),
    ('dmin', 'min drone distance (all t)', 'm', 1.0, False),
)


def run_case(job: tuple) -> dict:
    """Fly one (config, case index, label, overrides, duration); return its row."""
    import numpy as np
    from payload_bringup import inprocess, metrics
    from payload_common import params
    ctrl, index, label, over, duration = job
    flat = params.load_files([robustness.YAML], {'controller': ctrl, 'duration_s': duration,
                                                 'seed': 0, **over})
    t0 = time.perf_counter()
    log = inprocess.run(flat)
    row = dict(ctrl=ctrl, case=index, label=label, failure=log.failure, commit=COMMIT,
               t_end=float(log.t[-1]), wall=time.perf_counter() - t0,
               actuators=bool(flat['actuators.enabled']))
    if log.t[-1] < T_FROM + 1.0:
        return row
    s = metrics.FlightSeries(t=log.t, pos_world=log.pos, att_payload=log.quat,
                             pos_ref_world=log.ref_pos, pos_drone_world=log.drone_pos,
                             thrust=log.thrust, torque_body=log.torque_body)
    m = metrics.compute_metrics(s, r_x=flat['formation.r_x'], r_y=flat['formation.r_y'],
                                t_from=T_FROM)
    # cut by the agent's own allocation (cmd_saturated) or by the vehicle's mixer (saturated)
    cut = np.nan_to_num(log.saturated[:log.steps]) + log.cmd_saturated[:log.steps]
    sat = cut.reshape(log.steps, -1).any(axis=1)
    row.update(pos_rms=m.pos_err_rms, pos_max=m.pos_err_max, euler=max(m.euler_max_abs),
               form=max(m.formation_err_x_max, m.formation_err_y_max),
               tau_max=m.torque_abs_max, sat_s=float(sat.sum()) / flat['rate_hz'],
               dmin=m.drone_distance_min)
    return row


def _cell(row: dict, key: str, scale: float) -> str:
    if key not in row or row['failure']:     # a failed flight's numbers are not a result
        return '-'
    value = row[key] * scale
    return f'{value:.3g}' if abs(value) < 1000 else f'{value:.0f}'


def flew(row: dict) -> str:
    return 'yes' if not row['failure'] else f"no ({row['t_end']:.1f} s)"


def table(rows: list) -> str:
    head = ['case', 'config', 'flies?'] + [f'{title} [{unit}]'
                                           for _k, title, unit, _s, _l in METRICS]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for r in sorted(rows, key=lambda r: (r['case'], CONFIGS.index(r['ctrl']))):
        cells = [r['label'], r['ctrl'], flew(r)] + [_cell(r, k, s)
                                                    for k, _t, _u, s, _l in METRICS]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def figures(rows: list, fig_dir: pathlib.Path) -> list:
    """One grouped bar chart per metric (cases on x, one bar per config); a flight that
    did not fly is an 'x' on the axis. Returns the file names."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    fig_dir.mkdir(parents=True, exist_ok=True)
    cases = sorted({(r['case'], r['label']) for r in rows})
    configs = [c for c in CONFIGS if any(r['ctrl'] == c for r in rows)]
    by = {(r['case'], r['ctrl']): r for r in rows}
    names = []
    width = 0.8 / max(1, len(configs))
    for key, title, unit, scale, log_axis in METRICS:
        fig, ax = plt.subplots(figsize=(max(7.0, 0.8 * len(cases) + 2.0), 5.0))
        x = np.arange(len(cases))
        for j, c in enumerate(configs):
            vals, bad = [], []
            for i, (idx, _label) in enumerate(cases):
                r = by.get((idx, c))
                ok = r is not None and not r['failure'] and key in r
                vals.append(r[key] * scale if ok else np.nan)
                if r is not None and not ok:
                    bad.append(i)
            xs = x + (j - (len(configs) - 1) / 2) * width
            bars = ax.bar(xs, vals, width, label=c)
            if bad:   # at the foot of the axis, in the config's colour
                ax.plot(xs[bad], [0.03] * len(bad), 'x', markersize=10, markeredgewidth=2.5,
                        color=bars.patches[0].get_facecolor(),
                        transform=ax.get_xaxis_transform())
        ax.set_xticks(x)
        ax.set_xticklabels([label.split(' (')[0] for _i, label in cases], rotation=35,
                           ha='right', fontsize=8)
        ax.set_ylabel(f'{title} [{unit}]')
        if log_axis:
            ax.set_yscale('log')
        ax.set_title(f'{title} (x: did not fly)')
        ax.legend(fontsize=8)
        ax.grid(axis='y', alpha=0.3)
        fig.subplots_adjust(bottom=0.32, top=0.92, left=0.08, right=0.98)
        name = f'{key}.png'
        fig.savefig(fig_dir / name, dpi=90)
        plt.close(fig)
        names.append(name)
    return names


def load_rows(path: pathlib.Path) -> list:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=60.0)
    ap.add_argument('--workers', type=int, default=1)
    ap.add_argument('--configs', default=','.join(CONFIGS))
    ap.add_argument('--cases', default='', help='comma-separated case indices (default all)')
    ap.add_argument('--rows', default=str(ROOT / 'bags' / 'compare' / 'rows.jsonl'))
    ap.add_argument('--out', default=str(ROOT / 'docs' / 'comparison.md'))
    ap.add_argument('--fig-dir', default=str(ROOT / 'docs' / 'comparison'))
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='override one parameter in every flight (YAML value), e.g. '
                         '--set actuators.enabled=true; recorded in the rows and the doc')
    ap.add_argument('--render-only', action='store_true')
    ap.add_argument('--list', action='store_true', help='print the cases and exit')
    args = ap.parse_args(argv)
    cases = robustness.cases()
    if args.list:
        for i, (label, over) in enumerate(cases):
            print(i, label, over)
        return 0
    picked = ([int(c) for c in args.cases.split(',')] if args.cases else range(len(cases)))
    configs = args.configs.split(',')
    rows_path = pathlib.Path(args.rows)
    rows_path.parent.mkdir(parents=True, exist_ok=True)
    import yaml
    extra = {}
    for item in args.set:
        name, _, value = item.partition('=')
        extra[name] = yaml.safe_load(value)
    rows = [r for r in load_rows(rows_path)
            if r['duration'] == args.duration and r.get('set', {}) == extra]
    done = {(r['ctrl'], r['case']) for r in rows}
    jobs = [(c, i, cases[i][0], {**cases[i][1], **extra}, args.duration) for i in picked
            for c in configs if (c, i) not in done]
    t0 = time.perf_counter()
    if jobs and not args.render_only:
        from payload_bringup import progress
        with mp.get_context('spawn').Pool(args.workers) as pool, rows_path.open('a') as fh:
            for row in progress.items(pool.imap(run_case, jobs), total=len(jobs),
                                      desc='flights'):
                row['duration'] = args.duration
                row['set'] = extra
                rows.append(row)
                fh.write(json.dumps(row) + '\n')
                fh.flush()
                progress.write(f"  {row['ctrl']:8s} {row['label']:38s} t_end "
                               f"{row['t_end']:5.1f} s ({row['wall']:.0f} s wall) "
                               f"{row['failure']}")
    wall = time.perf_counter() - t0
    rows = [r for r in rows if r['case'] in picked and r['ctrl'] in configs]
    names = figures(rows, pathlib.Path(args.fig_dir))
    commit = ', '.join(sorted({r.get('commit', '?') for r in rows}))
    fig_rel = os.path.relpath(args.fig_dir, pathlib.Path(args.out).parent)
    flight_wall = sum(r['wall'] for r in rows)
    act = sorted({r['actuators'] for r in rows})
    text = ('<!-- generated by tools/compare.py: the table and figures below -->\n'
            f'Generated by `nice -n 10 .venv/bin/python tools/compare.py --duration '
            f'{args.duration:g} --workers {args.workers}'
            + (f' --cases {args.cases}' if args.cases else '')
            + ''.join(f' --set {item}' for item in args.set) + '` '
            f'(flown at commit {commit}; {len(rows)} flights of {args.duration:g} s, seed 0; '
            f'actuators.enabled = {", ".join(str(a).lower() for a in act)}; '
            f'{flight_wall:.0f} s of flight wall time'
            + (f', {wall:.0f} s this invocation' if jobs and not args.render_only else '')
            + ').\n\n'
            + table(rows) + '\n'
            + ''.join(f'![{n[:-4]}]({fig_rel}/{n})\n' for n in names))
    out = pathlib.Path(args.out)
    marker = '<!-- generated by tools/compare.py'
    if out.exists():              # the hand-written part above the marker is kept
        head = out.read_text().split(marker)[0]
    else:
        head = '# Comparison: paper, tracking and the model-based baseline\n\n'
    out.write_text(head + text)
    print(table(rows))
    return 0


if __name__ == '__main__':
    sys.exit(main())
