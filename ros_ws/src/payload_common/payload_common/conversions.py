"""Received values and ROS time <-> numpy / Python (message imports only, no rclpy).

The lockstep messages travel as serialized CDR (payload_common.wire), so what a node
receives is a decoded dict of floats; :func:`finite_array` and :func:`finite_float` turn
its fields into core inputs (both defined in :mod:`payload_common.validate`, the one home
of checks, and re-exported here) and raise :class:`BadMessage` (naming the field) for a
non-finite or non-unit value, which the node then rejects and counts.

Time is integer nanoseconds of sim time, so every process computes ``t = ns * 1e-9`` from
the same integer (bit-identical across modes). Quaternions are [x, y, z, w].
"""
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion
from payload_common.validate import BadMessage, finite_array, finite_float  # noqa: F401


def array_to_quaternion(q) -> Quaternion:
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def ns_to_stamp(ns: int) -> Time:
    ns = int(ns)
    if ns < 0:
        raise ValueError(f'negative time {ns} ns')
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_to_seconds(ns: int) -> float:
    """The one conversion of sim time to seconds used by every mode."""
    return int(ns) * 1e-9
