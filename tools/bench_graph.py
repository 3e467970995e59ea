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
3. the in-process run of the same scenario (one process, no DDS): real-time factor.

Run: ``source tools/env.sh && python tools/bench_graph.py [--duration 20]``.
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, help='sim seconds')
    parser.add_argument('--controller', default='tracking')
    parser.add_argument('--pings', type=int, default=3000)
    parser.add_argument('--role', choices=('echo', 'ping'), help=argparse.SUPPRESS)
    parser.add_argument('--n', type=int, default=3000, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role:
        _node_loop(args.role, args.n)
        return 0
    from payload_bringup import fly, graph, inprocess
    from payload_common import params
    flat = params.load_files([fly.default_params_file()],
                             {'duration_s': args.duration, 'controller': args.controller})
    domain = os.getpid() % 80 + 10
    pp = ping_pong(args.pings, domain)
    with tempfile.TemporaryDirectory() as tmp:
        bag = pathlib.Path(tmp) / 'bag'
        os.environ['ROS_DOMAIN_ID'] = str(domain + 1)
        code = graph.fly(flat, [], {}, bag, progress=False)
        summary = yaml.safe_load((pathlib.Path(str(bag) + '_run') / 'summary.yaml').read_text())
    log = inprocess.run(flat)
    rate_hz = flat['rate_hz']
    graph_steps_s = summary['steps'] / summary['wall_s']
    hop_bound = 2.0 * pp['round_trips_per_s'] / 3.0
    print(f'control rate {rate_hz:g} Hz, {args.duration:g} s of the paper scenario '
          f'({args.controller}), machine load {os.getloadavg()[0]:.2f}')
    print(f'DDS ping-pong (2 processes, 200 B, RELIABLE): {pp["round_trips_per_s"]:.0f} '
          f'round trips/s, RTT median {pp["rtt_median_ms"]:.3f} ms, p99 {pp["rtt_p99_ms"]:.3f}'
          f' ms -> hop-bound lockstep rate {hop_bound:.0f} steps/s '
          f'({hop_bound / rate_hz:.2f}x real time)')
    print(f'graph (exit {code}): {graph_steps_s:.0f} steps/s = '
          f'{graph_steps_s / rate_hz:.2f}x real time = {graph_steps_s / hop_bound:.2f} of the '
          f'hop bound; step round trip median {summary["latency_median_ms"]:.2f} ms, p99 '
          f'{summary["latency_p99_ms"]:.2f} ms')
    print('graph CPU per step [ms]: ' + ', '.join(
        f'{k} {v:.2f}' for k, v in summary['cpu_ms_per_step'].items()))
    total = sum(summary['cpu_ms_per_step'].values())
    print(f'graph CPU per step, all processes: {total:.2f} ms on {os.cpu_count()} cores '
          f'(CPU bound: {os.cpu_count() / total * 1e3:.0f} steps/s)')
    print(f'in-process: {log.steps} steps in {log.wall_s:.2f} s = '
          f'{log.steps / log.wall_s / rate_hz:.2f}x real time; graph / in-process = '
          f'{graph_steps_s * log.wall_s / log.steps:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
