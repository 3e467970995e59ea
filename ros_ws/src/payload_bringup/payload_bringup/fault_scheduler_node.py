"""The radio-outage scheduler: follows sim time on ``/clock`` and switches nftables outages.

A test-harness process of ``./fly --hosts netns --radio-outage ...`` (not part of the
vehicles' graph), started on the ``world`` host. At each ``/clock`` sample it asks the
pure :class:`payload_bringup.faults.OutageSchedule` which radio links must be out and runs
the ``nft`` commands in the run's bridge namespace; each change is appended (sim time,
drone, start/end, wall time) as one JSON line to ``--log``. Once its /clock subscription
has matched the simulator it says so on /graph/ready (the simulator's
``sim.wait_observers``). Runs until SIGINT/SIGTERM.

Usage: ``python -m payload_bringup.fault_scheduler_node --bridge-ns NS --log FILE
--outage [I:]T:D [--outage ...] [--wall-per-sim X]``
"""
from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import time

from payload_bringup import faults
from payload_common import topics


class Nft:
    """One ``nft -i`` in the bridge namespace, fed a line per command (about a millisecond
    per change instead of a process start); its output goes to ``out_path``."""

    def __init__(self, bridge_ns: str, out_path: str) -> None:
        self.out_path = out_path
        self._out = open(out_path, 'w')
        self.proc = subprocess.Popen(['ip', 'netns', 'exec', bridge_ns, 'nft', '-i'],
                                     stdin=subprocess.PIPE, stdout=self._out,
                                     stderr=subprocess.STDOUT, text=True)

    def run(self, lines) -> None:
        self.proc.stdin.write(''.join(line + '\n' for line in lines))
        self.proc.stdin.flush()

    def close(self) -> str:
        """End nft; return its output (empty when every command succeeded)."""
        try:
            self.proc.stdin.close()
            self.proc.wait(10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
        self._out.close()
        with open(self.out_path) as f:
            return f.read().strip()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='fault_scheduler')
    parser.add_argument('--bridge-ns', required=True)
    parser.add_argument('--log', required=True)
    parser.add_argument('--outage', action='append', default=[])
    parser.add_argument('--drones', type=int, default=4)
    parser.add_argument('--wall-per-sim', type=float, default=1.0,
                        help='wall seconds per sim second (1 / sim.realtime_factor)')
    args = parser.parse_args(argv)
    schedule = faults.OutageSchedule([faults.parse_outage(o, args.drones)
                                      for o in args.outage], args.drones, args.wall_per_sim)

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from payload_common.ros import node_runtime
    from payload_common.ros.topics import publisher, subscription
    from std_msgs.msg import String

    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node('fault_scheduler')
    log = open(args.log, 'a', buffering=1)
    nft = Nft(args.bridge_ns, args.log + '.nft.txt')

    sim = {'t_s': -1.0}

    def check() -> None:
        t_s = sim['t_s']
        wall_s = time.monotonic()
        changes = schedule.update(t_s, wall_s)
        if not changes:
            return
        nft.run([faults.outage_command(d, started) for d, started in changes])
        for drone, started in changes:
            log.write(json.dumps({'sim_s': round(t_s, 6), 'drone': drone,
                                  'event': 'start' if started else 'end',
                                  'wall_s': round(wall_s, 3)}) + '\n')
        node.get_logger().info(f'radio outage {"started" if changes[0][1] else "ended"} '
                               f'for drones {[d for d, _ in changes]} at sim {t_s:.3f} s')

    def on_clock(msg) -> None:
        sim['t_s'] = msg.clock.sec + msg.clock.nanosec * 1e-9
        check()

    clock_sub = subscription(node, topics.CLOCK, on_clock)   # the registry's /clock
    # The simulator waits for this word before step 0 (sim.wait_observers): sent once the
    # /clock subscription has matched the simulator's publisher.
    ready_pub, ready = publisher(node, topics.GRAPH_READY), {'sent': False}

    def announce() -> None:
        if not ready['sent'] and clock_sub.get_publisher_count() > 0:
            ready_pub.publish(String(data=node.get_fully_qualified_name()))
            ready['sent'] = True
    stop = {'now': False}

    def on_signal(*_):
        stop['now'] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        while not stop['now'] and rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.02)
            announce()
            check()  # wall-clock end of an outage while sim time stalls (lockstep)
    except ExternalShutdownException:
        pass
    finally:
        errors = nft.close()
        log.close()
        node.destroy_node()
        node_runtime.shutdown()
    if errors:
        print(f'fault_scheduler: nft said: {errors}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
