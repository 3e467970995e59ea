"""Argument checks shared by the cores and the received-message checks (no ROS): one wording
everywhere."""
import math

import numpy as np


def positive(name: str, value) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is finite and > 0."""
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a positive finite float, got {value!r}') from None
    if not math.isfinite(val) or val <= 0.0:
        raise ValueError(f'{name} must be a positive finite float, got {value!r}')
    return val


def check_dt(dt) -> float:
    """A control period [s]: finite and > 0."""
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0.0:
        raise ValueError(f'dt must be positive and finite, got {dt!r}')
    return dt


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
