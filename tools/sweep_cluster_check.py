"""The same sweep on the local pool and on a two-worker local Dask cluster, results compared
(not a test; prints a verdict). Run from the repository root::

    source tools/env.sh && python tools/sweep_cluster_check.py [SWEEP_FILE] [--duration S]

Default file: the robustness matrix (``sweeps/robustness_matrix.yaml``, 26 flights of 60 s).
It runs ``./fly sweep FILE --workers 2 --out OUT/local`` and, with a
``distributed.LocalCluster`` of two single-threaded worker processes on 127.0.0.1 (no
dashboard), ``./fly sweep FILE --scheduler ADDRESS --out OUT/dask``; then compares the two
``results.csv`` files byte for byte and prints the wall time of each. ``--duration`` is passed
to both (a quick check of any sweep).
"""
from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
DEFAULT = ROOT / 'ros_ws' / 'src' / 'payload_bringup' / 'sweeps' / 'robustness_matrix.yaml'


def _sweep(file: pathlib.Path, out: pathlib.Path, extra: list) -> float:
    t0 = time.perf_counter()
    code = subprocess.run([str(ROOT / 'fly'), 'sweep', str(file), '--quiet', '--out', str(out),
                           *extra]).returncode
    wall = time.perf_counter() - t0
    if code not in (0, 1):   # 1: some case stopped early (a row of the table, not an error)
        sys.exit(f'./fly sweep {" ".join(extra)} failed with exit code {code}')
    return wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('file', nargs='?', default=str(DEFAULT))
    ap.add_argument('--duration', type=float, default=None)
    ap.add_argument('--out', default=None, help='keep the outputs here (default: a temp dir)')
    args = ap.parse_args()
    from distributed import LocalCluster
    extra = ['--duration', str(args.duration)] if args.duration is not None else []
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(args.out or tmp)
        local_s = _sweep(pathlib.Path(args.file), out / 'local', ['--workers', '2', *extra])
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          host='127.0.0.1', dashboard_address=None) as cluster:
            dask_s = _sweep(pathlib.Path(args.file), out / 'dask',
                            ['--scheduler', cluster.scheduler_address, *extra])
        a = (out / 'local' / 'results.csv').read_bytes()
        b = (out / 'dask' / 'results.csv').read_bytes()
        rows = a.decode().count('\n') - 1
        print(f'{pathlib.Path(args.file).name}: {rows} cases; local pool (2 workers) '
              f'{local_s:.1f} s, Dask LocalCluster (2 workers) {dask_s:.1f} s wall')
        print(f'results.csv identical: {"yes" if a == b else "NO"}')
        return 0 if a == b else 1


if __name__ == '__main__':
    sys.exit(main())
