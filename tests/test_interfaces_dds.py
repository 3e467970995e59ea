"""Two processes on one loopback DDS domain: every custom message type arrives intact."""
import sys
import time

import numpy as np
import pytest

from msg_utils import CUSTOM_TYPES, fill, msg_class

pytestmark = [pytest.mark.ros, pytest.mark.graph]


def test_each_type_crosses_process_boundary(processes, rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    seed = 7
    helper = __file__.rsplit('/', 1)[0] + '/helpers/publish_each_type.py'
    processes.start('publisher', [sys.executable, helper, str(seed)])
    node = rclpy.create_node('interface_test_subscriber', context=rclpy_context)
    received = {}
    for name in CUSTOM_TYPES:
        node.create_subscription(msg_class(name), f'/interface_test/{name}',
                                 lambda m, n=name: received.setdefault(n, m), 10)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    deadline = time.monotonic() + 20.0
    while len(received) < len(CUSTOM_TYPES) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
        assert not processes.failed(), processes.procs[0].log_text()
    node.destroy_node()
    assert sorted(received) == sorted(CUSTOM_TYPES)
    for name in CUSTOM_TYPES:
        expected = fill(msg_class(name)(), np.random.default_rng(seed))
        assert received[name] == expected, name
