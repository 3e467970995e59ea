"""Received values and sim time -> numpy / Python (pure: no ROS, no message import).

The lockstep messages travel as serialized CDR (payload_common.wire), so what a node
receives is a decoded dict of floats; :func:`finite_array` and :func:`finite_float` turn
its fields into core inputs and raise :class:`BadMessage` (naming the field) for a
non-finite or non-unit value, which the node then rejects and counts.

Time is integer nanoseconds of sim time, so every process computes ``t = ns * 1e-9`` from
the same integer (bit-identical across modes). Quaternions are [x, y, z, w]. The message
half (numpy -> message objects) is :mod:`payload_common.ros.conversions`.
"""
import math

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


def ns_to_seconds(ns: int) -> float:
    """The one conversion of sim time to seconds used by every mode."""
    return int(ns) * 1e-9
