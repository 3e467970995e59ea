"""Received values and ROS time <-> numpy / Python (message imports only, no rclpy).

The lockstep messages travel as serialized CDR (payload_common.wire), so what a node
receives is a decoded dict of floats; :func:`finite_array` and :func:`finite_float` turn
its fields into core inputs and raise :class:`BadMessage` (naming the field) for a
non-finite or non-unit value, which the node then rejects and counts.

Time is integer nanoseconds of sim time, so every process computes ``t = ns * 1e-9`` from
the same integer (bit-identical across modes). Quaternions are [x, y, z, w].
"""
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion
import numpy as np


class BadMessage(ValueError):
    """A received message with a non-finite or out-of-range field."""


def finite_array(values, what: str, unit_norm: bool = False) -> np.ndarray:
    """A decoded field (sequence of floats) -> float64 array, checked finite.

    With ``unit_norm`` the values must be a unit quaternion (to 1e-6).
    """
    for v in values:
        if not math.isfinite(v):
            raise BadMessage(f'{what} is not finite: {values}')
    arr = np.array(values, dtype=float)
    if unit_norm:
        norm = float(np.linalg.norm(arr))
        if abs(norm - 1.0) > 1e-6:
            raise BadMessage(f'{what} is not a unit quaternion (norm {norm:.9g})')
    return arr


def finite_float(value, what: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise BadMessage(f'{what} is not finite: {value}')
    return value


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
