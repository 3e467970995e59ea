"""Generic helpers for message tests: fill any rclpy message with seeded values and turn
rclpy and rosbags messages into comparable plain Python trees."""
import importlib

import numpy as np

CUSTOM_TYPES = ['PayloadState', 'RelativeMeasurement', 'LinkSetpoint', 'DroneCommand',
                'SimStatus', 'RejectCount', 'PayloadRadio', 'NodeTiming', 'CommandStatus']

_INT_RANGES = {'uint8': (0, 255), 'octet': (0, 255), 'uint16': (0, 65535),
               'uint32': (0, 2 ** 32 - 1), 'uint64': (0, 2 ** 63 - 1), 'int8': (-128, 127),
               'int16': (-2 ** 15, 2 ** 15 - 1), 'int32': (-2 ** 31, 2 ** 31 - 1),
               'int64': (-2 ** 62, 2 ** 62)}


def msg_class(name: str, package: str = 'payload_msgs'):
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _value(typ: str, rng: np.random.Generator):
    if typ in ('double', 'float'):
        v = float(rng.normal() * 10.0)
        return float(np.float32(v)) if typ == 'float' else v
    if typ in _INT_RANGES:
        lo, hi = _INT_RANGES[typ]
        return int(rng.integers(lo, hi, endpoint=True))
    if typ == 'boolean':
        return bool(rng.integers(0, 2))
    if typ == 'string':
        return ''.join(rng.choice(list('abcxyz_/ 019'), size=int(rng.integers(0, 12))))
    return None


def fill(msg, rng: np.random.Generator):
    """Set every field of an rclpy message (recursively) to a seeded random value."""
    for name, typ in msg.get_fields_and_field_types().items():
        base = typ.split('<')[0]
        if base.startswith('sequence') or typ.endswith(']'):
            inner = typ[typ.index('<') + 1:typ.rindex('>')] if base.startswith('sequence') \
                else typ[:typ.index('[')]
            size = typ[typ.index('[') + 1:-1] if typ.endswith(']') else ''
            count = int(size) if size.isdigit() else int(rng.integers(0, 5))  # fixed or not
            values = [_value(inner, rng) for _ in range(count)]
            setattr(msg, name, values)
        elif _value(base, rng) is not None:
            setattr(msg, name, _value(base, rng))
        else:
            fill(getattr(msg, name), rng)
    return msg


def to_tree(msg):
    """Plain nested dict of an rclpy message or a rosbags message dataclass."""
    if hasattr(msg, 'get_fields_and_field_types'):
        names = list(msg.get_fields_and_field_types())
    elif hasattr(msg, '__dataclass_fields__'):
        names = [n for n in msg.__dataclass_fields__ if n != '__msgtype__']
    else:
        if isinstance(msg, (bytes, bytearray)):
            return list(msg)
        if hasattr(msg, 'tolist'):
            return msg.tolist()
        if isinstance(msg, (list, tuple)) or type(msg).__name__ == 'array':
            return [to_tree(v) for v in msg]
        return msg
    return {n: to_tree(getattr(msg, n)) for n in names}
