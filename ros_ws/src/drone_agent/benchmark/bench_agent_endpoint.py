#!/usr/bin/env python3
"""One agent's Python per lockstep step, from its three messages' bytes to the command's
bytes (``drone_agent.agent_endpoint``): the fast path against the general path of the same
law, alternating in one process (best of ``--repeats`` runs of ``--steps`` steps each).

Run: ``source tools/env.sh && python ros_ws/src/drone_agent/benchmark/bench_agent_endpoint.py``
"""
import argparse
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'test'))
import test_agent_endpoint as t  # noqa: E402  (the test's plausible messages)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--controller', default='tracking')
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    steps = [t._messages(k, rng)[0] for k in range(args.steps)]
    best = {True: [], False: []}
    for _ in range(args.repeats):
        for fast in (True, False):
            ep = t._endpoint(fast, args.controller)
            on = ep.on_message
            t0 = time.perf_counter()
            for data in steps:
                on('relative', data['relative'])
                on('imu', data['imu'])
                on('radio', data['radio'])
            best[fast].append((time.perf_counter() - t0) / args.steps * 1e6)
    f, g = min(best[True]), min(best[False])
    print(f'agent endpoint, one lockstep step (3 messages in, 1 command out), '
          f'best of {args.repeats} x {args.steps}:')
    print(f'  fast path    {f:7.1f} us   (runs: {", ".join(f"{v:.1f}" for v in best[True])})')
    print(f'  general path {g:7.1f} us   (runs: {", ".join(f"{v:.1f}" for v in best[False])})')
    print(f'  ratio fast/general {f / g:.3f}')


if __name__ == '__main__':
    main()
