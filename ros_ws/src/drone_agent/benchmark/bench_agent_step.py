"""Benchmark of one drone-agent control step (not a test).

Run::

    PYTHONPATH=ros_ws/src/payload_common:ros_ws/src/drone_agent \\
        python ros_ws/src/drone_agent/benchmark/bench_agent_step.py

Reports the best of several repeats of the per-call cost [us] of the pieces and of the whole
:func:`drone_agent.agent_control.step` (inputs construction included and separately), and
of the same step on the numba kernel (:func:`drone_agent.agent_compiled.step`,
``control.backend: compiled``) side by side, with the ratio. The kernel is the set-up's
ahead-of-time module when ``drone_agent_kernels`` is on the path (``source tools/env.sh``
puts the install tree there), else numba's just-in-time one (the first run compiles it).
"""
import time

from drone_agent import agent_compiled as cc
from drone_agent import agent_control as ac
from drone_agent import config as agent_config
from drone_agent import link_kf
import numpy as np
from payload_common import amfc
from payload_common import params as schema
from payload_common.so3 import exp_so3, rot_to_euler_zyx


def _time(fn, n: int, repeats: int = 5) -> float:
    """Best per-call time [us] of ``fn()`` over ``repeats`` runs of ``n`` calls.

    The minimum is the least disturbed by other load on the machine (as ``timeit``).
    """
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - t0) / n * 1e6)
    return min(runs)


def main() -> None:
    rng = np.random.default_rng(0)
    cfg, _ = agent_config.build({**schema.defaults(), 'controller': 'paper'}, 1)
    raw = dict(rel_pos_world=np.array([1.0, 0.0, -2.0]) + 0.01 * rng.normal(size=3),
               rel_acc_world=0.01 * rng.normal(size=3),
               R_world_payload=exp_so3(0.01 * rng.normal(size=3)),
               omega_payload_frd=0.01 * rng.normal(size=3),
               domega_payload_frd=0.01 * rng.normal(size=3),
               R_world_drone=exp_so3(0.1 * rng.normal(size=3)),
               omega_drone_frd=0.1 * rng.normal(size=3),
               q_des_world=np.array([-0.25, 0.0, 0.968]), dq_des_world=np.zeros(3),
               force_des=12.0)
    inputs = ac.AgentInputs(**raw)
    state = ac.initial_state(cfg)
    comp = cc.initial_state(cfg)
    for _ in range(10):
        state, _ = ac.step(cfg, state, inputs, 0.005)
        comp, _ = cc.step(cfg, comp, inputs, 0.005)
    n = 20000
    results = {
        'AgentInputs(...)': _time(lambda: ac.AgentInputs(**raw), n),
        'link_kf.step': _time(lambda: link_kf.step(
            cfg.kf, state.kf, inputs.rel_pos_world, inputs.rel_acc_world,
            inputs.R_world_payload, inputs.omega_payload_frd, inputs.domega_payload_frd,
            0.005), n),
        'amfc.step (n=3)': _time(lambda: amfc.step(cfg.amfc3, state.amfc3, np.zeros(3),
                                                   np.ones(3), np.zeros(3), 0.005), n),
        'so3.rot_to_euler_zyx': _time(lambda: rot_to_euler_zyx(inputs.R_world_drone), n),
        'differentiate (levant)': _time(lambda: ac.differentiate(
            cfg.ff4_angle, state.ff4_angle, np.ones(3), 0.005), n),
        'agent_control.step': _time(lambda: ac.step(cfg, state, inputs, 0.005), n),
        'AgentInputs + step': _time(
            lambda: ac.step(cfg, state, ac.AgentInputs(**raw), 0.005), n),
        f'agent_compiled.step ({cc.KERNELS_FROM})': _time(
            lambda: cc.step(cfg, comp, inputs, 0.005), n),
        'AgentInputs + compiled step': _time(
            lambda: cc.step(cfg, comp, ac.AgentInputs(**raw), 0.005), n),
    }
    width = max(len(k) for k in results)
    for key, val in results.items():
        # a benchmark script reports on stdout by design
        print(f'{key:<{width}}  {val:7.1f} us')  # noqa: T201
    compiled = results[f'agent_compiled.step ({cc.KERNELS_FROM})']
    print(f'compiled / reference step: {compiled / results["agent_control.step"]:.3f}')  # noqa


if __name__ == '__main__':
    main()
