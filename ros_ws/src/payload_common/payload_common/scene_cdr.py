"""CDR bytes of ``tf2_msgs/TFMessage`` and ``visualization_msgs/MarkerArray`` (no ROS import).

The scene (:mod:`payload_common.scene`) is encoded here, the same bytes in the graph (the
nodes publish them serialized, as the lockstep topics) and in the in-process bag writer.
A TFMessage of the moving frames has a fixed layout (five transforms, constant frame ids):
it is the wire codec :func:`payload_common.wire.tf_message`. A MarkerArray has not (its
markers' point lists change length: the trail grows, the reference window starts at t = 0),
so it is written here with the same XCDR1 little-endian rules as :mod:`payload_common.wire`
(alignment of each primitive to its size relative to the first byte after the 4-byte
encapsulation header, strings as uint32 length with the NUL, sequences as a uint32 count
then the elements).
``tests/test_scene.py`` checks byte equality with rclpy's serializer and a round trip
through rosbags.

Marker fields of Jazzy (visualization_msgs 5.3): header, ns, id, type, action, pose,
scale, color (float32 RGBA), lifetime, frame_locked, points, colors, texture_resource,
texture (sensor_msgs/CompressedImage), uv_coordinates, text, mesh_resource, mesh_file
(MeshFile), mesh_use_embedded_materials. Unused ones are empty.
"""
from __future__ import annotations

import functools
import struct

import numpy as np
from payload_common import wire

ENCAPSULATION = wire.ENCAPSULATION
ADD = 0
_U32 = struct.Struct('<I')


class _Writer:
    """Append CDR primitives with their alignment (offsets after the encapsulation)."""

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def _align(self, n: int) -> None:
        pad = (-(len(self.buf) - 4)) % n
        if pad:
            self.buf += bytes(pad)

    def pack(self, align: int, fmt: str, *values) -> None:
        self._align(align)
        self.buf += struct.pack('<' + fmt, *values)

    def u32(self, value: int) -> None:
        self._align(4)
        self.buf += _U32.pack(value)

    def string(self, text: str) -> None:
        data = text.encode() + b'\x00'
        self.u32(len(data))
        self.buf += data

    def header(self, sec: int, nanosec: int, frame_id: str) -> None:
        self.pack(4, 'iI', sec, nanosec)
        self.string(frame_id)

    def f64_array(self, values: np.ndarray) -> None:
        self._align(8)
        self.buf += np.ascontiguousarray(values, dtype='<f8').tobytes()


def _stamp(t_ns: int) -> tuple:
    t_ns = int(t_ns)
    return t_ns // 1_000_000_000, t_ns % 1_000_000_000


def encode_tf_message(transforms, t_ns: int) -> bytes:
    """TFMessage of :class:`payload_common.scene.Transform` s, all stamped ``t_ns``: the wire
    codec of a TFMessage of that many transforms (:func:`payload_common.wire.tf_message`)."""
    sec, nsec = _stamp(t_ns)
    values = {'transforms': len(transforms)}
    for j, tf in enumerate(transforms):
        p = f'{j}.'
        values.update({p + 'sec': sec, p + 'nanosec': nsec, p + 'frame_id': tf.parent,
                       p + 'child_frame_id': tf.child,
                       p + 'translation': np.asarray(tf.translation, dtype=float).reshape(3),
                       p + 'rotation': np.asarray(tf.rotation, dtype=float).reshape(4)})
    return _tf_codec(len(transforms)).encode(values)


@functools.lru_cache(maxsize=8)
def _tf_codec(n: int) -> wire.Codec:
    return wire.tf_message(n)


def encode_marker_array(markers, t_ns: int) -> bytes:
    """MarkerArray of :class:`payload_common.scene.Marker` s (action ADD, lifetime 0),
    every header stamped ``t_ns``.

    Each marker is one ``struct.pack`` of its layout (:func:`_marker_struct`, cached: the
    fields and alignment padding for its strings, point count and start offset modulo 8),
    then the constant :data:`_TAIL`; the same bytes as writing every field in turn with
    :class:`_Writer` (``tests/test_scene.py`` checks both and rclpy's reading).
    """
    sec, nsec = _stamp(t_ns)
    parts = [ENCAPSULATION, _U32.pack(len(markers))]
    offset = 4                       # relative to the first byte after the encapsulation
    for m in markers:
        n = len(m.points)
        layout, strings, size = _marker_struct(m.frame_id, m.ns, n, offset % 8)
        parts.append(layout.pack(
            sec, nsec, *strings, int(m.id), int(m.type), ADD,
            *np.asarray(m.position, dtype=float).reshape(3).tolist(),
            *np.asarray(m.orientation, dtype=float).reshape(4).tolist(),
            *np.asarray(m.scale, dtype=float).reshape(3).tolist(),
            *(float(c) for c in m.color), n,
            *np.asarray(m.points, dtype=float).reshape(-1).tolist()))
        parts.append(_TAIL)
        offset += size
    return b''.join(parts)


@functools.lru_cache(maxsize=4096)
def _marker_struct(frame_id: str, ns: str, n_points: int, start: int) -> tuple:
    """``(struct.Struct, string arguments, size)`` of a Marker starting at offset ``start``
    (mod 8) past the encapsulation: header (stamp, frame_id), ns, id, type, action, pose and
    scale (10 float64), color (4 float32), lifetime 0, frame_locked 0, the point count and
    ``n_points`` points (float64), the empty ``colors``; ``size``: its bytes with
    :data:`_TAIL`."""
    fmt, off = ['<'], start

    def put(align: int, code: str, size: int) -> None:
        nonlocal off
        pad = (-off) % align
        fmt.append(f'{pad}x' if pad else '')
        fmt.append(code)
        off += pad + size

    strings = []
    put(4, 'iI', 8)
    for text in (frame_id, ns):
        data = text.encode() + b'\x00'
        put(4, f'I{len(data)}s', 4 + len(data))
        strings += [len(data), data]
    put(4, 'iii', 12)
    put(8, '10d', 80)
    put(4, '4f8xx', 25)                       # color, lifetime 0, frame_locked 0
    put(4, 'I', 4)
    if n_points:
        put(8, f'{3 * n_points}d', 24 * n_points)
    put(4, '4x', 4)                           # colors: empty
    return struct.Struct(''.join(fmt)), tuple(strings), off - start + len(_TAIL)


def _tail() -> bytes:
    """The bytes of a Marker after ``colors`` (all empty): texture_resource, texture
    (CompressedImage: header, format, data), uv_coordinates, text, mesh_resource, mesh_file
    (filename, data), mesh_use_embedded_materials. They start 4-aligned (after the uint32
    count of ``colors``) and align to at most 4, so they are the same bytes in every marker."""
    w = _Writer()
    w.string('')                    # texture_resource
    w.header(0, 0, '')              # texture: CompressedImage header,
    w.string('')                    # format,
    w.u32(0)                        # data
    w.u32(0)                        # uv_coordinates
    w.string('')                    # text
    w.string('')                    # mesh_resource
    w.string('')                    # mesh_file.filename
    w.u32(0)                        # mesh_file.data
    w.pack(1, 'B', 0)               # mesh_use_embedded_materials
    return bytes(w.buf[len(ENCAPSULATION):])


_TAIL = _tail()
