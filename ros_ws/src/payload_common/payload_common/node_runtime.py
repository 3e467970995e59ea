"""What every node of the graph shares on the ROS side: QoS, main loop, rejection counter.

This is the one ROS-layer module of payload_common (it imports rclpy; cores never import
it). Nodes call :func:`run` from their ``main``:

- the node is constructed after ``rclpy.init``; an invalid configuration (ParameterError or
  ValueError from the cores' validation) is logged as fatal and exits with code 2;
- it is spun by rclpy's EventsExecutor (C++ event queue, much cheaper per message than the
  SingleThreadedExecutor) in a ``spin_once`` loop (its ``spin()`` busy-waits in rclpy
  7.1.6), until shutdown or until the node's ``done`` attribute becomes true;
- SIGINT/SIGTERM (ExternalShutdownException in Jazzy) and KeyboardInterrupt end it cleanly;
  the exit code is the node's ``exit_code`` attribute (0 by default).
"""
from payload_msgs.msg import RejectCount
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from payload_common.ros_params import ParameterError

# Lockstep topics: RELIABLE (a step must not be lost), volatile, KEEP_LAST 1000. The depth
# is the slack of a slow reader: the lockstep partners are never more than one step behind,
# but the recorder may lag on a loaded machine, and a RELIABLE KEEP_LAST writer drops
# samples older than its depth for a reader that has not acknowledged them (5 s at 200 Hz).
LOCKSTEP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE)


class RejectCounter:
    """Counts rejected input messages; logs (throttled) and publishes ``~/rejected``."""

    def __init__(self, node, stamp_fn=None) -> None:
        self._node = node
        self._pub = node.create_publisher(RejectCount, '~/rejected', 10)
        self._stamp_fn = stamp_fn or (lambda: node.get_clock().now().to_msg())
        self.count = 0

    def __call__(self, topic: str, reason: str) -> None:
        self.count += 1
        self._node.get_logger().warning(f'rejected input ({topic}): {reason}',
                                        throttle_duration_sec=2.0)
        msg = RejectCount(node=self._node.get_fully_qualified_name(),
                          rejected_messages=self.count, last_topic=topic,
                          last_reason=reason[:200])
        msg.header.stamp = self._stamp_fn()
        self._pub.publish(msg)


def run(node_factory, name: str, args=None) -> int:
    """Init, construct, spin and shut down one node; return its exit code (module doc)."""
    rclpy.init(args=args)
    try:
        node = node_factory()
    except (ParameterError, ValueError) as exc:
        rclpy.logging.get_logger(name).fatal(f'invalid configuration: {exc}')
        rclpy.try_shutdown()
        return 2
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while rclpy.ok(context=node.context) and not getattr(node, 'done', False):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        code = int(getattr(node, 'exit_code', 0) or 0)
        if hasattr(node, 'close'):
            node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return code
