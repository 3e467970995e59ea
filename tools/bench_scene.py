"""What the scene (/tf, /viz/scene) and the report's 3D figures cost, measured side by side.

Run from the repository root, with the environment of ``tools/env.sh`` (it measures speed:
on a quiet machine)::

    .venv/bin/python tools/bench_scene.py [--duration 20] [--repeats 2] [--modes inprocess graph]

For each mode, ``./fly --mode MODE --duration D --seed 0 --no-figures --quiet`` runs
alternately with the scene (``viz.period_steps`` = 10, the default: 20 Hz of sim time) and
"without" it (``--set viz.period_steps=10000``: the scene of step 0 only); prints every
run's wall time (after one untimed warm-up run), the medians and their ratio. Then the 3D
figures of the last bag with the scene (:func:`payload_bringup.animation.write_gif` and
``write_overview``): render time and file size.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
VARIANTS = (('scene', []), ('no scene', ['--set', 'viz.period_steps=10000']))


def _fly(mode: str, duration: float, bag: pathlib.Path, extra: list) -> float:
    cmd = [str(ROOT / 'fly'), '--mode', mode, '--duration', str(duration), '--seed', '0',
           '--no-figures', '--quiet', '--bag', str(bag), *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f'{" ".join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-2000:]}'
                 f'{proc.stderr[-2000:]}')
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=20.0)
    parser.add_argument('--repeats', type=int, default=2)
    parser.add_argument('--modes', nargs='+', default=['inprocess', 'graph'])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        # warm-up, not timed: ./fly first rebuilds ros_ws/install if the sources changed
        _fly('inprocess', 0.1, pathlib.Path(tmp) / 'warm_up', [])
        last_bag = None
        for mode in args.modes:
            walls = {name: [] for name, _ in VARIANTS}
            for r in range(args.repeats):
                for name, extra in VARIANTS:
                    bag = pathlib.Path(tmp) / f'{mode}_{r}_{name.replace(" ", "_")}'
                    wall = _fly(mode, args.duration, bag, extra)
                    walls[name].append(wall)
                    print(f'{mode:9s} {name:8s} run {r}: {wall:6.2f} s', flush=True)
                    if name == 'scene':
                        last_bag = bag
            med = {name: statistics.median(w) for name, w in walls.items()}
            print(f'{mode:9s} median: scene {med["scene"]:.2f} s, no scene '
                  f'{med["no scene"]:.2f} s, ratio {med["scene"] / med["no scene"]:.3f}')
        from payload_bringup import analyze, animation
        series, info = analyze.load_series(last_bag)
        fs = animation.from_series(series, info)
        out = pathlib.Path(tmp)
        t0 = time.perf_counter()
        gif = animation.write_gif(fs, out / 'flight.gif')
        t1 = time.perf_counter()
        png = animation.write_overview(fs, out / 'overview3d.png')
        t2 = time.perf_counter()
        print(f'flight.gif of {last_bag.name} ({args.duration:g} s): {t1 - t0:.2f} s, '
              f'{gif.stat().st_size / 1e6:.2f} MB; overview3d.png: {t2 - t1:.2f} s, '
              f'{png.stat().st_size / 1e3:.0f} kB')


if __name__ == '__main__':
    main()
