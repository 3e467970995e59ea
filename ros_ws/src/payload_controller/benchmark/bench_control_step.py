"""Per-step cost of the payload controller, reference vs compiled, side by side (not a test).

Run (the set-up's install: the compiled step on the ahead-of-time kernel)::

    source tools/env.sh && python ros_ws/src/payload_controller/benchmark/bench_control_step.py

or against a source tree (the kernel just in time, compiled on first use and cached)::

    PYTHONPATH=ros_ws/src/payload_common:ros_ws/src/payload_controller:$PYTHONPATH \\
        python ros_ws/src/payload_controller/benchmark/bench_control_step.py

For each configuration: ``payload_control.step`` (``control.backend: reference``) and
``control_compiled.step`` (``compiled``, its wrapper included: the dataclasses of the
outputs and the next state), each timed on the state of a 200-step run, as the median over
``--repeats`` repeats of the mean of ``--calls`` calls [us], and their ratio.
"""
import argparse
import dataclasses
import statistics
import sys
import time

import numpy as np
from payload_common import params as schema
from payload_common import so3
from payload_controller import config as ctrl_config
from payload_controller import control_compiled
from payload_controller import payload_control


def _cfg(controller: str, **overrides):
    """The controller configuration as it flies (schema defaults), with ``overrides``."""
    cfg, _ = ctrl_config.build({**schema.defaults(), 'controller': controller})
    return dataclasses.replace(cfg, **overrides)


def configurations() -> dict:
    trk = _cfg('tracking')
    return {'paper': _cfg('paper'), 'tracking': trk,
            'tracking+levant': dataclasses.replace(trk, dxd_source='levant'),
            'tracking+exact': dataclasses.replace(trk, pinv=dataclasses.replace(
                trk.pinv, formation_mode='exact'))}


def _measurement(k: int) -> payload_control.PayloadMeasurement:
    s = 0.01 * k
    return payload_control.PayloadMeasurement(
        pos_world=np.array([0.3 + 0.1 * np.sin(s), 4.0, -0.6]),
        vel_world=np.array([0.1, -0.1, 0.05 * np.cos(s)]),
        quat_world_payload=so3.rot_to_quat(so3.euler_zyx_to_rot([0.02, -0.01, 0.1 + s])),
        omega_body=np.array([0.01, 0.02, -0.03]))


def per_step_us(law, cfg, calls: int, repeats: int, dt: float = 0.005) -> float:
    """Median over ``repeats`` of the mean cost of one ``law.step`` [us]."""
    state = law.initial_state(cfg)
    for k in range(200):                            # a state with history
        state, _ = law.step(cfg, state, _measurement(k), 3.0 + k * dt, dt)
    meas = _measurement(200)
    t = 3.0 + 200 * dt
    step = law.step
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            step(cfg, state, meas, t, dt)
        samples.append((time.perf_counter() - start) / calls * 1e6)
    return statistics.median(samples)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--calls', type=int, default=2000, help='calls per repeat')
    parser.add_argument('--repeats', type=int, default=7, help='repeats (median)')
    args = parser.parse_args(argv)
    lines = [f'payload controller step [us], median of {args.repeats} x {args.calls} calls; '
             f'compiled kernel: {control_compiled.KERNELS_FROM}',
             f'{"configuration":18s} {"reference":>10s} {"compiled":>10s} {"ratio":>7s}']
    for name, cfg in configurations().items():
        ref = per_step_us(payload_control, cfg, max(args.calls // 10, 50), args.repeats)
        comp = per_step_us(control_compiled, cfg, args.calls, args.repeats)
        lines.append(f'{name:18s} {ref:10.1f} {comp:10.1f} {ref / comp:6.1f}x')
    sys.stdout.write('\n'.join(lines) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
