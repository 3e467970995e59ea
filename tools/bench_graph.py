#!/usr/bin/env python3
"""Benchmark of the distributed graph, measured side by side in one invocation.

Prints, for the paper scenario at the configured control rate (200 Hz):

1. the DDS hop bound: ping-pong round trips per second between two rclpy processes
   (200-byte serialized messages, RELIABLE, the nodes' executor), so one hop takes half a
   round trip; a lockstep step needs three hops in sequence (simulator -> controller ->
   agents -> simulator), hence ``hop-bound step rate = 2 * round trips/s / 3``;
2. the graph (./fly --mode graph, recorder included): real-time factor, steps/s, its ratio
   to the hop bound, the per-step round trip from measurements to the four commands
   (median, p99) and the CPU per step of every process;
3. the in-process run of the same scenario (one process, no DDS): real-time factor, and
   from its per-component breakdown the compute on one step's critical path (simulator
   advance and measurement, controller, one agent: they depend on each other in sequence),
   which bounds the graph at ``1 / (hop time + critical compute)`` whatever DDS does;
4. with ``--baseline`` (default on), the graph once more in the same invocation with the
   settings this project used before (default scheduling policy, /clock every step), so
   the effect of ``PAYLOAD_SCHED_POLICY=batch`` and ``sim.clock_period_steps`` is a ratio
   measured side by side. The two graph runs alternate ``--repeats`` times.

Run: ``source tools/env.sh && python tools/bench_graph.py [--duration 20] [--repeats 2]``.
"""
import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAYLOAD = b'\x00\x01\x00\x00' + bytes(196)


def _node_loop(role: str, n: int) -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt8MultiArray
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE)
    rclpy.init()
    node = rclpy.create_node(f'bench_{role}')
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    if role == 'echo':
        pub = node.create_publisher(UInt8MultiArray, '/bench/pong', qos)
        node.create_subscription(UInt8MultiArray, '/bench/ping', pub.publish, qos, raw=True)
        deadline = time.monotonic() + 120
        while rclpy.ok() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        return
    pub = node.create_publisher(UInt8MultiArray, '/bench/ping', qos)
    got = []
    node.create_subscription(UInt8MultiArray, '/bench/pong', got.append, qos, raw=True)
    while pub.get_subscription_count() == 0 or node.count_publishers('/bench/pong') == 0:
        executor.spin_once(timeout_sec=0.1)
    time.sleep(1.0)
    times = []
    for i in range(n + 50):
        t0 = time.perf_counter()
        pub.publish(PAYLOAD)
        while not got:
            executor.spin_once(timeout_sec=1.0)
        got.clear()
        if i >= 50:
            times.append(time.perf_counter() - t0)
    total = sum(times)
    times.sort()
    print(yaml.safe_dump({'round_trips_per_s': len(times) / total,
                          'rtt_median_ms': 1e3 * times[len(times) // 2],
                          'rtt_p99_ms': 1e3 * times[int(0.99 * len(times))]}))


def ping_pong(n: int, domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    echo = subprocess.Popen([sys.executable, __file__, '--role', 'echo'], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out = subprocess.run([sys.executable, __file__, '--role', 'ping', '--n', str(n)],
                             env=env, capture_output=True, text=True, timeout=120, check=True)
    finally:
        echo.terminate()
        echo.wait(10)
    return yaml.safe_load(out.stdout)


def _fly_graph(flat: dict, env: dict, domain: int) -> tuple:
    """One ./fly graph run with extra environment; (summary.yaml, exit code)."""
    from payload_bringup import graph
    saved = {k: os.environ.get(k) for k in [*env, 'ROS_DOMAIN_ID']}
    os.environ.update(env, ROS_DOMAIN_ID=str(domain))
    try:
        with tempfile.TemporaryDirectory() as tmp:
            bag = pathlib.Path(tmp) / 'bag'
            code = graph.fly(flat, [], {}, bag, progress=False)
            summary = yaml.safe_load((pathlib.Path(str(bag) + '_run') /
                                      'summary.yaml').read_text())
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return summary, code


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, help='sim seconds')
    parser.add_argument('--controller', default='tracking')
    parser.add_argument('--pings', type=int, default=3000)
    parser.add_argument('--repeats', type=int, default=1, help='graph runs per setting')
    parser.add_argument('--no-baseline', dest='baseline', action='store_false',
                        help='skip the side-by-side run with the former settings')
    parser.add_argument('--role', choices=('echo', 'ping'), help=argparse.SUPPRESS)
    parser.add_argument('--n', type=int, default=3000, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role:
        _node_loop(args.role, args.n)
        return 0
    from payload_bringup import fly
    from payload_common import params
    flat = params.load_files([fly.default_params_file()],
                             {'duration_s': args.duration, 'controller': args.controller})
    domain = os.getpid() % 80 + 10
    pp = ping_pong(args.pings, domain)
    rate_hz = flat['rate_hz']
    settings = {'graph': ({}, {})}
    if args.baseline:
        settings['baseline (SCHED_OTHER, /clock every step)'] = (
            {'sim.clock_period_steps': 1}, {'PAYLOAD_SCHED_POLICY': 'other'})
    runs = {name: [] for name in settings}
    for rep in range(args.repeats):
        for name, (over, env) in settings.items():
            runs[name].append(_fly_graph({**flat, **over}, env, domain + 1 + rep))
    sys.path.insert(0, str(ROOT / 'tools'))
    import bench_inprocess
    inproc = bench_inprocess.measure(ROOT / 'ros_ws' / 'src', 1, args.duration)
    bd = {k: v[0] for k, v in inproc['breakdown_us'].items()}
    critical_us = bd['advance'] + bd['measure'] + bd['controller_inputs'] + \
        bd['controller_step'] + bd['agent_inputs'] + bd['agent_step']
    hop_bound = 2.0 * pp['round_trips_per_s'] / 3.0
    hop_us = 1e6 / hop_bound
    print(f'control rate {rate_hz:g} Hz, {args.duration:g} s of the paper scenario '
          f'({args.controller}), machine load {os.getloadavg()[0]:.2f}')
    print(f'DDS ping-pong (2 processes, 200 B, RELIABLE): {pp["round_trips_per_s"]:.0f} '
          f'round trips/s, RTT median {pp["rtt_median_ms"]:.3f} ms, p99 {pp["rtt_p99_ms"]:.3f}'
          f' ms -> hop-bound lockstep rate {hop_bound:.0f} steps/s '
          f'({hop_bound / rate_hz:.2f}x real time; {hop_us:.0f} us of hops per step)')
    for name, summaries in runs.items():
        for summary, code in summaries:
            steps_s = summary['sim_s'] * rate_hz / summary['wall_s']
            total = sum(summary['cpu_ms_per_step'].values())
            print(f'{name} (exit {code}): {steps_s:.0f} steps/s = {steps_s / rate_hz:.2f}x '
                  f'real time = {steps_s / hop_bound:.3f} of the hop bound; step round trip '
                  f'median {summary["latency_median_ms"]:.2f} ms, p99 '
                  f'{summary["latency_p99_ms"]:.2f} ms')
            print('  CPU per step [ms]: ' + ', '.join(
                f'{k} {v:.2f}' for k, v in summary['cpu_ms_per_step'].items()) +
                f'; all {total:.2f} ms on {os.cpu_count()} cores (CPU bound '
                f'{os.cpu_count() / total * 1e3:.0f} steps/s)')
    print(f'in-process: {inproc["steps"][0]} steps, {inproc["wall_per_step"][0] * 1e6:.0f} us '
          f'per step = {inproc["dt"] / inproc["wall_per_step"][0]:.2f}x real time')
    ctl_us = bd['controller_inputs'] + bd['controller_step']
    agent_us = bd['agent_inputs'] + bd['agent_step']
    print(f'critical path compute per step (in-process breakdown: advance {bd["advance"]:.0f}'
          f' + measure {bd["measure"]:.0f} + controller {ctl_us:.0f} + one agent '
          f'{agent_us:.0f} us) = {critical_us:.0f} us '
          f'-> graph bound with free hops {1e6 / critical_us:.0f} steps/s '
          f'({hop_us / critical_us:.2f} of the hop bound), with the hops '
          f'{1e6 / (critical_us + hop_us):.0f} steps/s ({hop_us / (critical_us + hop_us):.2f} of '
          f'the hop bound)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
