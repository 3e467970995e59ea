"""Record topics to a rosbag2 MCAP bag with rosbags (rosbag2 is not available as a wheel).

Subscribes with ``raw=True`` (the serialized CDR bytes go to the bag untouched) to a fixed
list of topics (the graph's contract, so nothing is missed at start-up) and, when
``discover`` is true, to every other topic that appears. Bag timestamps are the node's clock
when the message is taken, i.e. sim time with ``use_sim_time``.

Polling, not one callback per message: the subscriptions belong to a second node that no
executor spins, and a steady timer takes everything queued on every subscription every
``poll_period_s`` of wall time (default 0.05 s). DDS still receives each message as it is
sent (into the reader's history, RELIABLE KEEP_LAST 1000: 5 s at 200 Hz), but the recorder's
main thread wakes 20 times a second instead of ~25 times per lockstep step, so it no longer
takes the cores from the lockstep nodes (docs/results.md). The price: bag timestamps come
in batches (every message taken in one poll has about the same sim time; analysis uses the
header stamps), and a SIGKILL loses up to ``poll_period_s`` more.

Durability of the bag: the MCAP chunk is closed and the file flushed every
``flush_period_s`` of wall time (its own steady timer), so a SIGKILL loses about that much
wall time of messages plus up to one ``poll_period_s`` (times the real-time factor in sim
time; 0.1 s with 0.05 s polls lost 0.035-0.165 s of sim time, tests/test_bag_robustness.py
and bags/README.md); SIGINT/SIGTERM close the bag
properly (metadata.yaml written). A flush costs well under 1 ms (one chunk record, its
message indexes and a write(2); about 1 kB of index per chunk). With ``stop_on_finish``
the recorder ends by itself ``drain_s`` after the simulator reports ``finished`` on /sim/status.

Start-up handshake: once every topic of ``topics`` has a matched publisher (the reader's
own match count, the only reliable sign that no message will be missed), the recorder
publishes its name once on ``/recorder/ready`` (std_msgs/String, TRANSIENT_LOCAL); the
simulator waits for ``sim.wait_extra_subscribers`` such messages before step 0.

Parameters: bag_path (string, required), topics (string array, 'name:pkg/msg/Type'),
discover (bool), poll_period_s, flush_period_s, drain_s, stop_on_finish.
QoS: RELIABLE, KEEP_LAST 1000 (TRANSIENT_LOCAL for /tf_static).
"""
import importlib
import pathlib
import signal
import time

import rclpy
from payload_bringup import bagio
from payload_common.node_runtime import run
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import StoragePlugin, Writer
from std_msgs.msg import String

RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def msg_class(type_name: str):
    """'pkg/msg/Name' -> the rclpy message class."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class RecorderNode(Node):
    """Record topics to MCAP (see module doc)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('recorder', **kwargs)
        bag_path = self.declare_parameter('bag_path', '').value
        topics = self.declare_parameter('topics', ['/clock:rosgraph_msgs/msg/Clock']).value
        self._discover = self.declare_parameter('discover', True).value
        self._flush_period_s = self.declare_parameter('flush_period_s', 0.1).value
        self._drain_s = self.declare_parameter('drain_s', 1.0).value
        self._stop_on_finish = self.declare_parameter('stop_on_finish', True).value
        self._poll_period_s = self.declare_parameter('poll_period_s', 0.05).value
        for pname, value in (('flush_period_s', self._flush_period_s),
                             ('poll_period_s', self._poll_period_s)):
            if not 0.0 < value <= 10.0:
                raise ValueError(f'{pname} must be in (0, 10] s, got {value}')
        if not bag_path:
            raise ValueError('parameter bag_path is required (a directory that does not exist)')
        if pathlib.Path(bag_path).exists():
            raise ValueError(f'bag_path {bag_path} exists already: rosbag2 bags are new folders')
        self._store = bagio.typestore()
        self._writer = Writer(bag_path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections = {}
        self._subs = {}     # topic -> subscription (None: a type that cannot be recorded)
        self._sub_node = rclpy.create_node('recorder_subscriptions', context=self.context,
                                           namespace=self.get_namespace())
        self._required = []
        self._ready_sent = False
        self._pub_ready = self.create_publisher(String, '/recorder/ready', LATCHED_QOS)
        self.count = 0
        self.finished_at = None
        self.done = False
        for entry in topics:
            name, _, type_name = entry.partition(':')
            self._add_topic(name, type_name)
            if self._subs.get(name) is not None:
                self._required.append(self._subs[name])
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.2, self._on_timer, clock=steady)
        self.create_timer(self._flush_period_s, self.flush, clock=steady)
        self.create_timer(self._poll_period_s, self._poll, clock=steady)

    def _add_topic(self, name: str, type_name: str) -> None:
        if name in self._subs:
            return
        try:
            cls = msg_class(type_name)
            conn = self._writer.add_connection(name, type_name, typestore=self._store)
        except (ImportError, AttributeError, ValueError, KeyError) as exc:
            self.get_logger().warning(f'not recording {name} ({type_name}): {exc}')
            self._subs[name] = None
            return
        qos = LATCHED_QOS if name == '/tf_static' else RECORD_QOS
        self._connections[name] = conn
        # The callback is never called: no executor spins _sub_node (module doc).
        sub = self._sub_node.create_subscription(cls, name, lambda _data: None, qos, raw=True)
        self._subs[name] = sub

    def _poll(self) -> None:
        """Take every message queued on every subscription (module doc)."""
        for name, sub in self._subs.items():
            if sub is None:
                continue
            conn = self._connections[name]
            with sub.handle:
                while True:
                    taken = sub.handle.take_message(sub.msg_type, True)
                    if taken is None:
                        break
                    self._on_message(conn, name, taken[0])

    def _on_message(self, conn, name: str, data: bytes) -> None:
        self._writer.write(conn, self.get_clock().now().nanoseconds, data)
        self.count += 1
        if name == '/sim/status' and self._stop_on_finish and self.finished_at is None:
            msg = self._store.deserialize_cdr(data, 'payload_msgs/msg/SimStatus')
            if msg.finished:
                self.finished_at = time.monotonic()

    def _on_timer(self) -> None:
        if not self._ready_sent and all(s.get_publisher_count() > 0 for s in self._required):
            self._ready_sent = True
            self._pub_ready.publish(String(data=self.get_fully_qualified_name()))
            self.get_logger().info(f'recording {len(self._required)} topics: all matched')
        if self._discover:
            for name, types in self.get_topic_names_and_types():
                if name not in self._subs and types:
                    self._add_topic(name, types[0])
        now = time.monotonic()
        if (self.finished_at is not None and now - self.finished_at >= self._drain_s
                and not self.done):
            self.get_logger().info(f'simulation finished; {self.count} messages recorded')
            self.done = True

    def flush(self) -> None:
        """Close the pending MCAP chunk and flush the file (bounded loss on SIGKILL)."""
        if self._writer is None:
            return
        storage = self._writer.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
        if storage is not None and storage.bio is not None:
            storage.bio.flush()

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml. Further SIGINT/SIGTERM are ignored
        while closing: a second Ctrl-C must not leave a bag without its metadata."""
        if self._writer is not None:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            try:
                self._poll()  # what arrived since the last poll
            except Exception as exc:  # noqa: BLE001 - a context shut down by the signal
                self.get_logger().warning(f'last poll before closing the bag failed: {exc}')
            self._writer.close()
            self._writer = None


def main(args=None) -> None:
    raise SystemExit(run(RecorderNode, 'recorder', args))
