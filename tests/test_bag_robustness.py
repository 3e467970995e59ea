"""The recorder's bag survives its end: SIGINT closes it completely, SIGKILL loses only the
messages after the last flushed chunk, and the loss is measured in sim seconds.

Each test flies the real graph (controller, four agents, simulator: graph.start_graph) with a
recorder started here, so that its flush period can be set; a small watcher node follows
/clock to know how far the simulator had got when the signal was sent.
"""
import json
import os
import pathlib
import signal
import time

import numpy as np
import pytest

from payload_bringup import analyze, bagread, fly, graph, report
from payload_bringup.processes import ros_args
from payload_common import params, wire

pytestmark = [pytest.mark.ros, pytest.mark.graph]
NS = 1_000_000_000
LOCKSTEP_TOPICS = ['/clock', '/payload/state', '/sim/payload/odom', '/payload/reference'] + [
    f'/drone_{i}/{t}' for i in range(1, 5)
    for t in ('relative_measurement', 'imu', 'link_setpoint', 'cmd')] + [
    f'/sim/drone_{i}/odom' for i in range(1, 5)]


class _ClockWatch:
    """Follows /clock (published once per step here: sim.clock_period_steps = 1)."""

    def __init__(self, context):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        self.node = rclpy.create_node('clock_watch', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.t_ns = None
        self.first = None   # (monotonic, t_ns) of the first clock seen
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(Clock, '/clock', self._on_clock, qos, raw=True)

    def _on_clock(self, data: bytes) -> None:
        self.t_ns = wire.stamp_ns(wire.CLOCK.decode(data))
        if self.first is None:
            self.first = (time.monotonic(), self.t_ns)

    def spin_until(self, t_s: float, timeout_s: float, procs) -> None:
        deadline = time.monotonic() + timeout_s
        while self.t_ns is None or self.t_ns < t_s * NS:
            assert time.monotonic() < deadline, f'sim did not reach t = {t_s} s'
            dead = [p.name for p in procs if p.popen.poll() is not None]
            assert not dead, f'processes ended early: {dead}'
            self.executor.spin_once(timeout_sec=0.05)

    def drain(self) -> int:
        """Take every /clock already delivered; return the latest stamp [ns]."""
        for _ in range(1000):
            before = self.t_ns
            self.executor.spin_once(timeout_sec=0.0)
            if self.t_ns == before:
                break
        return self.t_ns

    def real_time_factor(self) -> float:
        t0, ns0 = self.first
        return (self.t_ns - ns0) / NS / max(time.monotonic() - t0, 1e-9)


def _fly_with_recorder(processes, tmp_path, flush_period_s=None):
    """Recorder (optional flush period) + the graph of ./fly, 60 s of the paper scenario."""
    # /clock every step: it is how these tests follow the simulator (_ClockWatch), and the
    # contiguity checks then cover /clock like every other lockstep topic.
    flat = params.load_files([fly.default_params_file()], {'duration_s': 60.0, 'seed': 0,
                                                           'sim.clock_period_steps': 1})
    params_file = graph.write_params_file(flat, tmp_path / 'params.yaml')
    bag = tmp_path / 'bag'
    over = {'use_sim_time': True, 'bag_path': str(bag), 'topics': graph.contract_topics()}
    if flush_period_s is not None:
        over['flush_period_s'] = float(flush_period_s)
    recorder = processes.start_node('recorder', 'payload_bringup', 'recorder_node',
                                    ros_args(overrides=over))
    graph.start_graph(processes, params_file, None, recorder=False, observers=1)
    return recorder, bag


def _bag_store(reader):
    """A rosbags type store built from the bag's own message definitions."""
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    store = get_typestore(Stores.EMPTY)
    types = {}
    for conn in reader.connections:
        types.update(get_types_from_msg(conn.msgdef.data, conn.msgtype))
    store.register(types)
    return store


def _assert_contiguous(stamps_by_topic: dict, max_spread: int = 100) -> int:
    """Every lockstep topic has each step 0..K once (K its last); return the smallest K.

    The topics' last steps may differ: each DDS writer delivers asynchronously (Fast DDS's
    publication thread), so at the instant the recorder stops, some topics' latest
    samples are still on their way; measured up to 33 steps (0.17 s) apart on a loaded
    2-core machine, 1-2 steps when it is quiet, once 47 steps in a full CI run. Default
    bound 100 steps (0.5 s); ``max_spread=None`` checks only that no topic has a gap."""
    lasts = []
    for topic in LOCKSTEP_TOPICS:
        t = np.unique(np.asarray(stamps_by_topic[topic], dtype=np.int64))
        steps = t // 5_000_000
        assert steps[0] == 0 and np.all(np.diff(steps) == 1), f'{topic}: gap in the steps'
        lasts.append(int(steps[-1]))
    if max_spread is not None:
        assert max(lasts) - min(lasts) <= max_spread, lasts
    return min(lasts)


def test_sigint_to_the_recorder_gives_a_complete_bag(processes, rclpy_context, tmp_path):
    """SIGINT mid-flight: exit 0, metadata.yaml written, rosbags reads every message
    (metadata count == messages read, each one deserializes), no step missing up to the
    end, and the end is where the simulator was at the signal."""
    from rosbags.rosbag2 import Reader
    watch = _ClockWatch(rclpy_context)
    recorder, bag = _fly_with_recorder(processes, tmp_path)
    watch.spin_until(2.0, 120.0, processes.procs)
    t_sig = watch.drain()
    os.kill(recorder.pid, signal.SIGINT)
    assert recorder.popen.wait(10.0) == 0, recorder.log_text()
    assert (bag / 'metadata.yaml').is_file()
    stamps: dict = {t: [] for t in LOCKSTEP_TOPICS}
    n = 0
    with Reader(bag) as reader:
        store = _bag_store(reader)
        for conn, _ts, data in reader.messages():
            msg = store.deserialize_cdr(data, conn.msgtype)
            n += 1
            if conn.topic in stamps:
                stamp = msg.clock if conn.topic == '/clock' else msg.header.stamp
                stamps[conn.topic].append(stamp.sec * NS + stamp.nanosec)
        assert n == reader.message_count > 0
    # Where each topic ends depends on what DDS had delivered to the recorder when the
    # signal came (a loaded machine: up to a few tenths of a second): not checked here;
    # what is checked is that what was recorded is complete and readable.
    last = _assert_contiguous(stamps, max_spread=None)
    series, info = analyze.load_series(bag)
    assert info['reader'] == 'rosbag2' and info['n_steps'] >= last + 1
    assert 0 < last * 5e-3 <= t_sig / NS + 0.05, (last, t_sig)


def _kill_and_measure(processes, rclpy_context, tmp_path, flush_period_s, kill_at_s):
    watch = _ClockWatch(rclpy_context)
    recorder, bag = _fly_with_recorder(processes, tmp_path, flush_period_s)
    watch.spin_until(kill_at_s, 120.0, processes.procs)
    t_kill = watch.drain()
    os.kill(recorder.pid, signal.SIGKILL)
    rtf = watch.real_time_factor()
    assert recorder.popen.wait(5.0) == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    series, info = analyze.load_series(bag)
    assert info['reader'] == 'mcap-stream'
    (rec,) = info['recovery']
    # The file ends at a chunk boundary (chunks are written whole): a clean end of file.
    assert not rec['complete'] and rec['chunks'] >= 1 and rec['error'] == 'EndOfFile', rec
    raw, _ = bagread.read_raw(bag)
    stamps = {t: [wire.stamp_ns(wire.ALL[m].decode(d)) for d in datas]
              for t, (m, datas) in raw.items() if t in LOCKSTEP_TOPICS}
    last = _assert_contiguous(stamps)
    assert info['n_steps'] >= last + 1
    loss_s = t_kill / NS - series.t[-1]
    result = {'flush_period_s': flush_period_s, 'kill_at_s': t_kill / NS,
              'last_recovered_s': float(series.t[-1]), 'loss_sim_s': float(loss_s),
              'real_time_factor': rtf, 'loss_wall_s': float(loss_s / rtf),
              'chunks': rec['chunks'], 'file_bytes': rec['file_size']}
    print('SIGKILL', json.dumps(result))
    log = os.environ.get('PAYLOAD_KILL_LOG')
    if log:
        with open(log, 'a') as f:
            f.write(json.dumps(result) + '\n')
    m = report.report(bag, figures=False, out_dir=tmp_path / 'report')
    assert m is not None
    assert 'truncated bag' in (tmp_path / 'report' / 'report.md').read_text()
    return result


def test_sigkill_of_the_recorder_loses_little(processes, rclpy_context, tmp_path):
    """SIGKILL mid-flight (default flush period): analyze reads the bag up to its last
    complete chunk, every step up to there is complete, and little sim time is lost:
    measured 0.015-0.135 s (0.1 s flush period x real-time factor 1.1-1.4, plus what the
    recorder had not yet taken); the bound leaves room for a loaded machine."""
    result = _kill_and_measure(processes, rclpy_context, tmp_path, None, 2.5)
    # Slightly negative when the recorder is ahead of this test's own view of /clock.
    assert -0.1 <= result['loss_sim_s'] < 1.0, result


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get('PAYLOAD_KILL_LOG'),
                    reason='a measurement (bags/README.md): PAYLOAD_KILL_LOG=file runs it')
@pytest.mark.parametrize('flush_period_s', [0.5, 0.1, 0.05])
@pytest.mark.parametrize('kill_at_s', [2.0, 3.33])
def test_sigkill_loss_by_flush_period(processes, rclpy_context, tmp_path, flush_period_s,
                                      kill_at_s):
    """The measurement behind bags/README.md (PAYLOAD_KILL_LOG=file collects the figures):
    the loss is about flush_period_s x real-time factor, plus the recorder's backlog (once
    0.465 s at 0.05 s early in a flight, on a loaded 2-core machine: hence the margin)."""
    result = _kill_and_measure(processes, rclpy_context, tmp_path, flush_period_s, kill_at_s)
    bound = flush_period_s * max(result['real_time_factor'], 1.0) * 1.5 + 0.5
    assert 0.0 <= result['loss_sim_s'] < bound, result


def test_flush_period_must_be_in_range(node_env):
    import subprocess
    from payload_bringup.processes import resolve_executable
    bag = pathlib.Path(node_env['ROS_LOG_DIR']).parent / 'never'
    proc = subprocess.run([str(resolve_executable('payload_bringup', 'recorder_node', node_env)),
                           *ros_args(overrides={'bag_path': str(bag), 'flush_period_s': 0.0})],
                          env=node_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert 'flush_period_s must be in (0, 10] s' in proc.stdout + proc.stderr
    assert not bag.exists()
