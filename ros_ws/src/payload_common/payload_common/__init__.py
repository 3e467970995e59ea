"""Shared pure-Python core: importing payload_common imports no ROS.

Rotations (``so3``), frame names (``frames``), the AMFC of Lemma-1 (``amfc``), the
reference trajectory, the parameter schema (``params``), the checks (``validate``), the
lockstep matching (``lockstep``), the CDR codec (``wire``), received values -> arrays
(``conversions``) and the topics registry (``topics``) import only numpy, scipy, yaml and
each other. ``payload_common.ros`` is the ROS side (rclpy, messages), used by nodes only.

Rule: no module outside ``payload_common.ros`` imports rclpy or a message package, and
payload_common imports none of the other packages (tests/test_architecture.py).
"""
