"""Benchmark of the in-process closed loop (not a test; prints a table).

Run from the repository root::

    .venv/bin/python tools/bench_inprocess.py [--repeats 5] [--baseline REV]

It flies the 20 s paper scenario (``--controller``, default ``paper``; the bringup YAML) with
:func:`payload_bringup.inprocess.run` and prints

* steps/s and the real-time factor of ``inprocess.run`` (the steps that run: the flight may
  stop early while the controller tuning is not finished; ``steps`` says how many ran);
* a per-component breakdown [us per call] of the same loop: ``simulator.measure``,
  ``controller_inputs`` + ``payload_control.step``, ``agent_inputs`` (x4), ``agent_control.step``
  (x4) or, on the compiled agents' fast path, ``inprocess.batch_step`` (the four agents in
  one kernel call, ``agents_batch``; nan: a component the tree does not call),
  ``simulator.advance``, ``_log_step``, and the rest of the loop (bookkeeping). The
  components are timed by wrapping the module functions that ``run`` calls; the wrappers
  add ~0.1 us per call, the flight figures above are measured without them.

Every figure is the median over ``--repeats`` flights (each repetition's figure is the mean
over its steps). With ``--baseline REV`` the same measurements are also taken, in the same
run, on a copy of the working tree's ``ros_ws/src`` in which the performance-owned files
(:data:`OWNED`: so3, amfc, dynamics, sensors, simulator, inprocess) are replaced by their
versions at git revision ``REV``, so both columns fly the same controllers; with
``--baseline-tree REV`` the whole ``ros_ws/src`` at ``REV`` is used instead (``git
archive``). The trees alternate repetition by repetition (a fresh subprocess each), and the
results are printed side by side.

``--set NAME=VALUE`` (repeatable) overrides a parameter of the working tree only: a feature
added since ``REV`` (e.g. ``actuators.enabled=false``, the rotor model that ``REV`` does not
have) is switched off so that both columns fly the same flight and the ratio is the cost
of the code's structure, not of the new feature. The overrides are printed with the table.

``--variant NAME=VALUE`` (repeatable) adds a column: the working tree with these overrides
on top of ``--set`` (e.g. ``--variant sim.backend=reference``: the simulator's reference
numpy forms beside its compiled kernels, side by side in one invocation).

The children see the set-up's ahead-of-time kernels (``payload_sim_kernels``,
``drone_agent_kernels`` from ``ros_ws/install``, :func:`kernels_path`) and nothing else of
the install tree: the working tree's ``payload_sim.compiled`` and
``drone_agent.agent_compiled`` take them when they were built from its sources (as
``./fly`` does), else numba's cached JIT; older trees do not import them.

Wall clock vs CPU time: the real-time factor is a wall-clock figure, but on a shared
machine other processes inflate it. So the flight is reported both ways (``wall`` from
``perf_counter``, ``cpu`` from ``process_time``: the cost of the loop itself), and the
breakdown uses CPU time.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGES = ('payload_common', 'payload_sim', 'payload_controller', 'drone_agent',
            'payload_bringup')
YAML = 'payload_bringup/config/payload_transport.yaml'
COMPONENTS = ('measure', 'controller_inputs', 'controller_step', 'agent_inputs', 'agent_step',
              'agents_batch', 'advance', 'log_step', 'other')
CALLS_PER_STEP = {'agent_inputs': 4, 'agent_step': 4}
OWNED = ('payload_common/payload_common/so3.py', 'payload_common/payload_common/amfc.py',
         'payload_sim/payload_sim/dynamics.py', 'payload_sim/payload_sim/sensors.py',
         'payload_sim/payload_sim/simulator.py', 'payload_bringup/payload_bringup/inprocess.py')


def _setup_path(src: pathlib.Path) -> None:
    for pkg in PACKAGES:
        sys.path.insert(0, str(src / pkg))


def _timed(fn, bucket: list):
    perf = time.process_time

    def wrapper(*args, **kwargs):
        t0 = perf()
        out = fn(*args, **kwargs)
        bucket.append(perf() - t0)
        return out
    return wrapper


def measure(src: pathlib.Path, repeats: int, duration_s: float, overrides: dict,
            controller: str = 'paper') -> dict:
    """Run the benchmark on the sources under ``src`` with the parameter ``overrides``;
    returns a JSON-able dict."""
    _setup_path(src)
    from drone_agent import agent_control
    from payload_bringup import inprocess
    from payload_common import params
    from payload_controller import payload_control
    from payload_sim import simulator

    flat = params.load_files([src / YAML], {'controller': controller, 'duration_s': duration_s,
                                            **overrides})
    dt = 1.0 / flat['rate_hz']
    inprocess.run(flat, max_steps=50)   # warm-up (imports, caches)

    flights = []
    for _ in range(repeats):
        cpu0 = time.process_time()
        log = inprocess.run(flat)
        flights.append((log.steps, log.wall_s, time.process_time() - cpu0, log.failure))

    # Breakdown: wrap the functions that run() looks up at call time.
    patches = [(simulator, 'measure', 'measure'),
               (inprocess, 'controller_inputs', 'controller_inputs'),
               (payload_control, 'step', 'controller_step'),
               (inprocess, 'agent_inputs', 'agent_inputs'),
               (agent_control, 'step', 'agent_step'),
               (simulator, 'advance', 'advance')]
    if hasattr(inprocess, 'StepLog'):       # session 24: the log's rows as one object
        patches.append((inprocess.StepLog, 'step', 'log_step'))
    else:
        patches.append((inprocess, '_log_step', 'log_step'))
    if hasattr(inprocess, 'batch_step'):   # the four agents in one kernel call (session 24)
        patches.append((inprocess, 'batch_step', 'agents_batch'))
    try:                      # control.backend: compiled (trees that have it)
        from drone_agent import agent_compiled
        patches.append((agent_compiled, 'step', 'agent_step'))
        from payload_controller import control_compiled
        patches.append((control_compiled, 'step', 'controller_step'))
    except ImportError:
        pass
    per_rep = {name: [] for name in COMPONENTS}
    for _ in range(repeats):
        buckets = {name: [] for name in COMPONENTS}
        saved = [(mod, attr, getattr(mod, attr)) for mod, attr, _ in patches]
        for mod, attr, name in patches:
            setattr(mod, attr, _timed(getattr(mod, attr), buckets[name]))
        try:
            cpu0 = time.process_time()
            log = inprocess.run(flat)
            cpu = time.process_time() - cpu0
        finally:
            for mod, attr, fn in saved:
                setattr(mod, attr, fn)
        steps = log.steps
        timed = sum(sum(v) for v in buckets.values())
        for name in COMPONENTS[:-1]:
            v = buckets[name]
            per_rep[name].append(sum(v) / len(v) * 1e6 if v else float('nan'))
        per_rep['other'].append((cpu - timed) / max(steps, 1) * 1e6)
    try:
        from payload_sim import compiled
        kernels_from = compiled.KERNELS_FROM if flat.get('sim.backend') == 'compiled' else '-'
    except ImportError:
        kernels_from = '-'
    return {
        'kernels': kernels_from,
        'steps': [f[0] for f in flights],
        'wall_per_step': [f[1] / max(f[0], 1) for f in flights],
        'cpu_per_step': [f[2] / max(f[0], 1) for f in flights],
        'failure': flights[-1][3],
        'dt': dt,
        'breakdown_us': per_rep,
    }


def _merge(parts: list) -> dict:
    """Medians over the repetitions of several child runs."""
    out = {'failure': parts[-1]['failure'], 'kernels': parts[-1].get('kernels', '-')}
    for key in ('steps', 'wall_per_step', 'cpu_per_step'):
        out[key] = statistics.median(v for p in parts for v in p[key])
    dt = parts[0]['dt']
    out['steps_per_s'] = 1.0 / out['wall_per_step']
    out['rtf'] = dt / out['wall_per_step']
    out['steps_per_s_cpu'] = 1.0 / out['cpu_per_step']
    out['rtf_cpu'] = dt / out['cpu_per_step']
    out['breakdown_us'] = {k: statistics.median(v for p in parts for v in p['breakdown_us'][k])
                           for k in COMPONENTS}
    return out


def _export(rev: str, dest: pathlib.Path) -> pathlib.Path:
    archive = dest / 'src.tar'
    subprocess.run(['git', '-C', str(ROOT), 'archive', '-o', str(archive), rev, 'ros_ws/src'],
                   check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(dest, filter='data')
    return dest / 'ros_ws' / 'src'


def _overlay(rev: str, dest: pathlib.Path) -> pathlib.Path:
    src = dest / 'overlay'
    shutil.copytree(ROOT / 'ros_ws' / 'src', src,
                    ignore=shutil.ignore_patterns('__pycache__', 'build', 'install', 'log'))
    for rel in OWNED:
        text = subprocess.run(['git', '-C', str(ROOT), 'show', f'{rev}:ros_ws/src/{rel}'],
                              check=True, capture_output=True).stdout
        (src / rel).write_bytes(text)
    return src


def parse_sets(parser, items: list) -> dict:
    """``{NAME: value}`` of ``--set NAME=VALUE`` items (values read as YAML); a usage error
    of ``parser`` for an item without ``=``."""
    import yaml
    out = {}
    for item in items:
        name, sep, value = item.partition('=')
        if not sep:
            parser.error(f'--set {item!r}: expected NAME=VALUE')
        out[name] = yaml.safe_load(value)
    return out


def kernels_path(tmp: pathlib.Path) -> str:
    """A folder holding only the install tree's kernel extensions (``payload_sim_kernels``,
    ``drone_agent_kernels``, ...: symbolic links), for the children's ``PYTHONPATH``; '' if
    the set-up built none."""
    site = ROOT / 'ros_ws' / 'install' / 'lib' / 'python3.11' / 'site-packages'
    built = sorted(site.glob('*_kernels.*.so'))
    if not built:
        return ''
    folder = tmp / 'aot_kernels'
    folder.mkdir(exist_ok=True)
    for so in built:
        link = folder / so.name
        if not link.exists():
            link.symlink_to(so)
    return str(folder)


def _run_child(src: pathlib.Path, args, overrides: dict) -> dict:
    cmd = [sys.executable, __file__, '--child', str(src), '--repeats', '1',
           '--duration', str(args.duration), '--controller', args.controller,
           '--child-overrides', json.dumps(overrides)]
    env = dict(os.environ, PYTHONPATH=args.kernels_path)
    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if out.returncode != 0:
        sys.exit(f'benchmark of {src} failed:\n{out.stderr}')
    return json.loads(out.stdout)


def _report(results: list) -> None:
    names = [r['label'] for r in results]
    width = max(14, *(len(n) + 2 for n in names))
    head = f'{"":<30}' + ''.join(f'{n:>{width}}' for n in names)
    print(head)
    print('-' * len(head))

    def row(label, values, fmt):
        print(f'{label:<30}' + ''.join(f'{format(v, fmt):>{width}}' for v in values))

    row('simulator kernels', [r['kernels'] for r in results], 's')
    row('steps run', [r['steps'] for r in results], '.0f')
    row('steps/s (wall)', [r['steps_per_s'] for r in results], '.0f')
    row('real-time factor (wall) [x]', [r['rtf'] for r in results], '.2f')
    row('steps/s (cpu)', [r['steps_per_s_cpu'] for r in results], '.0f')
    row('real-time factor (cpu) [x]', [r['rtf_cpu'] for r in results], '.2f')
    row('us per step (wall)', [r['wall_per_step'] * 1e6 for r in results], '.1f')
    row('us per step (cpu)', [r['cpu_per_step'] * 1e6 for r in results], '.1f')
    print('breakdown [us CPU per call]')
    for name in COMPONENTS:
        calls = CALLS_PER_STEP.get(name, 1)
        label = f'  {name}' + (f' (x{calls})' if calls > 1 else '')
        row(label, [r['breakdown_us'][name] for r in results], '.1f')
    row('  sum per step (wrapped)',
        [sum(r['breakdown_us'][n] * CALLS_PER_STEP.get(n, 1) for n in COMPONENTS
             if r['breakdown_us'][n] == r['breakdown_us'][n])    # nan: not called
         for r in results], '.1f')
    for r in results:
        if r['failure']:
            print(f'{r["label"]}: flight stopped: {r["failure"]}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--duration', type=float, default=20.0, help='flight length [s]')
    parser.add_argument('--baseline', metavar='REV',
                        help='also benchmark the working tree with the OWNED files at REV')
    parser.add_argument('--baseline-tree', metavar='REV',
                        help='also benchmark the whole ros_ws/src at REV')
    parser.add_argument('--controller', default='paper',
                        help='the controller every column flies (paper, tracking)')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='parameter override of the working tree only (YAML value)')
    parser.add_argument('--variant', action='append', default=[], metavar='NAME=VALUE',
                        help='an extra working-tree column with these overrides on top')
    parser.add_argument('--child', help=argparse.SUPPRESS)
    parser.add_argument('--child-overrides', default='{}', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        json.dump(measure(pathlib.Path(args.child), args.repeats, args.duration,
                          json.loads(args.child_overrides), args.controller), sys.stdout)
        return
    overrides, variant = parse_sets(parser, args.set), parse_sets(parser, args.variant)
    with tempfile.TemporaryDirectory() as tmp:
        args.kernels_path = kernels_path(pathlib.Path(tmp))
        work = ROOT / 'ros_ws' / 'src'
        trees = [('working tree', work, overrides)]
        if variant:
            trees.append(('working tree +variant', work, {**overrides, **variant}))
        if args.baseline_tree:
            trees.insert(0, (f'tree {args.baseline_tree[:8]}',
                             _export(args.baseline_tree, pathlib.Path(tmp)), {}))
        if args.baseline:
            trees.insert(0, (f'files {args.baseline[:8]}',
                             _overlay(args.baseline, pathlib.Path(tmp)), {}))
        parts = {label: [] for label, _, _ in trees}
        for _ in range(args.repeats):
            for label, src, ov in trees:
                parts[label].append(_run_child(src, args, ov))
    results = []
    for label, _, _ in trees:
        res = _merge(parts[label])
        res['label'] = label
        results.append(res)
    print(f'inprocess.run, paper scenario, controller {args.controller}, '
          f'{args.duration:g} s, median of {args.repeats}; '
          f'{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}, '
          f'python {sys.version.split()[0]}')
    if overrides:
        print('working tree overrides: ' + ', '.join(f'{k}={v}' for k, v in overrides.items()))
    if variant:
        print('+variant: ' + ', '.join(f'{k}={v}' for k, v in variant.items()))
    if args.kernels_path:
        print('ahead-of-time kernels: ' + args.kernels_path.rsplit('/', 1)[-1]
              + ' (from ros_ws/install)')
    _report(results)


if __name__ == '__main__':
    main()
