"""Side-by-side timing of the whole ``./fly --mode inprocess`` and of the bag write.

Run from the repository root (under the shared lock: it measures speed)::

    .venv/bin/python tools/bench_fly.py [--baseline REV] [--repeats 3] [--duration 60]
    .venv/bin/python tools/bench_fly.py --bag-write [--repeats 5] [--duration 60]
    .venv/bin/python tools/bench_fly.py --graph [--baseline REV] [--repeats 3] [--duration 20]

Without ``--bag-write``: the whole command (flight, bag, metrics and figures) of the
working tree's ``ros_ws/src`` and of ``ros_ws/src`` at git revision ``REV`` (``git
archive``), each run as ``python -m payload_bringup.fly --mode inprocess --seed 0 --quiet``
in a fresh process with that tree first on ``PYTHONPATH`` (and the ahead-of-time kernel
modules built for it where the install's were built from other sources: no timed run
compiles a kernel), alternating A/B; prints the wall
time of every run, the medians, their ratio, and whether both trees printed the same
metrics. With ``--bag-write``: one in-process flight of ``--duration`` s, then
:func:`payload_bringup.bagwrite.write_flight` of it with ``fast=True`` (records appended to
rosbags' chunks) and ``fast=False`` (rosbags' public ``Writer.write`` per message),
alternating. With ``--graph``: the whole ``./fly`` (graph mode: five node processes and the
recorder over loopback DDS, bag, metrics; ``--no-figures``) of this checkout and of a clone of
it at ``REV`` (``git clone --shared``, set up by its own ``./fly`` on a first 0.5 s warm-up
flight that is not timed), alternating; the same figures as above, and for each run (and
as medians, with their ratio) :data:`GRAPH_FIGURES`: the start-up, from starting ``./fly``
to the simulator's step 0 (its "graph complete" log line), warm (the untimed warm-up
flight has done the set-up and filled the page cache); the flight's real-time factor and
each node's CPU per step (from ``<bag>_run/summary.yaml``, the mean over the four agents).

``--set NAME=VALUE`` (repeatable) is passed to the working tree's ``./fly`` only: a feature
added since ``REV`` (e.g. ``actuators.enabled=false``: the rotor model; ``viz.period_steps=
1000000``: the scene at step 0 only) is switched off so both trees fly the same flight and the
ratio is the cost of the structure; ``--no-figures`` leaves out the figures and the report's
animation, so that the timed work is the flight, the bag and the metrics.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time

import yaml

ROOT = pathlib.Path(__file__).resolve().parent.parent
# What --graph prints per run and as medians (the graph targets: the real-time
# factor of the lockstep flight with the recorder, start-up, an agent's CPU per step):
GRAPH_FIGURES = ('start-up [s]', 'x real time', 'agent CPU [ms/step]',
                 'controller CPU [ms/step]', 'simulator CPU [ms/step]', 'recorder CPU [ms/step]')
PACKAGES = ('payload_common', 'payload_sim', 'payload_controller', 'drone_agent',
            'payload_bringup')


def _tree_at(rev: str, dest: pathlib.Path) -> pathlib.Path:
    archive = dest / 'src.tar'
    with archive.open('wb') as f:
        subprocess.run(['git', '-C', str(ROOT), 'archive', rev, 'ros_ws/src'], stdout=f,
                       check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(dest, filter='data')
    return dest / 'ros_ws' / 'src'


def _share_shim(src: pathlib.Path, where: pathlib.Path) -> pathlib.Path:
    """An ament prefix whose ``payload_bringup`` share is ``src``'s own (its parameter file):
    each tree flies with the parameters of its own schema."""
    prefix = where / f'shim_{abs(hash(str(src)))}'
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True, exist_ok=True)
    (index / 'payload_bringup').touch()
    share = prefix / 'share' / 'payload_bringup'
    share.mkdir(parents=True, exist_ok=True)
    if not (share / 'config').exists():
        (share / 'config').symlink_to(src / 'payload_bringup' / 'config')
    return prefix


# (the module that loads a kernel extension, the module that builds it): a tree whose
# sources differ from the install's extension would compile it just in time in the timed
# run; _own_kernels builds it ahead of time for that tree first (not timed).
KERNEL_MODULES = (('payload_sim.compiled', 'payload_sim.build_kernels'),
                  ('drone_agent.agent_compiled', 'drone_agent.build_agent_kernels'),
                  ('payload_controller.control_compiled',
                   'payload_controller.build_control_kernels'))


_KERNEL_DIRS = {}    # tree -> the folder of the extensions built for it (_own_kernels)


def _tree_path(src: pathlib.Path) -> list:
    kernels = _KERNEL_DIRS.get(src)
    return ([str(kernels)] if kernels else []) + [str(src / p) for p in PACKAGES]


def _own_kernels(src: pathlib.Path, out: pathlib.Path) -> None:
    """Build the ahead-of-time kernel modules of tree ``src`` that the install's do not
    match (into ``out``, then first on that tree's path), as its own set-up would: both
    trees then fly on ahead-of-time kernels, none pays a compilation in a timed run."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        _tree_path(src) + [os.environ.get('PYTHONPATH', '')]))
    for loader, builder in KERNEL_MODULES:
        if not (src / loader.split('.')[0] / (builder.replace('.', '/') + '.py')).is_file():
            continue          # a tree from before this kernel
        probe = subprocess.run([sys.executable, '-c', f'import {loader} as m; '
                                'print(m.KERNELS_FROM)'], env=env, capture_output=True,
                               text=True)
        if probe.stdout.strip() == 'aot':
            continue
        out.mkdir(exist_ok=True)
        _KERNEL_DIRS[src] = out
        print(f'bench_fly: building {builder} of {src} ahead of time (not timed)', flush=True)
        subprocess.run([sys.executable, '-m', builder, str(out)], env=env, check=True,
                       capture_output=True)
        env['PYTHONPATH'] = os.pathsep.join(_tree_path(src)
                                            + [os.environ.get('PYTHONPATH', '')])


def _fly(src: pathlib.Path, bag: pathlib.Path, duration: float, extra: list) -> tuple:
    paths = _tree_path(src) + [os.environ.get('PYTHONPATH', '')]
    ament = [str(_share_shim(src, bag.parent)), os.environ.get('AMENT_PREFIX_PATH', '')]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in paths if p),
               AMENT_PREFIX_PATH=os.pathsep.join(p for p in ament if p))
    wall, metrics = _timed([sys.executable, '-m', 'payload_bringup.fly', '--mode', 'inprocess',
                            '--duration', str(duration), '--seed', '0', '--quiet', '--bag',
                            str(bag), *extra], env, None)
    return wall, metrics, None


def _timed(cmd: list, env: dict, cwd) -> tuple:
    """Run ``cmd``; its wall time [s] and the metric lines it printed (exit on failure)."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f'{" ".join(cmd[:3])} in {cwd or env.get("PYTHONPATH")} failed '
                 f'({proc.returncode}):\n{proc.stderr[-3000:]}')
    metrics = [ln for ln in proc.stdout.splitlines() if not ln.startswith('analyze:')]
    return wall, metrics


def bench_fly(args) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        (tmp / 'work').mkdir()
        trees = {'working tree': _tree_at('HEAD', tmp / 'work') if args.committed else
                 ROOT / 'ros_ws' / 'src',
                 f'baseline {args.baseline}': _tree_at(args.baseline, tmp)}
        for i, src in enumerate(trees.values()):
            _own_kernels(src, tmp / f'aot_kernels_{i}')
        _alternate(_fly, trees, tmp, args)


def _alternate(fly, trees: dict, tmp: pathlib.Path, args) -> None:
    """``fly(tree, bag, duration, extra)`` of every tree in turn, ``args.repeats`` times
    (``extra``: the ``--set`` and ``--no-figures`` options, for the working tree); summary."""
    work = [a for item in args.set for a in ('--set', item)]
    both = (['--no-figures'] if args.no_figures else []) + (
        ['--controller', args.controller] if args.controller else [])
    walls = {k: [] for k in trees}
    figures = {k: {} for k in trees}   # graph runs: name -> values (GRAPH_FIGURES)
    printed = {}
    for r in range(args.repeats):
        for i, (label, tree) in enumerate(trees.items()):
            extra = both + (work if label == 'working tree' else [])
            wall, metrics, figs = fly(tree, tmp / f'bag_{r}_{i}', args.duration, extra)
            walls[label].append(wall)
            printed.setdefault(label, metrics)
            line = f'{label:<28} run {r + 1}: {wall:6.2f} s'
            for name, value in (figs or {}).items():
                figures[label].setdefault(name, []).append(value)
                line += f'; {name} {value:.3g}'
            print(line, flush=True)
    _summary(walls, printed)
    for name in GRAPH_FIGURES:
        if all(name in f for f in figures.values()):
            med = {k: statistics.median(f[name]) for k, f in figures.items()}
            a, b = med.values()
            print(f'{name} medians: ' + ', '.join(f'{k} {v:.3g}' for k, v in med.items())
                  + f'; ratio working/baseline {a / b:.3f}')


def _fly_graph(root: pathlib.Path, bag: pathlib.Path, duration: float, extra: list) -> tuple:
    # Every PAYLOAD_* variable goes: tools/env.sh keeps a PAYLOAD_ROOT it inherits, so with
    # the caller's PAYLOAD_ROOT the baseline's ./fly would fly the working tree's install.
    env = {k: v for k, v in os.environ.items() if not k.startswith((
        'AMENT', 'PAYLOAD', 'COLCON', 'PYTHONPATH', 'CMAKE_PREFIX_PATH', 'NUMBA_CACHE_DIR',
        'VIRTUAL_ENV'))}
    t0 = time.time()
    wall, metrics = _timed([str(root / 'fly'), '--duration', str(duration), '--seed', '0',
                            '--quiet', '--no-figures', '--bag', str(bag),
                            *[a for a in extra if a != '--no-figures']], env, root)
    run = pathlib.Path(str(bag) + '_run')
    summary = yaml.safe_load((run / 'summary.yaml').read_text())
    cpu = summary['cpu_ms_per_step']
    agents = [v for k, v in cpu.items() if k.startswith('drone_')]
    return wall, metrics, {
        'start-up [s]': first_step_wall(run) - t0,
        'x real time': summary['sim_s'] / summary['wall_s'],
        'agent CPU [ms/step]': statistics.mean(agents),
        'controller CPU [ms/step]': cpu['payload_controller'],
        'simulator CPU [ms/step]': cpu['payload_sim'],
        'recorder CPU [ms/step]': cpu['recorder']}


def first_step_wall(run_dir: pathlib.Path) -> float:
    """Wall time [s since the epoch] of the simulator's step 0 in a graph run: the stamp of
    its "graph complete" log line (rcutils stamps every line with the system clock)."""
    for line in (run_dir / 'logs' / 'payload_sim.log').read_text().splitlines():
        if 'graph complete' in line:
            return float(line.split('[')[2].split(']')[0])
    sys.exit(f'{run_dir}: no "graph complete" line in logs/payload_sim.log')


def bench_graph(args) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        clone = tmp / 'baseline'
        subprocess.run(['git', 'clone', '-q', '--shared', str(ROOT), str(clone)], check=True)
        subprocess.run(['git', '-C', str(clone), 'checkout', '-q', args.baseline], check=True)
        roots = {'working tree': ROOT, f'baseline {args.baseline}': clone}
        for i, root in enumerate(roots.values()):  # set-up and warm caches, not timed
            _fly_graph(root, tmp / f'warm_{i}', 0.5, [])
        _alternate(_fly_graph, roots, tmp, args)


def _summary(walls: dict, printed: dict) -> None:
    med = {k: statistics.median(v) for k, v in walls.items()}
    a, b = med.values()
    print('medians: ' + ', '.join(f'{k} {v:.2f} s' for k, v in med.items())
          + f'; ratio working/baseline {a / b:.3f}')
    same = len({tuple(v) for v in printed.values()}) == 1
    print(f'same metrics printed: {"yes" if same else "NO"}')
    if not same:
        for k, v in printed.items():
            print(f'--- {k}:', *v, sep='\n  ')


def bench_bag_write(args) -> None:
    sys.path[:0] = [str(ROOT / 'ros_ws' / 'src' / p) for p in PACKAGES]
    from payload_bringup import bagwrite, fly, inprocess
    from payload_common import params
    flat = params.load_files([fly.default_params_file()], {'duration_s': args.duration,
                                                           'seed': 0})
    log = inprocess.run(flat)
    times = {True: [], False: []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            for fast in (True, False):
                t0 = time.perf_counter()
                counts = bagwrite.write_flight(pathlib.Path(tmp) / f'bag_{r}_{fast}', log, flat,
                                               fast=fast)
                times[fast].append(time.perf_counter() - t0)
    n = sum(counts.values())
    for fast, label in ((True, 'fast (chunk append)'), (False, 'public Writer.write')):
        med = statistics.median(times[fast])
        print(f'{label:<22} median {med:.3f} s ({n / med / 1e3:.0f} k msg/s) of '
              f'{[round(t, 3) for t in times[fast]]}')
    print(f'{log.steps} steps, {n} messages; ratio public/fast '
          f'{statistics.median(times[False]) / statistics.median(times[True]):.2f}')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--baseline', default='HEAD~1', metavar='REV')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--duration', type=float, default=60.0)
    ap.add_argument('--bag-write', action='store_true')
    ap.add_argument('--graph', action='store_true', help='the graph mode of ./fly')
    ap.add_argument('--committed', action='store_true',
                    help='in-process: fly HEAD (git archive) instead of the working tree')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help="a parameter override for the working tree's ./fly only")
    ap.add_argument('--controller', metavar='NAME',
                    help='./fly --controller NAME for both trees (e.g. paper: a configuration '
                         'whose defaults did not change, so both trees fly the same flight)')
    ap.add_argument('--no-figures', action='store_true',
                    help='in-process: both trees without figures (graph mode: always)')
    args = ap.parse_args(argv)
    (bench_bag_write if args.bag_write else bench_graph if args.graph else bench_fly)(args)
    return 0


if __name__ == '__main__':
    sys.exit(main())
