"""Fast CDR encode/decode of the graph's fixed-layout messages (no ROS import).

Why: in rclpy, building a message object and publishing it costs ~35 us and deserialising
one ~50 us, which at 200 Hz x ~25 messages per step is most of the graph's CPU on a 2-core
machine. These messages are flat (a header, fixed arrays of float64, at most one more
string), so they are encoded here with one ``struct`` call into the exact bytes rclpy would
produce (XCDR1, little endian), published as serialized bytes and received with
``raw=True`` subscriptions. ``tests/test_wire.py`` checks byte equality with rclpy's
serializer and round trips through rosbags.

Layout rules (OMG CDR / XCDR1 little endian, as Fast DDS writes it): a 4-byte encapsulation
header ``00 01 00 00``; then each primitive aligned to its own size (max 8) relative to the
first byte after the encapsulation header; a string is a uint32 length (including the NUL),
the characters and a NUL; fixed arrays are their elements back to back.

A :class:`Codec` is built from a field list: ``('stamp',)`` (int32 sec, uint32 nanosec),
``('str', name)``, ``('u8', name)``, ``('u64', name)``, ``('f64', name, count)``.
:meth:`Codec.encode` takes a dict of values (strings as ``str``; float arrays as sequences)
and returns bytes; :meth:`Codec.decode` returns a dict, tolerating other string lengths
than the template's (the layout is re-derived from the actual strings). Missing float
fields encode as zeros.
"""
from __future__ import annotations

import struct

ENCAPSULATION = b'\x00\x01\x00\x00'
_SIZES = {'u8': 1, 'u32': 4, 'i32': 4, 'u64': 8, 'f64': 8}
_CODES = {'u8': 'B', 'u32': 'I', 'i32': 'i', 'u64': 'Q', 'f64': 'd'}


class WireError(ValueError):
    """Bytes that do not decode as the expected message."""


def _pad(offset: int, align: int) -> int:
    return (-offset) % align


class Codec:
    """Encoder/decoder of one flat message type (see module doc)."""

    def __init__(self, type_name: str, fields: list) -> None:
        self.type_name = type_name
        self.fields = [tuple(f) for f in fields]
        self._cache: dict = {}

    # The struct format for given string lengths (each string's byte length incl. NUL).
    def _format(self, str_lens: tuple) -> tuple:
        key = str_lens
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        fmt = ['<4s']
        off = 0
        plan = []  # (kind, name, count)
        lens = iter(str_lens)
        for f in self.fields:
            kind = f[0]
            if kind == 'stamp':
                items = [('i32', 'sec', 1), ('u32', 'nanosec', 1)]
            elif kind == 'str':
                n = next(lens)
                pad = _pad(off, 4)
                fmt.append(f'{pad}x' if pad else '')
                off += pad
                fmt.append(f'I{n}s')
                off += 4 + n
                plan.append(('str', f[1], n))
                continue
            elif kind == 'f64':
                items = [('f64', f[1], f[2])]
            else:
                items = [(kind, f[1], 1)]
            for k, name, count in items:
                size = _SIZES[k]
                pad = _pad(off, size)
                if pad:
                    fmt.append(f'{pad}x')
                    off += pad
                fmt.append(f'{count}{_CODES[k]}' if count > 1 else _CODES[k])
                off += size * count
                plan.append((k, name, count))
        result = (struct.Struct(''.join(fmt)), plan)
        self._cache[key] = result
        return result

    def encode(self, values: dict) -> bytes:
        """Encode ``values`` (str fields as str; missing f64 fields are zeros)."""
        strs = [values.get(f[1], '').encode() + b'\x00' for f in self.fields if f[0] == 'str']
        packer, plan = self._format(tuple(len(s) for s in strs))
        args = [ENCAPSULATION]
        it = iter(strs)
        for kind, name, count in plan:
            if kind == 'str':
                s = next(it)
                args += [len(s), s]
            elif count > 1:
                seq = values.get(name)
                if seq is None:
                    args += [0.0] * count
                else:
                    if len(seq) != count:
                        raise WireError(f'{self.type_name}.{name}: expected {count} values, '
                                        f'got {len(seq)}')
                    args += [float(v) for v in seq]
            elif kind == 'f64':
                args.append(float(values.get(name, 0.0)))
            else:
                args.append(int(values.get(name, 0)))
        return packer.pack(*args)

    def _string_lengths(self, data: bytes) -> tuple:
        """Walk the layout to find each string's length in ``data``."""
        lens = []
        off = 0
        body = memoryview(data)[4:]
        for f in self.fields:
            kind = f[0]
            if kind == 'stamp':
                off += 8
            elif kind == 'str':
                off += _pad(off, 4)
                if off + 4 > len(body):
                    raise WireError(f'{self.type_name}: truncated at a string')
                n = struct.unpack_from('<I', body, off)[0]
                lens.append(n)
                off += 4 + n
            else:
                size = _SIZES[kind]
                off += _pad(off, size) + size * (f[2] if kind == 'f64' else 1)
        return tuple(lens)

    def decode(self, data: bytes) -> dict:
        """Decode CDR bytes into ``{field: value}`` (f64 arrays as tuples)."""
        if len(data) < 4 or bytes(data[:2]) != b'\x00\x01':
            raise WireError(f'{self.type_name}: not little-endian CDR')
        packer, plan = self._format(self._string_lengths(data))
        if len(data) < packer.size:
            raise WireError(f'{self.type_name}: {len(data)} bytes, expected {packer.size}')
        raw = packer.unpack_from(data)
        out = {}
        i = 1
        for kind, name, count in plan:
            if kind == 'str':
                out[name] = raw[i + 1][:-1].decode(errors='replace')
                i += 2
            elif count > 1:
                out[name] = raw[i:i + count]
                i += count
            else:
                out[name] = raw[i]
                i += 1
        return out


_HEADER = [('stamp',), ('str', 'frame_id')]

PAYLOAD_STATE = Codec('payload_msgs/msg/PayloadState', _HEADER + [
    ('u64', 'step'), ('f64', 'position', 3), ('f64', 'orientation', 4),
    ('f64', 'velocity_world', 3), ('f64', 'acceleration_world', 3),
    ('f64', 'angular_velocity_body', 3), ('f64', 'angular_acceleration_body', 3)])

RELATIVE_MEASUREMENT = Codec('payload_msgs/msg/RelativeMeasurement', _HEADER + [
    ('u64', 'step'), ('u8', 'drone_index'), ('f64', 'relative_position_world', 3),
    ('f64', 'relative_acceleration_world', 3)])

LINK_SETPOINT = Codec('payload_msgs/msg/LinkSetpoint', _HEADER + [
    ('u64', 'step'), ('u8', 'drone_index'), ('f64', 'q_des_world', 3),
    ('f64', 'dq_des_world', 3), ('f64', 'force_des', 1)])

DRONE_COMMAND = Codec('payload_msgs/msg/DroneCommand', _HEADER + [
    ('u64', 'step'), ('u8', 'drone_index'), ('f64', 'thrust', 1), ('f64', 'torque_body', 3),
    ('f64', 'force_des_world', 3), ('f64', 'attitude_des_euler', 3),
    ('f64', 'q_hat_world', 3), ('f64', 'dq_hat_world', 3)])

PAYLOAD_RADIO = Codec('payload_msgs/msg/PayloadRadio', _HEADER + [
    ('u64', 'seq'), ('u64', 'step'), ('u8', 'drone_index'), ('f64', 'position', 3),
    ('f64', 'orientation', 4), ('f64', 'velocity_world', 3), ('f64', 'acceleration_world', 3),
    ('f64', 'angular_velocity_body', 3), ('f64', 'angular_acceleration_body', 3),
    ('f64', 'q_des_world', 3), ('f64', 'dq_des_world', 3), ('f64', 'force_des', 1)])

IMU = Codec('sensor_msgs/msg/Imu', _HEADER + [
    ('f64', 'orientation', 4), ('f64', 'orientation_covariance', 9),
    ('f64', 'angular_velocity', 3), ('f64', 'angular_velocity_covariance', 9),
    ('f64', 'linear_acceleration', 3), ('f64', 'linear_acceleration_covariance', 9)])

ODOMETRY = Codec('nav_msgs/msg/Odometry', _HEADER + [
    ('str', 'child_frame_id'), ('f64', 'position', 3), ('f64', 'orientation', 4),
    ('f64', 'pose_covariance', 36), ('f64', 'linear', 3), ('f64', 'angular', 3),
    ('f64', 'twist_covariance', 36)])

POSE_STAMPED = Codec('geometry_msgs/msg/PoseStamped', _HEADER + [
    ('f64', 'position', 3), ('f64', 'orientation', 4)])

CLOCK = Codec('rosgraph_msgs/msg/Clock', [('stamp',)])

ALL = {c.type_name: c for c in (PAYLOAD_STATE, RELATIVE_MEASUREMENT, LINK_SETPOINT,
                                PAYLOAD_RADIO, DRONE_COMMAND, IMU, ODOMETRY, POSE_STAMPED, CLOCK)}


def stamp_fields(ns: int) -> dict:
    """``{'sec', 'nanosec'}`` of integer nanoseconds."""
    ns = int(ns)
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


def stamp_ns(values: dict) -> int:
    return int(values['sec']) * 1_000_000_000 + int(values['nanosec'])
