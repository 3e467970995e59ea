#!/usr/bin/env python3
"""One agent's Python per lockstep step, from its three messages' bytes to the command's
bytes (``drone_agent.agent_endpoint``): the fast path against the general path of the same
law, alternating in one process (best of ``--repeats`` runs of ``--steps`` steps each).

Run: ``source tools/env.sh && python ros_ws/src/drone_agent/benchmark/bench_agent_endpoint.py``
"""
import argparse
import math
import time

from drone_agent import agent_endpoint as ae
from drone_agent import agent_runner as ar
from drone_agent import config as agent_config
from drone_agent import radio_fallback as rf
import numpy as np
from payload_common import params as schema
from payload_common import wire

DT_NS = 5_000_000


def _endpoint(fast: bool, controller: str) -> ae.AgentEndpoint:
    flat = {**schema.defaults(), 'controller': controller}
    cfg, dt = agent_config.build(flat, 1)
    runner = ar.AgentRunner(cfg, dt, rf.build(flat), ar.LOCKSTEP)
    if not fast:
        runner.flat = None
    return ae.AgentEndpoint(runner, 1, DT_NS)


def _steps(n: int) -> list:
    """``n`` steps of drone 1's three messages: hanging 2 m below its joint, small noise."""
    rng = np.random.default_rng(0)
    link = np.array([-0.25, 0.0, math.sqrt(1 - 0.25 ** 2)])
    out = []
    for k in range(n):
        head = {**wire.stamp_fields(k * DT_NS), 'frame_id': 'world_ned'}
        noise = rng.normal(size=(6, 3)) * 0.01
        quat = np.array([0.0, 0.0, 0.0, 1.0])
        out.append({
            'relative': wire.RELATIVE_MEASUREMENT.encode({
                **head, 'step': k, 'drone_index': 1,
                'relative_position_world': np.array([1.0, 0.0, 0.0]) - 2 * link + noise[0],
                'relative_acceleration_world': noise[1]}),
            'imu': wire.IMU.encode({**head, 'frame_id': 'drone_1/base_link_frd',
                                    'orientation': quat,
                                    'angular_velocity': noise[2]}),
            'radio': wire.PAYLOAD_RADIO.encode({
                **head, 'seq': k, 'step': k, 'drone_index': 1, 'orientation': quat,
                'acceleration_world': noise[3], 'angular_velocity_body': noise[4],
                'q_des_world': link + noise[5], 'force_des': 14.0})})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--controller', default='tracking')
    args = ap.parse_args()
    steps = _steps(args.steps)
    best = {True: [], False: []}
    for _ in range(args.repeats):
        for fast in (True, False):
            ep = _endpoint(fast, args.controller)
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
