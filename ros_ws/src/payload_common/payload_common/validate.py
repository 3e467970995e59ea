"""Argument checks shared by the cores (numpy, no ROS): the one home of every check.

Each function returns the checked value (a float, an int or a float64 array) or raises
ValueError naming the argument, with one wording everywhere:

- :func:`positive`, :func:`nonnegative`, :func:`finite` -- scalars (``> 0``, ``>= 0``,
  any finite);
- :func:`check_dt` -- a control period [s] (finite, ``> 0``);
- :func:`integer` -- an int ``>= lo`` (bools refused);
- :func:`one_of` -- a string among the allowed choices;
- :func:`finite_array` -- a float64 array of a given shape with every element finite
  (optionally ``> 0`` or read-only); :func:`finite_arrays` (and :func:`finite_fields`, on a
  dataclass's fields) -- several of those in one
  call (the per-step inputs of a core); :func:`all_finite` -- the fast element check;
  :func:`finite_mask` -- where an array is finite (missing samples of a series);
- :func:`unit_quaternion` -- a finite 4-vector of norm 1 (to 1e-6);
- :func:`spd` -- a symmetric positive-definite matrix (or a stack of them).

Received messages are checked with the same functions: ``payload_common.conversions`` turns
their ValueError into its ``BadMessage`` (a ValueError too), which a node counts and rejects.
"""
import math

import numpy as np

_F64 = np.dtype(np.float64)


def _float(name: str, value, what: str) -> float:
    if isinstance(value, bool):
        raise ValueError(f'{name} must be {what}, got {value!r}')
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be {what}, got {value!r}') from None


# The control loop calls these with Python floats some 30 times per step: ``type(v) is
# float`` skips the conversion (and its bool check) then, with the same checks after it.

def positive(name: str, value) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is finite and > 0."""
    val = value if type(value) is float else _float(name, value, 'a positive finite float')
    if not math.isfinite(val) or val <= 0.0:
        raise ValueError(f'{name} must be a positive finite float, got {value!r}')
    return val


def nonnegative(name: str, value) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is finite and >= 0."""
    val = value if type(value) is float else _float(name, value, 'a finite float >= 0')
    if not math.isfinite(val) or val < 0.0:
        raise ValueError(f'{name} must be a finite float >= 0, got {value!r}')
    return val


def finite(name: str, value) -> float:
    """``value`` as a finite float; ValueError naming ``name`` otherwise."""
    val = value if type(value) is float else _float(name, value, 'a finite float')
    if not math.isfinite(val):
        raise ValueError(f'{name} must be a finite float, got {value!r}')
    return val


def check_dt(dt) -> float:
    """A control period [s]: finite and > 0."""
    val = dt if type(dt) is float else _float('dt', dt, 'positive and finite')
    if not math.isfinite(val) or val <= 0.0:
        raise ValueError(f'dt must be positive and finite, got {dt!r}')
    return val


def integer(name: str, value, lo: int = None) -> int:
    """``value`` as an int (integral floats accepted, bools not), ``>= lo`` if given."""
    ok = not isinstance(value, bool)
    if ok:
        try:
            ok = int(value) == value
        except (TypeError, ValueError, OverflowError):
            ok = False
    if not ok or (lo is not None and int(value) < lo):
        bound = '' if lo is None else f' >= {lo}'
        raise ValueError(f'{name} must be an integer{bound}, got {value!r}')
    return int(value)


def one_of(name: str, value, choices: tuple):
    """``value`` if it is one of ``choices``; ValueError naming ``name`` otherwise."""
    if value not in choices:
        raise ValueError(f'{name} must be one of {tuple(choices)}, got {value!r}')
    return value


def is_finite(value: float) -> bool:
    """Whether the float ``value`` is finite (a test, not a check: nothing raised)."""
    return math.isfinite(value)


def floats_finite(values: tuple) -> bool:
    """Whether every element of ``values`` (a tuple of Python floats, as a decoded message
    field) is finite, by one sum (finite floats can only sum to a non-finite value by
    overflow, which this reports as not finite too: the caller's full check then tells
    which); False, not an error, for elements that are not numbers."""
    try:
        return math.isfinite(sum(values))
    except TypeError:   # not numbers (or complex): the caller's full check says what
        return False


def all_finite(arr: np.ndarray) -> bool:
    """True iff every element of the float array ``arr`` is finite.

    Fast path for the small arrays of the control loop: the sum of finite Python floats can
    only be non-finite by overflow, so a finite sum proves every element finite, and only a
    non-finite sum pays for the element-wise check (which then tells overflow from NaN/inf).
    """
    return math.isfinite(sum(arr.ravel().tolist())) or bool(np.isfinite(arr).all())


def finite_mask(arr) -> np.ndarray:
    """Element-wise finiteness of ``arr`` (a bool array of its shape): where a series is
    present. Drawing code (``payload_bringup.animation``) skips the missing (NaN) samples of
    a bag with it instead of refusing them."""
    return np.isfinite(np.asarray(arr, dtype=float))


def finite_array(name: str, value, shape: tuple = None, positive: bool = False,
                 readonly: bool = False) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (any if None) with every element finite.

    A float64 ndarray is used as is (no copy) unless ``readonly`` asks for a read-only copy.
    ``positive`` also requires every element > 0.
    """
    if type(value) is np.ndarray and (value.dtype is _F64 or value.dtype == _F64) \
            and not readonly:
        arr = value
    else:
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f'{name} must be a float array'
                             + ('' if shape is None else f' of shape {shape}')
                             + f', got {value!r}') from None
    if shape is not None and arr.shape != tuple(shape):
        raise ValueError(f'{name} must have shape {tuple(shape)}, got {arr.shape}')
    # all_finite(arr), written out: this runs some 50 times per control step
    if not (math.isfinite(sum(arr.ravel().tolist())) or bool(np.isfinite(arr).all())):
        raise ValueError(f'{name} must be finite, got {arr}')
    if positive and not bool((arr > 0.0).all()):
        raise ValueError(f'{name} must be positive, got {arr}')
    if readonly:
        arr.setflags(write=False)
    return arr


def finite_arrays(items) -> tuple:
    """:func:`finite_array` of each ``(name, value, shape)`` of ``items`` (shape a tuple), in
    one call: the checked arrays, in order.

    The same result, and on a bad input the same first ValueError, as calling
    ``finite_array(name, value, shape)`` on each in turn. The per-step inputs of a core
    (:class:`drone_agent.agent_control.AgentInputs`, ten arrays per drone) are float64
    arrays of the right shape: they are checked with one sum over all their elements (a
    finite sum proves each element finite, see :func:`all_finite`) and returned as they are;
    anything else (another type or shape, or a sum that is not finite, which may be an
    overflow of finite values) goes through :func:`finite_array` one by one.
    """
    total = 0.0
    for _name, value, shape in items:
        if type(value) is not np.ndarray or value.dtype is not _F64 or value.shape != shape:
            break
        total += sum(value.tolist() if value.ndim == 1 else value.ravel().tolist())
    else:
        if math.isfinite(total):
            return tuple([item[1] for item in items])
    return tuple([finite_array(name, value, shape) for name, value, shape in items])


def finite_fields(fields: dict, items: tuple) -> None:
    """:func:`finite_arrays` on ``fields[name]`` for each ``(name, shape)`` of ``items``,
    writing each converted array back into ``fields`` (a frozen dataclass's ``__dict__``,
    from its ``__post_init__``): the same checks, the same first error, without the
    intermediate tuples (this runs for every core input, five times per control step).
    """
    total = 0.0
    for name, shape in items:
        value = fields[name]
        if type(value) is not np.ndarray or value.dtype is not _F64 or value.shape != shape:
            break
        total += sum(value.tolist() if value.ndim == 1 else value.ravel().tolist())
    else:
        if math.isfinite(total):
            return
    for name, shape in items:
        fields[name] = finite_array(name, fields[name], shape)


UNIT_QUATERNION_TOL = 1e-6   # |norm - 1| of a unit quaternion


def unit_quaternion(name: str, value, tol: float = UNIT_QUATERNION_TOL) -> np.ndarray:
    """``value`` as a finite float64 4-vector of norm 1 to ``tol``."""
    arr = finite_array(name, value, (4,))
    norm = float(np.linalg.norm(arr))
    if abs(norm - 1.0) > tol:
        raise ValueError(f'{name} must be a unit quaternion, got norm {norm:.9g}')
    return arr


def spd(name: str, mat: np.ndarray) -> np.ndarray:
    """``mat`` ((n, n) or a stack (..., n, n)) if symmetric positive definite.

    Symmetry to ``1e-12`` of the largest entry; positive definite: every eigenvalue > 0.
    """
    mat = finite_array(name, mat)
    if mat.ndim < 2 or mat.shape[-1] != mat.shape[-2]:
        raise ValueError(f'{name} must be a square matrix, got shape {mat.shape}')
    scale = float(np.abs(mat).max()) if mat.size else 0.0
    if not np.allclose(mat, np.swapaxes(mat, -1, -2), rtol=0.0, atol=1e-12 * scale):
        raise ValueError(f'{name} must be symmetric positive definite (not symmetric)')
    if np.any(np.linalg.eigvalsh(mat) <= 0.0):
        raise ValueError(f'{name} must be symmetric positive definite')
    return mat
