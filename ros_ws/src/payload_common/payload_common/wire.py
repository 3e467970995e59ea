"""The one CDR codec of the graph's fixed-layout messages (no ROS import).

Used by the nodes (one message at a time, ``struct``), and by the bag writer and the bag
reader (many messages at once, numpy: :meth:`Codec.encode_array`, :meth:`Codec.decode_array`);
both follow the one layout walk :meth:`Codec._walk`. ``tests/test_wire.py`` checks every
codec's field list against the message definitions (the primitive types in definition order,
from rosbags' type store of ROS 2 Jazzy and the project's .msg files), byte equality with
rclpy's serializer and rosbags', and the array path against the scalar one.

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
``('str', name)``, ``('u8', name)``, ``('u32', name)``, ``('u64', name)``,
``('f64', name, count)``. A message with several stamps names them ``('stamp', prefix)``
(fields ``<prefix>sec``, ``<prefix>nanosec``); ``t_ns`` of the array path sets them all, and
the first one is the decoded ``t_ns``. A sequence of a fixed length is its uint32 count and
the elements' fields written out (:func:`tf_message`).
:meth:`Codec.encode` takes a dict of values (strings as ``str``; float arrays as sequences)
and returns bytes; :meth:`Codec.decode` returns a dict, tolerating other string lengths
than the template's (the layout is re-derived from the actual strings). Missing float
fields encode as zeros.
"""
from __future__ import annotations

import math
import struct

import numpy as np

ENCAPSULATION = b'\x00\x01\x00\x00'
_SIZES = {'u8': 1, 'u32': 4, 'i32': 4, 'u64': 8, 'f64': 8}
_CODES = {'u8': 'B', 'u32': 'I', 'i32': 'i', 'u64': 'Q', 'f64': 'd'}
_DTYPES = {'u8': 'u1', 'u32': '<u4', 'i32': '<i4', 'u64': '<u8', 'f64': '<f8'}
_U32 = struct.Struct('<I')
_ZEROS: dict = {}   # count -> (0.0,) * count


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
        self._str_names = [f[1] for f in self.fields if f[0] == 'str']
        # The offset (after the encapsulation header) of the uint32 length of the one string
        # of a message with exactly one (the header's frame_id): the same in every message.
        self._one_string = None
        if len(self._str_names) == 1:
            self._one_string = next(off for kind, _n, _c, off in self._walk((1,))[1]
                                    if kind == 'str') - 4

    def _walk(self, str_lens: tuple) -> tuple:
        """``(size, [(kind, name, count, offset)])`` for given string byte lengths (incl. NUL).

        The one home of the layout rules (module doc). ``offset`` counts from the first byte
        of the message (the encapsulation header is bytes 0-3); for a string it is the
        offset of its uint32 length. The stamp is the two items ``sec``, ``nanosec``.
        """
        items = []
        off = 0
        lens = iter(str_lens)
        for f in self.fields:
            kind = f[0]
            if kind == 'str':
                n = next(lens)
                off += _pad(off, 4)
                items.append(('str', f[1], n, 4 + off))
                off += 4 + n
                continue
            if kind == 'stamp':
                pre = f[1] if len(f) > 1 else ''
                parts = [('i32', pre + 'sec', 1), ('u32', pre + 'nanosec', 1)]
            elif kind == 'f64':
                parts = [('f64', f[1], f[2])]
            else:
                parts = [(kind, f[1], 1)]
            for k, name, count in parts:
                size = _SIZES[k]
                off += _pad(off, size)
                items.append((k, name, count, 4 + off))
                off += size * count
        return 4 + off, items

    # The struct format for given string lengths (each string's byte length incl. NUL).
    def _format(self, str_lens: tuple) -> tuple:
        key = str_lens
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        _size, items = self._walk(str_lens)
        fmt = ['<4s']
        end = 4
        plan = []  # (kind, name, count)
        for kind, name, count, off in items:
            if off > end:
                fmt.append(f'{off - end}x')
            if kind == 'str':
                fmt.append(f'I{count}s')
                end = off + 4 + count
            else:
                fmt.append(f'{count}{_CODES[kind]}' if count > 1 else _CODES[kind])
                end = off + _SIZES[kind] * count
            plan.append((kind, name, count))
        packer = struct.Struct(''.join(fmt))
        result = (packer, plan, *self._generate(packer, plan))
        self._cache[key] = result
        return result

    def _generate(self, packer: struct.Struct, plan: list) -> tuple:
        """``(encode(values, strs), decode(data))`` for one layout: the loops over ``plan``
        written out once as Python source (one ``struct`` call and one dict display per
        message, no per-field branching: the nodes encode ~25 and decode ~10 messages per
        lockstep step). ``strs`` are the encoded strings (with their NUL), in order.
        """
        args, out, i, j = ['_ENC'], [], 1, 0
        for kind, name, count in plan:
            key = repr(name)
            if kind == 'str':
                args += [f'len(strs[{j}])', f'strs[{j}]']
                out.append(f'{key}: r[{i + 1}][:-1].decode(errors="replace")')
                i, j = i + 2, j + 1
            elif count > 1:   # a missing array: its zeros without a call (odometries)
                args.append(f'*(_ZEROS[{count}] if (v := g({key})) is None else '
                            f'_seq(v, {count}, {key}))')
                _ZEROS.setdefault(count, (0.0,) * count)
                out.append(f'{key}: r[{i}:{i + count}]')
                i += count
            else:
                args.append(f'float(g({key}, 0.0))' if kind == 'f64' else f'int(g({key}, 0))')
                out.append(f'{key}: r[{i}]')
                i += 1
        source = (f'def encode(values, strs):\n    g = values.get\n'
                  f'    return _pack({", ".join(args)})\n'
                  f'def decode(data):\n    r = _unpack(data)\n'
                  f'    return {{{", ".join(out)}}}\n')
        scope = {'_ENC': ENCAPSULATION, '_pack': packer.pack, '_unpack': packer.unpack_from,
                 '_seq': self._sequence, '_ZEROS': _ZEROS}
        exec(compile(source, f'<wire {self.type_name}>', 'exec'), scope)  # noqa: S102
        return scope['encode'], scope['decode']

    def _sequence(self, seq, count: int, name: str):
        """A fixed float array's values (zeros if missing), as :meth:`encode` packs them."""
        if seq is None:
            return _ZEROS.setdefault(count, (0.0,) * count)
        if type(seq) is np.ndarray and seq.ndim == 1 and seq.dtype.kind == 'f':
            values = seq.tolist()
        else:
            values = [float(v) for v in seq]
        if len(values) != count:
            raise WireError(f'{self.type_name}.{name}: expected {count} values, '
                            f'got {len(values)}')
        return values

    def encode(self, values: dict) -> bytes:
        """Encode ``values`` (str fields as str; missing f64 fields are zeros)."""
        strs = [values.get(n, '').encode() + b'\x00' for n in self._str_names]
        return self._format(tuple([len(b) for b in strs]))[2](values, strs)

    def packer(self, fixed: dict):
        """A function ``pack(*free) -> bytes`` equal to :meth:`encode` of ``{**fixed,
        **free}``, for a node that sends the same strings (and constant fields) every step.

        ``fixed``: the constant fields (every string field must be among them; a constant
        array is checked as :meth:`encode` checks it; ``name: None`` is a missing array,
        zeros as there). ``pack`` takes every other field positionally, in message order
        (:meth:`free_fields`; a stamp is its ``sec``, ``nanosec``), scalars as numbers and
        arrays as sequences of their ``count`` floats (``tolist()`` of an array): one
        ``struct`` call, no dict and no per-field check (struct checks the total count and
        each value's type). Constants whose bytes are all zero (``0.0``, ``0``) are the
        struct's pad bytes, the others its arguments; the layout is :meth:`_walk`'s.
        """
        missing = [n for n in self._str_names if n not in fixed]
        if missing:
            raise WireError(f'{self.type_name}.packer: string fields {missing} must be fixed')
        strs = iter([fixed[n].encode() + b'\x00' for n in self._str_names])
        items = self._walk(tuple(len(fixed[n].encode()) + 1 for n in self._str_names))[1]
        unknown = set(fixed) - {name for _kind, name, _count, _off in items}
        if unknown:
            raise WireError(f'{self.type_name}.packer: no fields {sorted(unknown)}')
        scope, params, args, fmt, end = {'_ENC': ENCAPSULATION}, [], ['_ENC'], ['<4s'], 4
        for kind, name, count, off in items:
            if off > end:
                fmt.append(f'{off - end}x')
            const = f'_K{len(scope)}'
            if kind == 'str':
                scope[const] = next(strs)
                fmt.append(f'I{count}s')
                args += [str(count), const]
                end = off + 4 + count
                continue
            end = off + _SIZES[kind] * count
            code = f'{count}{_CODES[kind]}' if count > 1 else _CODES[kind]
            if name not in fixed:
                params.append(f'a{len(params)}')
                args.append(f'*{params[-1]}' if count > 1 else params[-1])
            else:   # a constant: pad bytes if all its bytes are zero, else its values
                value = (tuple(self._sequence(fixed[name], count, name)) if count > 1 else
                         (float(fixed[name]),) if kind == 'f64' else (int(fixed[name]),))
                if all(v == 0 and math.copysign(1.0, v) > 0 for v in value):
                    code = f'{end - off}x'
                else:
                    scope[const] = value
                    args.append(f'*{const}')
            fmt.append(code)
        scope['_pack'] = struct.Struct(''.join(fmt)).pack
        source = f'def pack({", ".join(params)}):\n    return _pack({", ".join(args)})\n'
        exec(compile(source, f'<wire {self.type_name} packer>', 'exec'), scope)  # noqa: S102
        return scope['pack']

    def unpacker(self, strings: dict):
        """A function ``unpack(data) -> tuple | None`` for received messages of one layout:
        the numeric values :meth:`decode` would return, in message order (the stamp's
        ``sec``, ``nanosec`` first, arrays flattened; the names: :meth:`free_fields` of
        ``strings``), in one ``struct`` call without the dict; None for bytes of any other
        layout (not exactly the size of these strings, another string length, not
        little-endian CDR), which :meth:`decode` then reads or rejects. ``strings``: a
        value for each string field, of the byte length expected (the content is not
        compared: :meth:`decode` does not check it either)."""
        lens = tuple(len(strings[n].encode()) + 1 for n in self._str_names)
        items = self._walk(lens)[1]
        fmt, end, checks = ['<4x'], 4, []
        for kind, _name, count, off in items:
            if off > end:
                fmt.append(f'{off - end}x')
            if kind == 'str':   # its length is checked, its bytes skipped
                checks.append((off, count))
                fmt.append(f'{4 + count}x')
                end = off + 4 + count
            else:
                fmt.append(f'{count}{_CODES[kind]}' if count > 1 else _CODES[kind])
                end = off + _SIZES[kind] * count
        unpack, size = struct.Struct(''.join(fmt)).unpack, end

        def unpacked(data: bytes):
            if len(data) != size or data[0] != 0 or data[1] != 1:
                return None
            for off, n in checks:
                if _U32.unpack_from(data, off)[0] != n:
                    return None
            return unpack(data)
        return unpacked

    def unpacked_index(self, name: str) -> int:
        """Position of numeric field ``name`` (its first element) in :meth:`unpacker`'s
        tuple: the numeric values in message order, a stamp as ``sec``, ``nanosec``, arrays
        flattened (the same for any string lengths)."""
        i = 0
        for kind, field, count, _off in self._walk(tuple(1 for _ in self._str_names))[1]:
            if kind == 'str':
                continue
            if field == name:
                return i
            i += count
        raise KeyError(f'{self.type_name} has no numeric field {name!r}')

    def free_fields(self, fixed) -> list:
        """The names :meth:`packer` of ``fixed`` takes, in its argument order."""
        lens = tuple(1 for _ in self._str_names)
        return [name for kind, name, _c, _o in self._walk(lens)[1]
                if kind != 'str' and name not in fixed]

    def _string_lengths(self, data: bytes) -> tuple:
        """Walk the layout to find each string's length in ``data``."""
        if self._one_string is not None:   # one string, at an offset that is always the same
            off = self._one_string
            if off + 8 > len(data):
                raise WireError(f'{self.type_name}: truncated at a string')
            return (_U32.unpack_from(data, 4 + off)[0],)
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
        if len(data) < 4 or data[0] != 0 or data[1] != 1:
            raise WireError(f'{self.type_name}: not little-endian CDR')
        packer, _plan, _encode, decode = self._format(self._string_lengths(data))
        if len(data) < packer.size:
            raise WireError(f'{self.type_name}: {len(data)} bytes, expected {packer.size}')
        return decode(data)

    # --- many messages at once (numpy): the bag writer and the bag reader ----------------

    def string_fields(self) -> list:
        """Names of the string fields, in message order."""
        return [f[1] for f in self.fields if f[0] == 'str']

    def stamp_prefixes(self) -> list:
        """The prefix of every stamp, in message order (``''`` for a plain ``('stamp',)``)."""
        return [f[1] if len(f) > 1 else '' for f in self.fields if f[0] == 'stamp']

    def numeric_fields(self) -> list:
        """Names of the numeric fields (``sec``, ``nanosec`` for the stamp), in order."""
        return [name for kind, name, _c, _o in self._walk(
            tuple(1 for _ in self.string_fields()))[1] if kind != 'str']

    def array_dtype(self, str_lens: tuple, base: int = 0,
                    itemsize: int | None = None) -> np.dtype:
        """numpy structured dtype of the numeric fields for these string lengths.

        Field ``name`` of kind f64 with count k > 1 is a (k,) subarray; ``base`` shifts every
        offset (a record header before the message). Unaligned offsets are fine for numpy.
        """
        size, items = self._walk(str_lens)
        names, formats, offsets = [], [], []
        for kind, name, count, off in items:
            if kind == 'str':
                continue
            names.append(name)
            formats.append((_DTYPES[kind], (count,)) if count > 1 else _DTYPES[kind])
            offsets.append(base + off)
        return np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                         'itemsize': itemsize or base + size})

    def encode_array(self, n: int, values: dict, strings: dict | None = None,
                     prefix: bytes = b'') -> np.ndarray:
        """``(n, len(prefix) + size)`` uint8: ``n`` messages, each after ``prefix``.

        ``strings``: the (constant) string fields; ``values``: numeric field -> (n,), (n, k)
        or a scalar for all rows; ``t_ns`` (n,) int sets the stamp. Fields not given are
        zeros. Byte-identical to :meth:`encode` of each row.
        """
        strings = strings or {}
        template = prefix + self.encode(strings)
        lens = tuple(len(strings.get(s, '').encode()) + 1 for s in self.string_fields())
        row = np.frombuffer(template, dtype=np.uint8)
        out = np.tile(row, (n, 1))
        rec = out.view(self.array_dtype(lens, base=len(prefix), itemsize=row.size)).reshape(n)
        for name, value in values.items():
            if name == 't_ns':
                t_ns = np.asarray(value, dtype=np.int64)
                for pre in self.stamp_prefixes():
                    rec[pre + 'sec'] = t_ns // 1_000_000_000
                    rec[pre + 'nanosec'] = t_ns % 1_000_000_000
            elif name in rec.dtype.names:
                rec[name] = value
            else:
                raise WireError(f'{self.type_name}: no numeric field {name!r}')
        return out

    def string_lengths_array(self, raw: np.ndarray) -> np.ndarray:
        """(n, number of strings) int64: each string's byte length in rows ``raw`` (n, size)."""
        n, size = raw.shape
        rows = np.arange(n)[:, None]
        off = np.zeros(n, dtype=np.int64)
        lens = []
        for f in self.fields:
            kind = f[0]
            if kind == 'stamp':
                off += 8
            elif kind == 'str':
                off += (-off) % 4
                if np.any(4 + off + 4 > size):
                    raise WireError(f'{self.type_name}: truncated at a string')
                b = raw[rows, 4 + off[:, None] + np.arange(4)].astype(np.int64)
                length = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16) | (b[:, 3] << 24)
                lens.append(length)
                off += 4 + length
            else:
                s = _SIZES[kind]
                off += (-off) % s + s * (f[2] if kind == 'f64' else 1)
        return np.stack(lens, axis=1) if lens else np.zeros((n, 0), dtype=np.int64)

    def decode_array(self, datas: list) -> dict:
        """Numeric fields of many messages: ``{'t_ns': (n,) int64, name: (n,) or (n, k)}``.

        ``datas``: CDR messages of this type (any string lengths; message order is kept).
        Integers come back as int64, floats as float64. Strings are not decoded.
        """
        n = len(datas)
        lengths = np.fromiter(map(len, datas), dtype=np.int64, count=n)
        out: dict = {}
        for size in np.unique(lengths).tolist():
            idx = np.flatnonzero(lengths == size)
            raw = np.frombuffer(b''.join(datas[i] for i in idx), dtype=np.uint8)
            raw = raw.reshape(idx.size, size)
            if size < 4 or np.any(raw[:, 0] != 0) or np.any(raw[:, 1] != 1):
                raise WireError(f'{self.type_name}: not little-endian CDR')
            keys = self.string_lengths_array(raw)
            uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
            for g in range(uniq.shape[0]):
                sel = np.flatnonzero(inverse.reshape(-1) == g)
                lens = tuple(int(v) for v in uniq[g])
                need = self._walk(lens)[0]
                if need > size:
                    raise WireError(f'{self.type_name}: {size} bytes, expected {need}')
                rec = np.ascontiguousarray(raw[sel]).view(
                    self.array_dtype(lens, itemsize=size)).reshape(sel.size)
                part = {'t_ns': None}
                for name in rec.dtype.names:
                    kind = rec.dtype.fields[name][0].base.kind
                    part[name] = rec[name].astype(np.float64 if kind == 'f' else np.int64)
                pre = (self.stamp_prefixes() or [None])[0]
                if pre is not None:
                    part['t_ns'] = (part.pop(pre + 'sec') * 1_000_000_000
                                    + part.pop(pre + 'nanosec'))
                else:
                    del part['t_ns']
                for name, value in part.items():
                    if name not in out:
                        out[name] = np.empty((n, *value.shape[1:]), dtype=value.dtype)
                    out[name][idx[sel]] = value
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


def tf_message(n: int) -> Codec:
    """``tf2_msgs/TFMessage`` of exactly ``n`` transforms (/tf of the moving frames: a fixed
    layout while the frame ids are constant). Fields: ``transforms`` (the sequence count,
    must be ``n``), then per transform ``j`` (0-based) the stamp ``<j>.sec``/``<j>.nanosec``,
    ``<j>.frame_id``, ``<j>.child_frame_id``, ``<j>.translation`` (3) and ``<j>.rotation``
    (4: x, y, z, w)."""
    fields = [('u32', 'transforms')]
    for j in range(int(n)):
        p = f'{j}.'
        fields += [('stamp', p), ('str', p + 'frame_id'), ('str', p + 'child_frame_id'),
                   ('f64', p + 'translation', 3), ('f64', p + 'rotation', 4)]
    return Codec('tf2_msgs/msg/TFMessage', fields)


ALL = {c.type_name: c for c in (PAYLOAD_STATE, RELATIVE_MEASUREMENT, LINK_SETPOINT,
                                PAYLOAD_RADIO, DRONE_COMMAND, IMU, ODOMETRY, POSE_STAMPED, CLOCK)}


def stamp_fields(ns: int) -> dict:
    """``{'sec', 'nanosec'}`` of integer nanoseconds."""
    ns = int(ns)
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


def stamp_ns(values: dict) -> int:
    return int(values['sec']) * 1_000_000_000 + int(values['nanosec'])
