"""Declare the schema's parameters on a node, with descriptors (no rclpy import here).

Each parameter of :data:`payload_common.params.SCHEMA` that the node's role may read is
declared with its default, description, allowed range and read-only flag. Values come from
``--params-file`` / ``-p`` overrides as usual; every value is then checked by the schema, and
an invalid one raises :class:`ParameterError` naming the parameter and its allowed range,
so the node stops at start with a clear message (and a non-zero exit code in ``main``).
"""
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from payload_common import params as schema


class ParameterError(ValueError):
    """An invalid parameter value given to a node."""


def _descriptor(spec: schema.ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    desc.additional_constraints = f'allowed range {spec.range_text()}'
    lo = -float('inf') if spec.lo is None else float(spec.lo)
    hi = float('inf') if spec.hi is None else float(spec.hi)
    if isinstance(spec.default, bool) or spec.lo is None and spec.hi is None:
        return desc
    if isinstance(spec.default, int):
        desc.integer_range = [IntegerRange(from_value=int(max(lo, -2 ** 62)),
                                           to_value=int(min(hi, 2 ** 62)), step=0)]
    elif isinstance(spec.default, float):
        desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    return desc


def declare_for_role(node, role: str) -> dict:
    """Declare the role's parameters on ``node``; return the checked ``{name: value}``.

    Scalar ranges are also in the descriptors (``ros2 param describe`` shows them, and
    rclpy rejects an out-of-range ``ros2 param set``); array elements and everything else
    are checked by the schema, with the same message as in the in-process mode.
    """
    values = {}
    for spec in schema.specs_for(role):
        desc = _descriptor(spec)
        try:
            param = node.declare_parameter(spec.name, spec.default, desc)
        except Exception as exc:  # rclpy raises several types for bad overrides
            raise ParameterError(f'parameter {spec.name!r}: {exc} (allowed range '
                                 f'{spec.range_text()}; {spec.description})') from None
        values[spec.name] = param.value
    try:
        return schema.resolve(values, role)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
