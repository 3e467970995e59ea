"""Time the payload controller core per control step (not a test).

Run: PYTHONPATH=ros_ws/src/payload_common:ros_ws/src/payload_controller \
    python ros_ws/src/payload_controller/benchmark/bench_payload_control.py
"""
import dataclasses
import sys
import time

import numpy as np
from payload_common import amfc
from payload_common import params as schema
from payload_common import reference
from payload_common import so3
from payload_controller import config as ctrl_config
from payload_controller import payload_control as pc
from payload_controller import pinv


def _cfg(controller, **overrides):
    """The controller configuration as it flies (schema defaults), with ``overrides``."""
    cfg, _ = ctrl_config.build({**schema.defaults(), 'controller': controller})
    return dataclasses.replace(cfg, **overrides)


def _per_call_us(fn, n_calls: int = 4000, repeats: int = 5) -> float:
    best = float('inf')
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n_calls):
            fn()
        best = min(best, (time.perf_counter() - start) / n_calls)
    return best * 1e6


def main() -> int:
    dt = 0.005
    cfgs = {'paper': _cfg('paper'), 'tracking': _cfg('tracking'),
            'tracking+levant': _cfg('tracking', dxd_source='levant'),
            'tracking+exact': _cfg('tracking', pinv=dataclasses.replace(
                _cfg('tracking').pinv, formation_mode='exact')),
            'tracking+dq': _cfg('tracking', link_rate_ff=True)}
    meas = pc.PayloadMeasurement(
        pos_world=np.array([0.3, 4.0, -0.6]), vel_world=np.array([0.1, -0.1, 0.05]),
        quat_world_payload=so3.rot_to_quat(so3.euler_zyx_to_rot([0.02, -0.01, 0.1])),
        omega_body=np.array([0.01, 0.02, -0.03]))
    lines = []
    for name, cfg in cfgs.items():
        st, _ = pc.step(cfg, pc.initial_state(cfg), meas, 9.0, dt)
        lines.append(f'payload_control.step [{name}]: '
                     f'{_per_call_us(lambda: pc.step(cfg, st, meas, 9.0, dt)):.1f} us')
    a_cfg = _cfg('paper').amfc1
    a_st = amfc.initial_state(a_cfg)
    x = np.array([0.1, 0.2, 0.3])
    t_amfc = _per_call_us(lambda: amfc.step(a_cfg, a_st, x, x, x, dt))
    lines.append(f'amfc.step (n=3): {t_amfc:.1f} us')
    p_cfg = _cfg('paper').pinv
    r = so3.euler_zyx_to_rot([0.02, -0.01, 0.1])
    acc = np.array([0.3, 0.2, 0.1, 0.01, 0.02, 0.03])
    w = meas.omega_body
    lines.append(f'pinv.solve: {_per_call_us(lambda: pinv.solve(p_cfg, r, w, acc)):.1f} us')
    lines.append('pinv.solve_reference: '
                 f'{_per_call_us(lambda: pinv.solve_reference(p_cfg, r, w, acc), 500):.1f} us')
    r_cfg = reference.ReferenceConfig.paper_smooth()
    lines.append(f'reference.sample: {_per_call_us(lambda: reference.sample(r_cfg, 5.0)):.1f} us')
    sys.stdout.write('\n'.join(lines) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
