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
working tree flies them as ``./fly`` does. Needs ``valgrind`` on PATH (about 50x slower
than native: some minutes per tree). The Python interpreter is the venv's base interpreter
with the venv's site-packages on ``PYTHONPATH`` (valgrind does not follow the venv's
launcher), ``PYTHONHASHSEED=0``.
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

from bench_inprocess import _export, kernels_path  # the same export, the same AOT kernels

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ('payload_common', 'payload_sim', 'payload_controller', 'drone_agent',
            'payload_bringup')
YAML = 'payload_bringup/config/payload_transport.yaml'
CHILD = """
import json, sys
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


def _count(src: pathlib.Path, steps: int, overrides: dict, tmp: pathlib.Path) -> tuple:
    """``(instructions, steps flown)`` of one flight of ``steps`` under callgrind."""
    out = tmp / f'callgrind.{abs(hash((str(src), steps)))}'
    paths = [sysconfig.get_paths()['purelib'], kernels_path(tmp)]
    env = dict(os.environ, PYTHONHASHSEED='0', PYTHONPATH=os.pathsep.join(p for p in paths if p))
    base = pathlib.Path(getattr(sys, '_base_executable', sys.executable)).resolve()
    proc = subprocess.run(
        ['valgrind', '--tool=callgrind', f'--callgrind-out-file={out}', str(base), '-c',
         CHILD.format(packages=PACKAGES, yaml=YAML), str(src), str(steps),
         json.dumps(overrides)], capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        sys.exit(f'valgrind run of {src} failed:\n{proc.stderr[-3000:]}')
    flown = json.loads(proc.stdout.strip().splitlines()[-1])
    if flown['failure']:
        sys.exit(f'{src}: the flight failed: {flown["failure"]}')
    total = re.search(r'^(?:summary|totals): (\d+)', out.read_text(), re.M)
    return int(total.group(1)), flown['steps']


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--baseline', metavar='REV')
    ap.add_argument('--short', type=int, default=50, help='steps of the short flight')
    ap.add_argument('--long', type=int, default=250, help='steps of the long flight')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE')
    ap.add_argument('--baseline-set', action='append', default=[], metavar='NAME=VALUE')
    args = ap.parse_args()
    if shutil.which('valgrind') is None:
        sys.exit('valgrind is not on PATH (e.g. apt-get install valgrind)')
    import yaml

    def parse(items: list) -> dict:
        out = {}
        for item in items:
            name, sep, value = item.partition('=')
            if not sep:
                ap.error(f'--set {item!r}: expected NAME=VALUE')
            out[name] = yaml.safe_load(value)
        return out
    overrides, base_overrides = parse(args.set), parse(args.baseline_set)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        trees = [('working tree', ROOT / 'ros_ws' / 'src', overrides)]
        if args.baseline:
            trees.insert(0, (f'baseline {args.baseline}', _export(args.baseline, tmp),
                             base_overrides))
        per_step = {}
        for label, src, ov in trees:
            i_short, n_short = _count(src, args.short, ov, tmp)
            i_long, n_long = _count(src, args.long, ov, tmp)
            per_step[label] = (i_long - i_short) / (n_long - n_short)
            print(f'{label:<24} {per_step[label] / 1e6:8.3f} M instructions per step '
                  f'({n_short} and {n_long} steps: {i_short} / {i_long})', flush=True)
    if overrides:
        print('working tree overrides: ' + ', '.join(f'{k}={v}' for k, v in overrides.items()))
    if len(per_step) == 2:
        a, b = per_step.values()
        print(f'ratio working/baseline {b / a:.4f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
