"""Argument checks shared by the cores (numpy-free, no ROS): one wording everywhere."""
import math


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
