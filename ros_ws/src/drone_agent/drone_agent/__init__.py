"""One drone's onboard agent: link Kalman filter (Lemma-4), AMFC-3, eq. (5), AMFC-4.

Rule: every module is a pure core (numpy/filterpy, no rclpy, no message package), except the
node file ``drone_agent_node.py``, which converts and calls :func:`agent_control.step`. An
agent sees only its own onboard measurements, its own set-point and what the payload
transmits: never a drone's mass, inertia or position (the parameter roles of
``payload_common.params``). Imports only ``payload_common`` among the project's packages
(tests/test_architecture.py).
"""
