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

from payload_common import validate


class BadMessage(ValueError):
    """A received message with a non-finite or out-of-range field."""


def finite_array(values, what: str, unit_norm: bool = False) -> np.ndarray:
    """A decoded field (sequence of floats) -> float64 array, checked finite
    (``validate.finite_array``); with ``unit_norm`` a unit quaternion
    (``validate.unit_quaternion``). BadMessage names the field.

    A decoded field is a tuple of Python floats (``payload_common.wire``): a finite sum proves
    every element finite (``validate.floats_finite``), and the norm of a quaternion is taken
    on the floats, so the array is made once and the checks cost no numpy call (the nodes
    convert some 10 fields per message). Anything else, or a field that fails a check, takes
    ``validate``'s path, which raises its own error.
    """
    if type(values) is tuple and validate.floats_finite(values) and (not unit_norm or (
            len(values) == 4 and abs(math.sqrt(sum([v * v for v in values])) - 1.0)
            <= validate.UNIT_QUATERNION_TOL)):
        return np.array(values, dtype=float)
    try:
        if unit_norm:
            return validate.unit_quaternion(what, values)
        return validate.finite_array(what, values)
    except ValueError as exc:
        raise BadMessage(str(exc)) from None


def finite_float(value, what: str) -> float:
    """A decoded scalar field -> float, checked finite (``validate.finite``)."""
    try:
        return validate.finite(what, value)
    except ValueError as exc:
        raise BadMessage(str(exc)) from None


def ns_to_seconds(ns: int) -> float:
    """The one conversion of sim time to seconds used by every mode."""
    return int(ns) * 1e-9
