"""Declare the schema's parameters on a node, with descriptors (rcl_interfaces, no rclpy).

Each parameter of :data:`payload_common.params.SCHEMA` that the node's role may read is
declared with its default, description, allowed range and read-only flag. Values come from
``--params-file`` / ``-p`` overrides as usual; every value is then checked by the schema, and
an invalid one raises :class:`ParameterError` naming the parameter and its allowed range,
so the node stops at start with a clear message (and exit code 2 in ``main``).

Two things rclpy alone gets wrong for a ROS user, fixed here (tests/test_nodes.py):

- *An override on the command line is validated whether or not a parameter file is given.*
  rcl merges ``-p NAME:=VALUE`` into the parameter file's value; when the override has
  another type than the file's (``--params-file P -p duration_s:=abc``) the merge keeps
  the file's value and the bad override is lost without a word. So the ``-p`` overrides of
  the process's ``--ros-args`` (:func:`command_line_overrides`, YAML-parsed as rcl does) are
  checked by the schema before anything is declared.
- *An integer is accepted for a floating-point parameter* (``-p duration_s:=20``, or
  ``duration_s: 20`` in a file), as ROS users type it: an INTEGER (INTEGER_ARRAY) override
  of a float (float array) parameter becomes DOUBLE (DOUBLE_ARRAY) before it is declared.
  The other way round stays a type error, as in ROS (``-p seed:=1.5``).
"""
import sys

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType
import yaml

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


def command_line_overrides(argv) -> dict:
    """``{name: (value, text)}`` of the ``-p NAME:=VALUE`` / ``--param NAME:=VALUE``
    arguments inside the ``--ros-args`` sections of ``argv`` (later ones win).

    Values are parsed as YAML, as rcl parses them (``20`` int, ``20.0`` float, ``abc`` str,
    ``[1, 2]`` list). Other ROS arguments (``--params-file F``, ``-r``, ...) are skipped.
    """
    out = {}
    inside = False
    args = list(argv or ())
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and arg in ('-p', '--param') and i + 1 < len(args):
            name, sep, text = args[i + 1].partition(':=')
            if sep:
                try:
                    value = yaml.safe_load(text)
                except yaml.YAMLError:
                    value = text
                out[name] = (value, text)
            i += 1
        i += 1
    return out


def _error(spec: schema.ParamSpec, reason: str) -> ParameterError:
    text = reason if reason.startswith('parameter ') else f'parameter {spec.name!r}: {reason}'
    if spec.range_text() not in text:
        text += f' (allowed range {spec.range_text()}; {spec.description})'
    return ParameterError(text)


def _accept_integer_for_float(overrides: dict, spec: schema.ParamSpec) -> None:
    """INTEGER (array) override of a float (array) parameter -> DOUBLE (array), in place.

    The overrides are rclpy ``Parameter`` objects; their own class builds the replacement
    (this module stays free of an rclpy import, tests/test_architecture.py).
    """
    param = overrides.get(spec.name)
    if param is None:
        return
    cls, kind = type(param), param.type_.value
    default = spec.default
    if isinstance(default, float) and not isinstance(default, bool) \
            and kind == ParameterType.PARAMETER_INTEGER:
        overrides[spec.name] = cls(spec.name, cls.Type.DOUBLE, float(param.value))
    elif isinstance(default, list) and kind == ParameterType.PARAMETER_INTEGER_ARRAY:
        overrides[spec.name] = cls(spec.name, cls.Type.DOUBLE_ARRAY,
                                   [float(v) for v in param.value])


def declare_for_role(node, role: str, argv=None) -> dict:
    """Declare the role's parameters on ``node``; return the checked ``{name: value}``.

    ``argv``: the process's command line (default ``sys.argv``), whose ``-p`` overrides are
    checked first (module doc). Scalar ranges are also in the descriptors (``ros2 param
    describe`` shows them, and rclpy rejects an out-of-range ``ros2 param set``); array
    elements and everything else are checked by the schema, with the same message as in
    the in-process mode.
    """
    specs = schema.specs_for(role)
    cli = command_line_overrides(sys.argv if argv is None else argv)
    for spec in specs:
        if spec.name in cli:
            value, text = cli[spec.name]
            try:
                spec.check(value)
            except ValueError as exc:
                raise _error(spec, f'{exc} (command line -p {spec.name}:={text})') from None
    # rclpy keeps the merged --params-file / -p values in this dict (Node.__init__) and
    # reads it in declare_parameter; there is no public way to retype an override.
    overrides = getattr(node, '_parameter_overrides', None)
    values = {}
    for spec in specs:
        if isinstance(overrides, dict):
            _accept_integer_for_float(overrides, spec)
        try:
            param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        except Exception as exc:  # rclpy raises several types for bad overrides
            raise _error(spec, str(exc)) from None
        values[spec.name] = param.value
    try:
        return schema.resolve(values, role)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None


def declare_int(node, name: str, default: int, lo: int, hi: int, description: str,
                read_only: bool = False) -> int:
    """Declare one node-local integer parameter (outside the schema: a node's identity or
    launch wiring) in ``[lo, hi]``; a bad override raises :class:`ParameterError`."""
    desc = ParameterDescriptor(description=description, read_only=read_only,
                               integer_range=[IntegerRange(from_value=lo, to_value=hi, step=1)])
    try:
        return node.declare_parameter(name, default, desc).value
    except Exception as exc:  # rclpy raises several types for a bad override
        raise ParameterError(f'parameter {name}: {exc} (allowed range [{lo}, {hi}])') \
            from None
