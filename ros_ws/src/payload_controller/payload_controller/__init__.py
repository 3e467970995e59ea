"""The payload-level controller: P loops, AMFC-1/AMFC-2 and the extended PINV (Lemmas 2-3).

Rule: every module is a pure core (numpy, no rclpy, no message package), except the node
file ``controller_node.py``, which converts and calls :func:`payload_control.step`. Imports
only ``payload_common`` among the project's packages (tests/test_architecture.py).
"""
