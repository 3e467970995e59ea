#!/usr/bin/env python3
"""Robustness matrix of the model-free claim (docs/robustness.md).

Both controller configurations (``paper``, ``tracking``), gains unchanged, on the paper's
Sec. IV scenario (60 s, seed 0; metrics from ground truth for t >= 10 s):

(a) drone mass / inertia the controller is *not* told (``drones.mass``,
    ``drones.inertia_scale``): every mass in {0.7, 1.0, 1.3, 1.5} kg at inertia x1, the
    inertia scales {0.5, 2} at 1 kg, and the four corners (0.7 | 1.5 kg) x (0.5 | 2);
(b) payload mass {3, 5, 7, 8} kg, which the controller *is* told, with the inertia scaled
    in proportion (``payload.inertia_diag = 0.83 m / 5``).

(c) ``--sweep mixed``: drones that differ from each other, the mix the matrix cannot show.
    Case ``j`` (``j = 0..N-1``, ``--mixed-cases``, default 30) draws with
    ``numpy.random.default_rng(1200 + j)`` each drone's mass uniformly in [0.7, 1.5] kg and
    inertia factor log-uniformly in [0.5, 2], and the payload mass uniformly in [3, 8] kg
    (inertia scaled with it); the flight itself uses seed 0 like every case. The draws are
    listed in the table, so any case can be flown again by hand.

Runs with 2 worker processes (``--workers``), prints a markdown table and writes it to
``docs/robustness.md`` (``--sweep matrix``, the default) or ``docs/robustness_mixed.md``
(``--sweep mixed``). Usage::

    .venv/bin/python tools/robustness.py [--duration 60] [--workers 2] [--configs tracking]
        [--sweep matrix|mixed] [--mixed-cases 30] [--out FILE]

Criterion for the ``tracking`` configuration: flies the whole duration with formation
error <= 3 cm for t >= 10 s (issue 12; was 10 cm). A case that stops early is listed with
the reason (``FlightLog.failure``) and the time it happened.

The matrix (a) and (b) is also the sweep file
``ros_ws/src/payload_bringup/sweeps/robustness_matrix.yaml`` (``./fly sweep``: the same
parameter sets, tests/test_sweep.py; the table has the metrics of ``fly analyze``).
"""
from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ('payload_common', 'payload_sim', 'payload_controller', 'drone_agent',
            'payload_bringup'):
    sys.path.insert(0, str(ROOT / 'ros_ws' / 'src' / pkg))

YAML = ROOT / 'ros_ws/src/payload_bringup/config/payload_transport.yaml'
FORMATION_LIMIT = 0.03  # [m] robustness criterion (t >= 10 s; issue 12)
T_FROM = 10.0


def cases() -> list:
    """(label, overrides) of the grid (module doc)."""
    out = [('nominal (m_i 1 kg, J x1, m_o 5 kg)', {})]
    for m in (0.7, 1.3, 1.5):
        out.append((f'drones {m} kg', {'drones.mass': [m] * 4}))
    for s in (0.5, 2.0):
        out.append((f'drone inertia x{s:g}', {'drones.inertia_scale': [s] * 4}))
    for m in (0.7, 1.5):
        for s in (0.5, 2.0):
            out.append((f'drones {m} kg, inertia x{s:g}',
                        {'drones.mass': [m] * 4, 'drones.inertia_scale': [s] * 4}))
    for mo in (3.0, 7.0, 8.0):
        out.append((f'payload {mo:g} kg', {'payload.mass': mo,
                                           'payload.inertia_diag': [0.83 * mo / 5.0] * 3}))
    return out


def mixed_cases(n: int = 30) -> list:
    """(label, overrides) of the mixed-drone sweep (module doc, (c)); fixed seeds."""
    import numpy as np
    out = []
    for j in range(n):
        rng = np.random.default_rng(1200 + j)
        masses = [round(float(m), 3) for m in rng.uniform(0.7, 1.5, size=4)]
        log_s = rng.uniform(np.log(0.5), np.log(2.0), size=4)
        scales = [round(float(s), 3) for s in np.exp(log_s)]
        mo = round(float(rng.uniform(3.0, 8.0)), 2)
        label = (f'mix {j}: m_i {"/".join(f"{m:.2f}" for m in masses)} kg, J x '
                 f'{"/".join(f"{x:.2f}" for x in scales)}, m_o {mo:g} kg')
        out.append((label, {'drones.mass': masses, 'drones.inertia_scale': scales,
                            'payload.mass': mo, 'payload.inertia_diag': [0.83 * mo / 5.0] * 3}))
    return out


def run_case(job: tuple) -> dict:
    """Fly one case; return its row (metrics or the failure)."""
    import numpy as np
    from payload_bringup import inprocess, metrics
    from payload_common import params
    ctrl, label, over, duration = job
    flat = params.load_files([YAML], {'controller': ctrl, 'duration_s': duration, 'seed': 0,
                                      **over})
    t0 = time.perf_counter()
    log = inprocess.run(flat)
    row = dict(ctrl=ctrl, label=label, failure=log.failure, t_end=float(log.t[-1]),
               wall=time.perf_counter() - t0)
    if log.t[-1] < T_FROM + 1.0:
        return row
    err = np.linalg.norm(log.pos - log.ref_pos, axis=1)
    after1 = log.t >= 1.0
    row.update(sag=float(np.max(err[log.t < T_FROM])),
               sat_s=float(np.sum(np.any(log.cmd_saturated[after1] > 0.0, axis=(1, 2))))
               / flat['rate_hz'],
               tau_after1=float(np.max(np.abs(log.torque_body[after1]))))
    s = metrics.series_from_log(log)
    m = metrics.compute_metrics(s, r_x=flat['formation.r_x'], r_y=flat['formation.r_y'],
                                t_from=T_FROM)
    sel = log.t >= T_FROM
    tau = log.torque_body[sel]
    row.update(pos_rms=m.pos_err_rms, pos_max=m.pos_err_max, euler=max(m.euler_max_abs),
               form=max(m.formation_err_x_max, m.formation_err_y_max), kf=m.q1_err_rms,
               tau_lo=float(np.min(tau)), tau_hi=float(np.max(tau)),
               tau_all=m.torque_abs_max)
    return row


def verdict(row: dict, duration: float) -> tuple:
    """(flew?, note)."""
    if row['failure']:
        return 'no', f"stopped at t = {row['t_end']:.2f} s: {row['failure']}"
    if 'form' not in row:
        return 'no', 'too short'
    if row['form'] > FORMATION_LIMIT:
        return 'yes', (f"formation error {row['form'] * 100:.1f} cm > "
                       f"{FORMATION_LIMIT * 100:g} cm")
    return 'yes', ''


def table(rows: list, duration: float) -> str:
    head = ('| config | case | flew? | pos err RMS / max [cm] | max abs Euler [rad] | '
            'formation err [cm] | q1 KF RMS | torque range t>=10 s [N m] (max abs, all t) | '
            'sag t<10 s [cm] | saturated after 1 s [s] / max torque after 1 s [N m] | '
            'note |\n|---|---|---|---|---|---|---|---|---|---|---|\n')
    lines = []
    for r in rows:
        flew, note = verdict(r, duration)
        if 'form' in r:
            cells = (f"{r['pos_rms'] * 100:.2f} / {r['pos_max'] * 100:.2f}",
                     f"{r['euler']:.4f}", f"{r['form'] * 100:.2f}", f"{r['kf']:.2e}",
                     f"[{r['tau_lo']:.3f}, {r['tau_hi']:.3f}] ({r['tau_all']:.1f})",
                     f"{r['sag'] * 100:.1f}", f"{r['sat_s']:.2f} / {r['tau_after1']:.2f}")
        else:
            cells = ('-',) * 7
        lines.append(f"| {r['ctrl']} | {r['label']} | {flew} | " + ' | '.join(cells)
                     + f' | {note} |')
    return head + '\n'.join(lines) + '\n'


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=60.0)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--configs', default='paper,tracking')
    ap.add_argument('--sweep', choices=('matrix', 'mixed'), default='matrix')
    ap.add_argument('--mixed-cases', type=int, default=30)
    ap.add_argument('--out', default=None)
    args = ap.parse_args(argv)
    from payload_bringup import progress
    grid = cases() if args.sweep == 'matrix' else mixed_cases(args.mixed_cases)
    if args.out is None:
        args.out = str(ROOT / 'docs' / ('robustness.md' if args.sweep == 'matrix'
                                        else 'robustness_mixed.md'))
    jobs = [(c, label, over, args.duration) for c in args.configs.split(',')
            for label, over in grid]
    t0 = time.perf_counter()
    with mp.get_context('spawn').Pool(args.workers) as pool:
        rows = []
        for row in progress.items(pool.imap(run_case, jobs), total=len(jobs), desc='flights'):
            rows.append(row)
            progress.write(f"  {row['ctrl']:8s} {row['label']:38s} t_end {row['t_end']:5.1f} s "
                           f"({row['wall']:.0f} s wall) {row['failure']}")
    text = table(rows, args.duration)
    ok = all(verdict(r, args.duration) == ('yes', '') for r in rows if r['ctrl'] == 'tracking')
    commit = os.popen(f'git -C {ROOT} rev-parse --short HEAD').read().strip()
    doc = ('# Robustness matrix\n\n'
           f'Generated by `.venv/bin/python tools/robustness.py` (commit {commit}, '
           f'{args.duration:g} s per flight, seed 0, paper Sec. IV scenario, metrics from '
           f'ground truth for t >= {T_FROM:g} s; wall {time.perf_counter() - t0:.0f} s on '
           f'{args.workers} workers).\n\n'
           'Drone mass / inertia are not known to the controller; the payload mass is '
           '(inertia scaled with it). Gains of each configuration unchanged. Criterion for '
           '`tracking`: flies the whole flight with formation error <= 3 cm. '
           f"`tracking` meets it in every case: **{'yes' if ok else 'no'}**.\n\n" + text)
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(args.out).write_text(doc)
    print(text)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
