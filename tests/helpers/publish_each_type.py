"""Test helper process: publish one seeded instance of every custom message type, at 20 Hz,
on /interface_test/<TypeName>, until SIGINT."""
import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException

sys.path.insert(0, __file__.rsplit('/helpers/', 1)[0])
from msg_utils import CUSTOM_TYPES, fill, msg_class  # noqa: E402


def main() -> None:
    seed = int(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node('interface_test_publisher')
    pubs = []
    for name in CUSTOM_TYPES:
        msg = fill(msg_class(name)(), np.random.default_rng(seed))
        pubs.append((node.create_publisher(msg_class(name), f'/interface_test/{name}', 10), msg))
    node.create_timer(0.05, lambda: [pub.publish(msg) for pub, msg in pubs])
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
