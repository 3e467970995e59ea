#!/usr/bin/env python3
"""Instructions per control step of the in-process loop, counted by valgrind (not a test).

Wall and CPU times on a shared 2-core machine move by 10-30 % with the load of the other
processes; the number of machine instructions a flight executes does not. This tool runs
:func:`payload_bringup.inprocess.run` of the paper's scenario under valgrind's callgrind
for ``--short`` and ``--long`` steps, and prints ``(I_long - I_short) / (steps_long -
steps_short)``: the instructions of one control step, start-up (imports, set-up) cancelled
out. Each tree: the working tree's ``ros_ws/src`` and, with ``--baseline REV``, ``ros_ws/src``
at that revision (``git archive``). ``--set NAME=VALUE`` overrides a parameter of the
working tree only (a feature that REV does not have, e.g. ``actuators.enabled=false``, off:
both trees fly the same flight); ``--baseline-set`` likewise for the baseline tree. Usage::

    python tools/bench_instructions.py --baseline de9690d --set actuators.enabled=false

The children see the set-up's ahead-of-time kernels (``bench_inprocess.kernels_path``): the
working tree flies them as ``./fly`` does. Needs ``valgrind`` on PATH (about 50x slower than
native: some minutes per tree). The Python interpreter is the venv's base interpreter with
the venv's site-packages on ``PYTHONPATH`` (valgrind does not follow the venv's launcher).

Repeatable to about 1e-4 (the same tree read 5.691-5.736 M in four invocations before, a
0.8 % spread). Everything a run depends on besides the tree is fixed:

- each tree is copied to a path of the same length at a fixed place
  (``/tmp/bench_instructions.<uid>/tree_a`` and ``tree_b``; the old ``mkdtemp`` name was
  random, and the working tree was read in place);
- byte code: both copies are compiled (``compileall``) before the counted runs, so neither
  the short nor the long run compiles (before, the short run of a fresh export compiled the
  whole tree, and the working tree's first run after an edit recompiled what was edited,
  which the difference ``I_long - I_short`` does not cancel);
- the environment is a fixed minimal one (no inherited variables: their size moves every
  heap address, and with it the buckets of every id-hashed dict and set), with
  ``PYTHONHASHSEED=0`` and one BLAS/OpenMP thread (idle BLAS threads spin a
  scheduling-dependent number of instructions);
- the wall clock the loop reads (``time.perf_counter``: the lockstep server's latency
  statistics sort its samples, the baseline's timing) is a deterministic counter in the child,
  a C callable as cheap as the real one (``itertools.count(...).__next__``).

``--repeat N`` counts each tree N times in one invocation (alternating) and prints every
figure, to show the spread.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile

from bench_inprocess import _export, kernels_path, parse_sets  # shared with it

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ('payload_common', 'payload_sim', 'payload_controller', 'drone_agent',
            'payload_bringup')
YAML = 'payload_bringup/config/payload_transport.yaml'
CHILD = """
import itertools, json, sys, time
time.perf_counter = itertools.count(1000.0, 1e-4).__next__  # a deterministic clock
src = sys.argv[1]
for pkg in {packages!r}:
    sys.path.insert(0, src + '/' + pkg)
from payload_common import params
from payload_bringup import inprocess
flat = params.load_files([src + '/' + {yaml!r}], dict(json.loads(sys.argv[3]),
                         controller='paper', duration_s=60.0))
log = inprocess.run(flat, max_steps=int(sys.argv[2]))
print(json.dumps({{'steps': int(log.steps), 'failure': log.failure or ''}}))
"""


WORKDIR = pathlib.Path(f'/tmp/bench_instructions.{os.getuid()}')


def _env(tmp: pathlib.Path) -> dict:
    """The fixed environment of every child (module doc)."""
    paths = (sysconfig.get_paths()['purelib'], kernels_path(tmp))
    return {'PATH': '/usr/bin:/bin', 'HOME': str(tmp), 'LC_ALL': 'C', 'PYTHONHASHSEED': '0',
            'PYTHONPATH': os.pathsep.join(p for p in paths if p),
            'OPENBLAS_NUM_THREADS': '1',
            'OMP_NUM_THREADS': '1', 'MKL_NUM_THREADS': '1'}


def _python() -> str:
    return str(pathlib.Path(getattr(sys, '_base_executable', sys.executable)).resolve())


def _place(src: pathlib.Path, dest: pathlib.Path) -> pathlib.Path:
    """Copy the tree ``src`` (a ``ros_ws/src``) to ``dest`` and byte-compile it there."""
    shutil.copytree(src, dest, ignore=shutil.ignore_patterns(
        '__pycache__', 'build', 'install', 'log', '*.pyc'))
    subprocess.run([_python(), '-m', 'compileall', '-q', str(dest)], check=True,
                   env=_env(WORKDIR), capture_output=True)
    return dest


def _count(src: pathlib.Path, steps: int, overrides: dict, tmp: pathlib.Path) -> tuple:
    """``(instructions, steps flown)`` of one flight of ``steps`` under callgrind."""
    out = tmp / 'callgrind.out'
    proc = subprocess.run(
        ['valgrind', '--tool=callgrind', f'--callgrind-out-file={out}', _python(), '-c',
         CHILD.format(packages=PACKAGES, yaml=YAML), str(src), str(steps),
         json.dumps(overrides)], capture_output=True, text=True, env=_env(tmp), cwd=tmp)
    if proc.returncode != 0:
        sys.exit(f'valgrind run of {src} failed:\n{proc.stderr[-3000:]}')
    flown = json.loads(proc.stdout.strip().splitlines()[-1])
    if flown['failure']:
        sys.exit(f'{src}: the flight failed: {flown["failure"]}')
    total = re.search(r'^(?:summary|totals): (\d+)', out.read_text(), re.M)
    out.unlink()
    return int(total.group(1)), flown['steps']


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--baseline', metavar='REV')
    ap.add_argument('--short', type=int, default=50, help='steps of the short flight')
    ap.add_argument('--long', type=int, default=250, help='steps of the long flight')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE')
    ap.add_argument('--baseline-set', action='append', default=[], metavar='NAME=VALUE')
    ap.add_argument('--baseline-only', action='store_true',
                    help='count only the baseline tree (its spread over invocations)')
    ap.add_argument('--repeat', type=int, default=1, metavar='N',
                    help='count each tree N times (alternating) to show the spread')
    args = ap.parse_args()
    if args.baseline_only and not args.baseline:
        ap.error('--baseline-only needs --baseline REV')
    if shutil.which('valgrind') is None:
        sys.exit('valgrind is not on PATH (e.g. apt-get install valgrind)')
    overrides, base_overrides = parse_sets(ap, args.set), parse_sets(ap, args.baseline_set)
    shutil.rmtree(WORKDIR, ignore_errors=True)
    WORKDIR.mkdir(mode=0o700)
    try:
        trees = [] if args.baseline_only else [
            ('working tree', _place(ROOT / 'ros_ws' / 'src', WORKDIR / 'tree_b'), overrides)]
        if args.baseline:
            with tempfile.TemporaryDirectory() as tmp:
                exported = _export(args.baseline, pathlib.Path(tmp))
                trees.insert(0, (f'baseline {args.baseline}',
                                 _place(exported, WORKDIR / 'tree_a'), base_overrides))
        per_step = {label: [] for label, _, _ in trees}
        for _ in range(args.repeat):
            for label, src, ov in trees:
                i_short, n_short = _count(src, args.short, ov, WORKDIR)
                i_long, n_long = _count(src, args.long, ov, WORKDIR)
                per_step[label].append((i_long - i_short) / (n_long - n_short))
                print(f'{label:<24} {per_step[label][-1] / 1e6:9.4f} M instructions per step '
                      f'({n_short} and {n_long} steps: {i_short} / {i_long})', flush=True)
    finally:
        shutil.rmtree(WORKDIR, ignore_errors=True)
    if overrides:
        print('working tree overrides: ' + ', '.join(f'{k}={v}' for k, v in overrides.items()))
    for label, vals in per_step.items():
        if len(vals) > 1:
            spread = (max(vals) - min(vals)) / min(vals)
            print(f'{label:<24} spread (max - min) / min {spread:.2e}')
    if len(per_step) == 2:
        a, b = (sorted(v)[len(v) // 2] for v in per_step.values())
        print(f'ratio working/baseline {b / a:.4f}' + (' (medians)' if args.repeat > 1 else ''))
    return 0


if __name__ == '__main__':
    sys.exit(main())
