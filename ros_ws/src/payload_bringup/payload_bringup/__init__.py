"""Bring-up: ``./fly`` (graph, in-process, separate hosts), the recorder, the bag layer
(flight log, contract, writer, reader), the analysis and the report.

Rule: the top of the dependency chain (it may import every package, none imports it). ROS
is imported only by the node files (``*_node.py``: recorder, fault scheduler) and the
launcher ``graph``, which watches the flight; every other module runs without rclpy
(tests/test_architecture.py).
"""
