"""``~/timing``: a node's :class:`payload_common.timing.TimingStats` as payload_msgs/NodeTiming,
about once per second of wall time (QoS EVENTS), and once more at :meth:`TimingPublisher.close`
if the node's context is still up (after SIGINT/SIGTERM rclpy has shut it down already, so
the last figures of a node stopped by a signal are those of the last second; the simulator
also publishes when its run finishes)."""
from payload_msgs.msg import NodeTiming
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType

from payload_common import topics
from payload_common.ros.topics import qos_profile

PERIOD_S = 1.0  # [s] wall time between two ~/timing messages


class TimingPublisher:
    """Publishes ``stats`` of ``node`` (``timing``: the graph's mode; ``stamp_ns()``: sim
    time of the newest sample used)."""

    def __init__(self, node, stats, timing: str, stamp_ns) -> None:
        self._node, self._stats, self._timing, self._stamp_ns = node, stats, timing, stamp_ns
        self._pub = node.create_publisher(NodeTiming, '~/timing', qos_profile(topics.EVENTS))
        node.create_timer(PERIOD_S, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def publish(self) -> None:
        s = self._stats.summary()
        msg = NodeTiming(node=self._node.get_fully_qualified_name(), timing=self._timing,
                         samples=s['samples'])
        ns = int(self._stamp_ns() or 0)
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10 ** 9, ns % 10 ** 9
        msg.latency_median_ms, msg.latency_p99_ms, msg.latency_max_ms = s['latency_ms']
        names = list(s['ages_ms'])
        msg.input_names = names
        msg.input_age_median_ms = [s['ages_ms'][n][0] for n in names]
        msg.input_age_p99_ms = [s['ages_ms'][n][1] for n in names]
        msg.input_age_max_ms = [s['ages_ms'][n][2] for n in names]
        msg.counter_names = list(s['counters'])
        msg.counter_values = [int(v) for v in s['counters'].values()]
        self._pub.publish(msg)

    def close(self) -> None:
        """The last message, when the context still allows it (module doc).

        rclpy's signal handler shuts the context down from its own thread, so it can go
        between the ``ok()`` check and the write: that write then fails ("publisher's
        context is invalid") and is dropped, as if the check had said no (it did exit a
        controller with code 1 at the end of a flight that had flown)."""
        if not self._node.context.ok():
            return
        try:
            self.publish()
        except RCLError:
            if self._node.context.ok():
                raise
