"""Record topics to a rosbag2 MCAP bag with rosbags (rosbag2 is not available as a wheel).

Subscribes with ``raw=True`` (CDR bytes go to the bag untouched) to the ``topics`` list (the
graph's contract, so nothing is missed at start-up) and, with ``discover``, to every other
topic that appears; QoS from the registry (payload_common.topics), ``topics.LOCKSTEP`` for
unknown topics. Bag timestamps: the node's clock when a message is taken (sim time), read
once per poll (one executor thread: /clock cannot advance during a poll).

Polling: the subscriptions belong to a second node that no executor spins; a steady timer
takes everything queued every ``poll_period_s`` (DDS keeps receiving into the readers'
KEEP_LAST 1000 histories): the recorder wakes 20 times a second, not ~25 times per lockstep
step (docs/results.md); bag timestamps come in batches. A poll's batch goes to the chunk at
once (``mcap_append``: the bytes of rosbags' ``Writer.write``, at a fraction of its cost).

Durability: the MCAP chunk is closed and the file flushed every ``flush_period_s`` (under
1 ms each): a SIGKILL loses that much wall time plus one poll (0.035-0.165 s of sim time,
tests/test_bag_robustness.py, bags/README.md); SIGINT/SIGTERM close the bag (metadata.yaml),
no message taken lost (``node_runtime.stop_on_signals``). With ``stop_on_finish`` the
recorder ends ``drain_s`` after /sim/status reports ``finished``. Start-up: once every
topic of ``topics`` has a matched publisher (checked every 20 ms: step 0 waits for it), it
says so on ``/recorder/ready``. Parameters: bag_path (required), topics ('name:pkg/msg/Type'),
discover, poll/flush_period_s, drain_s, stop_on_finish, timing (lockstep | realtime: QoS).
"""
import pathlib
import signal
import time

import rclpy
from payload_bringup import bagio, mcap_append
from payload_common import topics
from payload_common.ros.node_runtime import run, stop_on_signals
from payload_common.ros.topics import msg_class, publisher, qos_profile
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosbags.rosbag2 import StoragePlugin, Writer
from std_msgs.msg import String


class RecorderNode(Node):
    """Record topics to MCAP (see module doc)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('recorder', **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ('bag_path', ''), ('topics', [topics.topic(topics.CLOCK).entry]),
            ('discover', True), ('flush_period_s', 0.1), ('drain_s', 1.0),
            ('stop_on_finish', True), ('poll_period_s', 0.05), ('timing', 'lockstep'))}
        for pname in ('flush_period_s', 'poll_period_s'):
            if not 0.0 < p[pname] <= 10.0:
                raise ValueError(f'{pname} must be in (0, 10] s, got {p[pname]}')
        if not (bag_path := p['bag_path']):
            raise ValueError('parameter bag_path is required (a directory that does not exist)')
        if pathlib.Path(bag_path).exists():
            raise ValueError(f'bag_path {bag_path} exists already: rosbag2 bags are new folders')
        self._discover, self._drain_s, self._timing = p['discover'], p['drain_s'], p['timing']
        topics.recorder_qos(topics.CLOCK, self._timing)  # checks the timing's name
        self._stop_on_finish, self._store = p['stop_on_finish'], bagio.typestore()
        self._writer = Writer(bag_path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._appender = mcap_append.ChunkAppender.for_writer(self._writer)
        self._connections, self._subs = {}, {}   # topic -> subscription (None: not recordable)
        self._sub_node = rclpy.create_node('recorder_subscriptions', context=self.context,
                                           namespace=self.get_namespace())
        self._pub_ready = publisher(self, topics.RECORDER_READY)
        self.count, self.finished_at, self.done = 0, None, False
        for entry in p['topics']:   # 'name:type'
            self._add_topic(*entry.partition(':')[::2])
        self._required = [s for s in self._subs.values() if s is not None]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.2, self._on_timer, clock=steady)
        self._ready_timer = self.create_timer(0.02, self._announce, clock=steady)
        self.create_timer(p['flush_period_s'], self.flush, clock=steady)
        self.create_timer(p['poll_period_s'], self._poll, clock=steady)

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
        qos = qos_profile(topics.recorder_qos(name, self._timing))
        self._connections[name] = conn  # the callback is never called (module doc)
        sub = self._sub_node.create_subscription(cls, name, lambda _data: None, qos, raw=True)
        self._subs[name] = sub

    def _poll(self) -> None:
        """Take every message queued on every subscription; write them (module doc)."""
        now, batch = self.get_clock().now().nanoseconds, []
        try:
            for name, conn in self._connections.items():
                sub = self._subs[name]
                with sub.handle:
                    while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                        batch.append((conn, taken[0]))
                        if name == topics.SIM_STATUS:
                            self._on_status(conn, taken[0])
        finally:   # what was taken is written, whatever ended the poll
            mcap_append.write_messages(self._writer, self._appender, batch, now)
            self.count += len(batch)

    def _on_status(self, conn, data: bytes) -> None:
        if self._stop_on_finish and self.finished_at is None and \
                self._store.deserialize_cdr(data, conn.msgtype).finished:
            self.finished_at = time.monotonic()

    def _announce(self) -> None:
        if all(s.get_publisher_count() > 0 for s in self._required):
            self._ready_timer.cancel()
            self._pub_ready.publish(String(data=self.get_fully_qualified_name()))
            self.get_logger().info(f'recording {len(self._required)} topics: all matched')

    def _on_timer(self) -> None:
        if self._discover:
            for name, types in self.get_topic_names_and_types():
                if name not in self._subs and types:
                    self._add_topic(name, types[0])
        if self.finished_at is not None and not self.done and \
                time.monotonic() - self.finished_at >= self._drain_s:
            self.get_logger().info(f'simulation finished; {self.count} messages recorded')
            self.done = True

    def flush(self) -> None:
        """Close the pending MCAP chunk and flush the file (bounded loss on SIGKILL)."""
        storage = None if self._writer is None else self._writer.storage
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
    raise SystemExit(run(lambda: stop_on_signals(RecorderNode()), 'recorder', args))
