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
through rosbags. :func:`encode_marker_arrays` and :func:`encode_tf_messages` encode the
scenes of a whole flight at once (the in-process bag writer), each message the same bytes.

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


def encode_tf_messages(frame_pairs, translations, rotations, t_ns) -> list:
    """:func:`encode_tf_message` of ``m`` stamps at once (byte strings, the same bytes):
    ``frame_pairs`` the ``(parent, child)`` of the k transforms, ``translations`` (m, k, 3),
    ``rotations`` (m, k, 4), ``t_ns`` (m,); one
    :meth:`payload_common.wire.Codec.encode_array` of the codec of k transforms."""
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    k = len(frame_pairs)
    values, strings = {'transforms': k, 't_ns': t}, {}
    for j, (parent, child) in enumerate(frame_pairs):
        p = f'{j}.'
        strings.update({p + 'frame_id': parent, p + 'child_frame_id': child})
        values.update({p + 'translation': np.asarray(translations, dtype=float)[:, j],
                       p + 'rotation': np.asarray(rotations, dtype=float)[:, j]})
    return [row.tobytes() for row in _tf_codec(k).encode_array(t.size, values, strings)]


@functools.lru_cache(maxsize=8)
def _tf_codec(n: int) -> wire.Codec:
    return wire.tf_message(n)


def encode_marker_array(markers, t_ns: int) -> bytes:
    """MarkerArray of :class:`payload_common.scene.Marker` s (action ADD, lifetime 0),
    every header stamped ``t_ns``.

    Each marker is one ``struct.pack`` of its fields up to its point count
    (:func:`_marker_struct`, cached: the fields and alignment padding for its strings, point
    count and start offset modulo 8), its points' bytes, then the constant tail; the same
    bytes as writing every field in turn with :class:`_Writer` (``tests/test_scene.py``
    checks both and rclpy's reading).
    """
    sec, nsec = _stamp(t_ns)
    parts = [ENCAPSULATION, _U32.pack(len(markers))]
    offset = 4                       # relative to the first byte after the encapsulation
    for m in markers:
        points = np.asarray(m.points, dtype=float)
        lay = _marker_struct(m.frame_id, m.ns, len(points), offset % 8)
        parts += _marker_parts(lay, sec, nsec, m, m.position, m.orientation, points)
        offset += lay.size
    return b''.join(parts)


def _marker_parts(lay, sec: int, nsec: int, m, position, orientation, points) -> list:
    """The byte strings of one marker of layout ``lay`` (:func:`_marker_struct`)."""
    head = lay.head.pack(
        sec, nsec, *lay.strings, int(m.id), int(m.type), ADD,
        *np.asarray(position, dtype=float).reshape(3).tolist(),
        *np.asarray(orientation, dtype=float).reshape(4).tolist(),
        *np.asarray(m.scale, dtype=float).reshape(3).tolist(),
        *(float(c) for c in m.color), lay.n_points)
    if not lay.n_points:
        return [head, _END]
    return [head, lay.pad, np.ascontiguousarray(points, dtype='<f8').tobytes(), _END]


def encode_marker_arrays(rows, t_ns) -> list:
    """:func:`encode_marker_array` of ``m`` scenes at once: ``rows``, the markers as
    :class:`payload_common.scene.MarkerRows`, ``t_ns`` (m,) the stamps; a list of m byte
    strings, each the same bytes as :func:`encode_marker_array` of that scene's markers
    (``tests/test_scene.py``).

    The leading markers whose points have one count in every scene have one layout in
    every message: they are encoded as one (m, bytes) array (a template row, then the
    stamps, poses and points written into their columns); the others (a trail, a reference
    window: a count that changes) are packed per scene after them.
    """
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    m = t.size
    stamp = np.empty((m, 8), dtype=np.uint8)
    stamp[:, :4] = (t // 1_000_000_000).astype('<i4').view(np.uint8).reshape(m, 4)
    stamp[:, 4:] = (t % 1_000_000_000).astype('<u4').view(np.uint8).reshape(m, 4)
    blocks = [np.tile(np.frombuffer(ENCAPSULATION + _U32.pack(len(rows)), dtype=np.uint8),
                      (m, 1))]
    offset = 4
    fixed = 0
    for r in rows:
        pts = r.points
        if isinstance(pts, list):
            break                    # point counts that change: per scene, below
        if m:
            blocks.append(_rows_block(r, stamp, offset, t[0]))
        offset += _marker_struct(r.frame_id, r.ns, pts.shape[-2], offset % 8).size
        fixed += 1
    head = np.concatenate(blocks, axis=1)
    rest = rows[fixed:]
    if not rest:
        return [row.tobytes() for row in head]
    out = []
    for j in range(m):
        sec, nsec = _stamp(t[j])
        parts = [head[j].tobytes()]
        off = offset
        for r in rest:
            mk = r.row(j)
            points = np.asarray(mk.points, dtype=float)
            lay = _marker_struct(mk.frame_id, mk.ns, len(points), off % 8)
            parts += _marker_parts(lay, sec, nsec, mk, mk.position, mk.orientation, points)
            off += lay.size
        out.append(b''.join(parts))
    return out


def _rows_block(r, stamp: np.ndarray, offset: int, t0: int) -> np.ndarray:
    """(m, size) uint8: marker rows ``r`` (one point count) starting at ``offset``: scene
    0's bytes in every row, then each scene's stamp, pose and points in their columns."""
    m = stamp.shape[0]
    first = r.row(0)
    points0 = np.asarray(first.points, dtype=float)
    lay = _marker_struct(r.frame_id, r.ns, len(points0), offset % 8)
    sec, nsec = _stamp(t0)
    template = b''.join(_marker_parts(lay, sec, nsec, first, first.position,
                                      first.orientation, points0))
    block = np.tile(np.frombuffer(template, dtype=np.uint8), (m, 1))
    block[:, lay.at_stamp:lay.at_stamp + 8] = stamp
    for value, at, width in ((r.position, lay.at_pose, 3),
                             (r.orientation, lay.at_pose + 24, 4)):
        if np.ndim(value) == 2:
            block[:, at:at + 8 * width] = _f64_bytes(value, m)
    if isinstance(r.points, np.ndarray) and r.points.ndim == 3 and lay.n_points:
        block[:, lay.at_points:lay.at_points + 24 * lay.n_points] = _f64_bytes(r.points, m)
    return block


def _f64_bytes(values, m: int) -> np.ndarray:
    """(m, 8 k) uint8: each row of ``values`` (m, ...) as little-endian float64."""
    return np.ascontiguousarray(values, dtype='<f8').reshape(m, -1).view(np.uint8)


class _Layout(tuple):
    """:func:`_marker_struct`'s result (a tuple, cached)."""

    head = property(lambda self: self[0])        # struct.Struct up to the point count
    strings = property(lambda self: self[1])     # its string arguments
    pad = property(lambda self: self[2])         # the bytes between count and points
    size = property(lambda self: self[3])        # the marker's bytes, tail included
    n_points = property(lambda self: self[4])
    at_stamp = property(lambda self: self[5])    # offsets in the marker: the stamp,
    at_pose = property(lambda self: self[6])     # the pose (position, orientation),
    at_points = property(lambda self: self[7])   # the points


@functools.lru_cache(maxsize=4096)
def _marker_struct(frame_id: str, ns: str, n_points: int, start: int) -> _Layout:
    """The layout of a Marker starting at offset ``start`` (mod 8) past the encapsulation
    (:class:`_Layout`): header (stamp, frame_id), ns, id, type, action, pose and scale (10
    float64), color (4 float32), lifetime 0, frame_locked 0, the point count (the head
    ``struct``), then the padding and ``n_points`` points (float64), the empty ``colors``
    and :data:`_TAIL`; ``size``: its bytes."""
    fmt, off = ['<'], start
    at = {}

    def put(align: int, code: str, size: int, name: str = '') -> None:
        nonlocal off
        pad = (-off) % align
        fmt.append(f'{pad}x' if pad else '')
        fmt.append(code)
        if name:
            at[name] = off + pad - start
        off += pad + size

    strings = []
    put(4, 'iI', 8, 'stamp')
    for text in (frame_id, ns):
        data = text.encode() + b'\x00'
        put(4, f'I{len(data)}s', 4 + len(data))
        strings += [len(data), data]
    put(4, 'iii', 12)
    put(8, '10d', 80, 'pose')
    put(4, '4f8xx', 25)                       # color, lifetime 0, frame_locked 0
    put(4, 'I', 4)
    head = struct.Struct(''.join(fmt))
    pad = b''
    at['points'] = off - start
    if n_points:
        pad = bytes((-off) % 8)
        at['points'] = off + len(pad) - start
        off += len(pad) + 24 * n_points
    off += 4                                  # colors: empty
    return _Layout((head, tuple(strings), pad, off - start + len(_TAIL), n_points,
                    at['stamp'], at['pose'], at['points']))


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
_END = bytes(4) + _TAIL          # after the points: ``colors`` (empty), then the tail
