"""geometry_msgs / nav_msgs / payload_msgs <-> numpy (message imports only, no rclpy).

Conventions as in :mod:`payload_common.so3`: quaternions [x, y, z, w]; arrays float64.
Time is handled as integer nanoseconds of sim time (``stamp_ns``) so that every process
computes ``t = stamp_ns * 1e-9`` from the same integer (bit-identical across modes).

Every ``*_to_array`` conversion of a received message checks that the values are finite:
:class:`BadMessage` says which field is not, and the node rejects and counts the message.
"""
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Vector3
import numpy as np


class BadMessage(ValueError):
    """A received message with a non-finite or out-of-range field."""


def _finite(values, what: str):
    for v in values:
        if not math.isfinite(v):
            raise BadMessage(f'{what} is not finite: {values}')
    return values


def vector3_to_array(v: Vector3, what: str = 'vector') -> np.ndarray:
    return np.array(_finite((v.x, v.y, v.z), what), dtype=float)


def point_to_array(p: Point, what: str = 'point') -> np.ndarray:
    return np.array(_finite((p.x, p.y, p.z), what), dtype=float)


def quaternion_to_array(q: Quaternion, what: str = 'quaternion') -> np.ndarray:
    arr = np.array(_finite((q.x, q.y, q.z, q.w), what), dtype=float)
    norm = float(np.linalg.norm(arr))
    if abs(norm - 1.0) > 1e-6:
        raise BadMessage(f'{what} is not a unit quaternion (norm {norm:.9g})')
    return arr


def array_to_vector3(a) -> Vector3:
    return Vector3(x=float(a[0]), y=float(a[1]), z=float(a[2]))


def array_to_point(a) -> Point:
    return Point(x=float(a[0]), y=float(a[1]), z=float(a[2]))


def array_to_quaternion(q) -> Quaternion:
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def stamp_ns(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    ns = int(ns)
    if ns < 0:
        raise ValueError(f'negative time {ns} ns')
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_to_seconds(ns: int) -> float:
    """The one conversion of sim time to seconds used by every mode."""
    return int(ns) * 1e-9


def finite_array(values, what: str, unit_norm: bool = False) -> np.ndarray:
    """A decoded wire field (tuple of floats) -> float64 array, checked finite.

    With ``unit_norm`` the values must be a unit quaternion (to 1e-6).
    """
    arr = np.array(_finite(values, what), dtype=float)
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
