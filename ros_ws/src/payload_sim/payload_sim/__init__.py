"""The simulator of eq. (1): payload, rigid links, quadrotor attitudes, rotors, sensors.

Rule: every module is a pure core (numpy/scipy, no rclpy, no message package), except the
node file ``sim_node.py``, which converts and calls :mod:`payload_sim.lockstep_server`. The
simulator is the only part of the graph that knows the drones' mass, inertia and positions.
Imports only ``payload_common`` among the project's packages (tests/test_architecture.py).
"""
