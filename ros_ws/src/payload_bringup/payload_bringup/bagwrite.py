"""Write a :class:`~payload_bringup.flightlog.FlightLog` as a bag of the graph's contract.

The bag is rosbag2 MCAP, written with ``rosbags`` (``Writer(path, version=9,
storage_plugin=StoragePlugin.MCAP)``); its topics, types, frames and stamps are the ones the
graph's recorder produces, so :mod:`payload_bringup.analyze` reads both the same way:

- ``/sim/params`` std_msgs/String, once at the first step: the YAML of
  :func:`payload_common.params.params_file_text`; ``/tf_static`` tf2_msgs/TFMessage, once:
  ``world`` (ENU) -> ``world_ned``;
- per control step k (t_k = k / rate_hz, header stamps and bag timestamps in sim-time ns):
  ``/clock``; ``/sim/payload/odom`` and ``/sim/drone_<i>/odom`` nav_msgs/Odometry (frame
  ``world_ned``, child ``payload_frd`` / ``drone_<i>/base_link_frd``; pose = position and
  ``q_world_child`` [x, y, z, w]; twist.linear = ``R_world_child^T v_world`` (child frame,
  REP-105), twist.angular = body rates; covariances zero); ``/payload/reference``
  geometry_msgs/PoseStamped; ``/drone_<i>/link_setpoint`` payload_msgs/LinkSetpoint;
  ``/drone_<i>/cmd`` payload_msgs/DroneCommand (frame ``drone_<i>/base_link_frd``).

Speed. Building rosbags message objects and calling ``serialize_cdr`` runs at about 30 k msg/s
here, and ``Writer.write`` of ready bytes at about 70 k msg/s. This module does neither per
message:

1. :func:`find_layout` serializes ONE message per topic with rosbags, with random sentinel
   values in the numeric fields, and finds each field's byte offset in the CDR bytes (each
   sentinel must occur exactly once). The constant parts (strings, frame ids, drone index,
   zero covariances, padding) stay as rosbags wrote them.
2. :func:`encode` tiles that template into an ``(n, size)`` uint8 array and writes all
   numeric fields at once through a numpy structured view (little-endian, unaligned fields
   are fine for numpy). :func:`decode` is the inverse (used by the analysis).
3. The MCAP message records (opcode, length, channel, sequence, log and publish time, data)
   are built the same way and interleaved step by step; :func:`write_flight` appends them
   to rosbags' pending chunk in slices that close a chunk exactly where rosbags'
   ``McapWriter.write`` would (after the record that takes the chunk beyond 1 MiB), and fills
   its message index and statistics, so ``Writer.close`` writes the summary, the indexes and
   metadata.yaml as usual. The output is byte-identical to calling ``Writer.write`` per
   message (``fast=False``; a test compares both); any other rosbags storage falls back to
   that path.

Measured on this project's machine (2 cores), a 60 s flight at 200 Hz: 12001 steps x 15
messages (180 k messages, 68 MB): 0.42 s, about 430 k msg/s. ``fast=False`` (same templates,
``Writer.write`` per message): 0.80 s, 226 k msg/s; rosbags objects + ``serialize_cdr`` per
message: about 30 k msg/s (6 s).
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import numpy as np
from payload_common import frames, params, so3
from rosbags.rosbag2 import StoragePlugin, Writer

from payload_bringup import bagio, scene_bag

N_DRONES = 4
NS_PER_S = 1_000_000_000
MCAP_MESSAGE_OPCODE = 0x05
# opcode u8, record length u64, channel id u16, sequence u32, log time u64, publish time u64
RECORD_HEADER = np.dtype({'names': ['op', 'length', 'channel', 'sequence', 'log_time',
                                    'publish_time'],
                          'formats': ['u1', '<u8', '<u2', '<u4', '<u8', '<u8'],
                          'offsets': [0, 1, 9, 11, 15, 23], 'itemsize': 31})
CHUNK_LIMIT = 2 ** 20      # rosbags' McapWriter closes a chunk once it exceeds this [bytes]
BLOCK_STEPS = 1000         # steps encoded at once (bounds the memory of the fast path)

_HEADER_STAMP = ('header.stamp.sec', 'header.stamp.nanosec')


def _xyz(prefix: str) -> tuple:
    return tuple(f'{prefix}.{a}' for a in 'xyz')


def _xyzw(prefix: str) -> tuple:
    return tuple(f'{prefix}.{a}' for a in 'xyzw')


@dataclass(frozen=True)
class MsgSpec:
    """The numeric fields of one message type that :func:`encode`/:func:`decode` handle.

    ``stamp``: attribute paths of the (sec, nanosec) stamp; ``floats``: name -> paths of
    float64 fields (a name with several paths is an (n, k) array); ``uints``: name -> (path,
    numpy dtype). ``strings``: the string fields that follow the stamp directly (their
    lengths fix the layout, see :func:`layout_key`).
    """

    msgtype: str
    floats: dict
    uints: dict = field(default_factory=dict)
    stamp: tuple = _HEADER_STAMP
    strings: tuple = ('header.frame_id',)


ODOMETRY = MsgSpec('nav_msgs/msg/Odometry', {
    'position': _xyz('pose.pose.position'), 'orientation': _xyzw('pose.pose.orientation'),
    'linear': _xyz('twist.twist.linear'), 'angular': _xyz('twist.twist.angular')},
    strings=('header.frame_id', 'child_frame_id'))
POSE_STAMPED = MsgSpec('geometry_msgs/msg/PoseStamped', {
    'position': _xyz('pose.position'), 'orientation': _xyzw('pose.orientation')})
LINK_SETPOINT = MsgSpec('payload_msgs/msg/LinkSetpoint', {
    'q_des': _xyz('q_des_world'), 'dq_des': _xyz('dq_des_world'),
    'force_des': ('force_des',)}, uints={'step': ('step', '<u8')})
DRONE_COMMAND = MsgSpec('payload_msgs/msg/DroneCommand', {
    'thrust': ('thrust',), 'torque': _xyz('torque_body'), 'force_des': _xyz('force_des_world'),
    'attitude_des': _xyz('attitude_des_euler'), 'q_hat': _xyz('q_hat_world'),
    'dq_hat': _xyz('dq_hat_world')}, uints={'step': ('step', '<u8')})
CLOCK = MsgSpec('rosgraph_msgs/msg/Clock', {}, stamp=('clock.sec', 'clock.nanosec'),
                strings=())
SPECS = {s.msgtype: s for s in (ODOMETRY, POSE_STAMPED, LINK_SETPOINT, DRONE_COMMAND, CLOCK)}


@dataclass(frozen=True)
class CdrLayout:
    """Byte layout of one message type with fixed string contents.

    ``template``: CDR bytes (encapsulation header included) with every numeric field of the
    spec zeroed; ``offsets``: attribute path -> (byte offset, numpy dtype string).
    """

    spec: MsgSpec
    template: bytes
    offsets: dict

    @property
    def size(self) -> int:
        return len(self.template)

    def dtype(self, base: int = 0, itemsize: int | None = None) -> np.dtype:
        """Structured dtype of the numeric fields, shifted by ``base`` bytes."""
        names = list(self.offsets)
        return np.dtype({'names': names, 'formats': [self.offsets[n][1] for n in names],
                         'offsets': [self.offsets[n][0] + base for n in names],
                         'itemsize': itemsize or base + self.size})


def _get(obj, path: str):
    for part in path.split('.'):
        obj = getattr(obj, part)
    return obj


def _set(obj, path: str, value) -> None:
    *parents, leaf = path.split('.')
    for part in parents:
        obj = getattr(obj, part)
    setattr(obj, leaf, value)


def _fields(spec: MsgSpec) -> list:
    """(path, numpy dtype) of every numeric field of ``spec``."""
    out = [(spec.stamp[0], '<i4'), (spec.stamp[1], '<u4')]
    out += [(p, '<f8') for paths in spec.floats.values() for p in paths]
    out += list(spec.uints.values())
    return out


def find_layout(store, spec: MsgSpec, msg) -> CdrLayout:
    """The :class:`CdrLayout` of ``msg`` (a rosbags message of ``spec.msgtype``).

    ``msg`` is modified (its numeric fields get sentinels). Raises ValueError if a sentinel is
    not found exactly once.
    """
    rng = np.random.default_rng(20240607)
    sentinels = {}
    for path, dt in _fields(spec):
        if dt == '<f8':
            value = float(rng.uniform(1e5, 1e6))
        elif dt == '<i4':
            value = int(rng.integers(2 ** 28, 2 ** 31 - 1))
        else:
            value = int(rng.integers(2 ** 28, 2 ** 32 - 1))
        _set(msg, path, value)
        sentinels[path] = (np.array(value, dtype=dt).tobytes(), dt)
    data = bytearray(store.serialize_cdr(msg, spec.msgtype))
    offsets = {}
    for path, (pattern, dt) in sentinels.items():
        pos = data.find(pattern)
        if pos < 0 or data.find(pattern, pos + 1) >= 0:
            raise ValueError(f'{spec.msgtype}: cannot locate field {path} in the CDR bytes')
        offsets[path] = (pos, dt)
    for path, (pattern, _dt) in sentinels.items():
        pos = offsets[path][0]
        data[pos:pos + len(pattern)] = bytes(len(pattern))
    return CdrLayout(spec, bytes(data), offsets)


def layout_key(raw: np.ndarray, spec: MsgSpec) -> np.ndarray:
    """The lengths of the leading string fields of CDR messages ``raw`` (n, size) uint8.

    Strings of ``spec.strings`` follow the stamp (8 bytes after the 4-byte encapsulation
    header): the first length prefix is at byte 12, each next one 4-aligned after the
    previous string. Messages of equal size and equal key have one layout. (n, k) int64.
    """
    n = raw.shape[0]
    key = np.zeros((n, len(spec.strings)), dtype=np.int64)
    pos = np.full(n, 12, dtype=np.int64)
    rows = np.arange(n)
    for j in range(len(spec.strings)):
        if np.any(pos + 4 > raw.shape[1]):
            raise ValueError(f'{spec.msgtype}: message too short for its strings')
        b = raw[rows[:, None], pos[:, None] + np.arange(4)].astype(np.int64)
        length = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16) | (b[:, 3] << 24)
        key[:, j] = length
        pos = pos + 4 + length
        pos = (pos + 3) // 4 * 4
    return key


def encode(layout: CdrLayout, t_ns: np.ndarray, values: dict, base: int = 0,
           prefix: bytes = b'') -> np.ndarray:
    """(n, len(prefix) + size) uint8: ``prefix`` + the template with the fields filled in.

    ``t_ns`` (n,) int sim time [ns] -> stamp; ``values``: spec name -> (n,) or (n, k) array.
    """
    spec = layout.spec
    t_ns = np.asarray(t_ns, dtype=np.int64)
    n = t_ns.shape[0]
    row = np.frombuffer(prefix + layout.template, dtype=np.uint8)
    out = np.tile(row, (n, 1))
    rec = out.view(layout.dtype(base=len(prefix), itemsize=row.size)).reshape(n)
    rec[spec.stamp[0]] = t_ns // NS_PER_S
    rec[spec.stamp[1]] = t_ns % NS_PER_S
    for name, paths in spec.floats.items():
        arr = np.asarray(values[name], dtype=np.float64).reshape(n, len(paths))
        for j, path in enumerate(paths):
            rec[path] = arr[:, j]
    for name, (path, _dt) in spec.uints.items():
        rec[path] = values[name]
    return out


def decode(layout: CdrLayout, raw: np.ndarray) -> dict:
    """Inverse of :func:`encode` for ``raw`` (n, size) uint8 of this layout.

    Returns ``{'t_ns': (n,) int64, name: (n,) or (n, k) arrays}``.
    """
    spec = layout.spec
    rec = np.ascontiguousarray(raw).view(layout.dtype()).reshape(raw.shape[0])
    out = {'t_ns': rec[spec.stamp[0]].astype(np.int64) * NS_PER_S
           + rec[spec.stamp[1]].astype(np.int64)}
    for name, paths in spec.floats.items():
        cols = np.stack([rec[p].astype(np.float64) for p in paths], axis=1)
        out[name] = cols[:, 0] if len(paths) == 1 else cols
    for name, (path, _dt) in spec.uints.items():
        out[name] = rec[path].astype(np.int64)
    return out


# --- the messages of the contract -------------------------------------------------------

def _types(store):
    t = store.types
    return {k: t[v] for k, v in {
        'Time': 'builtin_interfaces/msg/Time', 'Header': 'std_msgs/msg/Header',
        'Point': 'geometry_msgs/msg/Point', 'Quaternion': 'geometry_msgs/msg/Quaternion',
        'Vector3': 'geometry_msgs/msg/Vector3', 'Pose': 'geometry_msgs/msg/Pose',
        'Twist': 'geometry_msgs/msg/Twist', 'Transform': 'geometry_msgs/msg/Transform',
        'PoseWithCovariance': 'geometry_msgs/msg/PoseWithCovariance',
        'TwistWithCovariance': 'geometry_msgs/msg/TwistWithCovariance',
        'PoseStamped': 'geometry_msgs/msg/PoseStamped',
        'TransformStamped': 'geometry_msgs/msg/TransformStamped',
        'Odometry': 'nav_msgs/msg/Odometry', 'TFMessage': 'tf2_msgs/msg/TFMessage',
        'Clock': 'rosgraph_msgs/msg/Clock', 'String': 'std_msgs/msg/String',
        'LinkSetpoint': 'payload_msgs/msg/LinkSetpoint',
        'DroneCommand': 'payload_msgs/msg/DroneCommand'}.items()}


def _header(T, frame_id: str, t_ns: int = 0):
    return T['Header'](stamp=T['Time'](sec=int(t_ns // NS_PER_S), nanosec=int(t_ns % NS_PER_S)),
                       frame_id=frame_id)


def _vec(T, v=(0.0, 0.0, 0.0)):
    return T['Vector3'](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _pose(T):
    return T['Pose'](position=T['Point'](x=0.0, y=0.0, z=0.0),
                     orientation=T['Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))


def odometry_msg(store, child_frame_id: str):
    """A zero nav_msgs/Odometry of the contract (frame world_ned)."""
    T = _types(store)
    return T['Odometry'](
        header=_header(T, frames.WORLD_NED), child_frame_id=child_frame_id,
        pose=T['PoseWithCovariance'](pose=_pose(T), covariance=np.zeros(36)),
        twist=T['TwistWithCovariance'](twist=T['Twist'](linear=_vec(T), angular=_vec(T)),
                                       covariance=np.zeros(36)))


def pose_stamped_msg(store):
    T = _types(store)
    return T['PoseStamped'](header=_header(T, frames.WORLD_NED), pose=_pose(T))


def link_setpoint_msg(store, index: int):
    T = _types(store)
    return T['LinkSetpoint'](header=_header(T, frames.WORLD_NED), step=0, drone_index=index,
                             q_des_world=_vec(T), dq_des_world=_vec(T), force_des=0.0)


def drone_command_msg(store, index: int):
    T = _types(store)
    return T['DroneCommand'](header=_header(T, frames.drone_frame(index)), step=0,
                             drone_index=index, thrust=0.0, torque_body=_vec(T),
                             force_des_world=_vec(T), attitude_des_euler=_vec(T),
                             q_hat_world=_vec(T), dq_hat_world=_vec(T))


def clock_msg(store):
    T = _types(store)
    return T['Clock'](clock=T['Time'](sec=0, nanosec=0))


def tf_static_msg(store):
    """world (ENU) -> world_ned, as the simulator node publishes it."""
    T = _types(store)
    q = frames.quat_enu_ned()
    tf = T['TransformStamped'](
        header=_header(T, frames.WORLD_ENU), child_frame_id=frames.WORLD_NED,
        transform=T['Transform'](translation=_vec(T), rotation=T['Quaternion'](
            x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))))
    return T['TFMessage'](transforms=[tf])


def params_text(flat: dict) -> str:
    """The /sim/params text (:func:`payload_common.params.params_file_text`)."""
    return params.params_file_text(flat)


def _child_velocity(quat: np.ndarray, vel_world: np.ndarray) -> np.ndarray:
    """``R_world_child^T v_world`` for quat (..., 4) [x, y, z, w], vel (..., 3)."""
    rot = so3.quat_to_rot(quat)
    return np.einsum('...ji,...j->...i', rot, vel_world)


def step_topics(store, log) -> list:
    """``[(topic, spec, layout, values)]`` of the per-step topics of ``log`` (in bag order).

    ``values`` maps the spec's names to arrays of ``log.steps`` rows.
    """
    n = log.steps
    step = np.arange(n, dtype=np.uint64)
    out = [('/clock', CLOCK, find_layout(store, CLOCK, clock_msg(store)), {})]
    odom = find_layout(store, ODOMETRY, odometry_msg(store, frames.PAYLOAD_FRD))
    out.append(('/sim/payload/odom', ODOMETRY, odom, {
        'position': log.pos, 'orientation': log.quat,
        'linear': _child_velocity(log.quat, log.vel), 'angular': log.omega_body}))
    drone_vel_body = _child_velocity(log.drone_quat, log.drone_vel)
    for i in range(N_DRONES):
        lay = find_layout(store, ODOMETRY, odometry_msg(store, frames.drone_frame(i + 1)))
        out.append((f'/sim/drone_{i + 1}/odom', ODOMETRY, lay, {
            'position': log.drone_pos[:, i], 'orientation': log.drone_quat[:, i],
            'linear': drone_vel_body[:, i], 'angular': log.drone_omega_body[:, i]}))
    out.append(('/payload/reference', POSE_STAMPED,
                find_layout(store, POSE_STAMPED, pose_stamped_msg(store)),
                {'position': log.ref_pos, 'orientation': log.ref_quat}))
    for i in range(N_DRONES):
        lay = find_layout(store, LINK_SETPOINT, link_setpoint_msg(store, i + 1))
        out.append((f'/drone_{i + 1}/link_setpoint', LINK_SETPOINT, lay, {
            'step': step, 'q_des': log.q_des[:, i], 'dq_des': log.dq_des[:, i],
            'force_des': log.force_des[:, i]}))
    for i in range(N_DRONES):
        lay = find_layout(store, DRONE_COMMAND, drone_command_msg(store, i + 1))
        out.append((f'/drone_{i + 1}/cmd', DRONE_COMMAND, lay, {
            'step': step, 'thrust': log.thrust[:, i], 'torque': log.torque_body[:, i],
            'force_des': log.u_world[:, i], 'attitude_des': log.attitude_des[:, i],
            'q_hat': log.q_hat[:, i], 'dq_hat': log.dq_hat[:, i]}))
    return out


def _fast_path_ok(writer: Writer) -> bool:
    storage = writer.storage
    chunk = getattr(storage, 'chunk', None)
    return (type(storage).__name__ == 'McapWriter' and chunk is not None
            and hasattr(chunk, 'bio') and isinstance(getattr(chunk, 'msgs', None), dict)
            and hasattr(storage, 'close_chunk') and hasattr(storage, 'channel_stats')
            and str(writer.compression_mode.name) == 'NONE')


class _ChunkAppender:
    """Append ready MCAP message records to rosbags' pending chunk (see module doc, 3)."""

    def __init__(self, writer: Writer) -> None:
        self._writer = writer
        self._storage = writer.storage

    def append(self, stream: np.ndarray, ends: np.ndarray, ts: np.ndarray,
               cids: np.ndarray) -> None:
        """``stream`` uint8 (records back to back); per record: end offset, time, channel."""
        start_rec = 0
        start_byte = 0
        n = ends.size
        while start_rec < n:
            st = self._storage
            room = CHUNK_LIMIT - st.chunk.bio.tell()
            # rosbags closes the chunk after the first record that ends beyond the limit
            last = int(np.searchsorted(ends, start_byte + room, side='right'))
            stop = min(last + 1, n)
            self._write(stream, ends, ts, cids, start_rec, stop, start_byte)
            start_byte = int(ends[stop - 1])
            start_rec = stop
            if st.chunk.bio.tell() > CHUNK_LIMIT:
                st.close_chunk()

    def _write(self, stream, ends, ts, cids, a: int, b: int, byte0: int) -> None:
        st = self._storage
        chunk = st.chunk
        base = chunk.bio.tell()
        rec_start = np.concatenate(([byte0], ends[a:b - 1])) - byte0 + base
        chunk.bio.write(stream[byte0:int(ends[b - 1])].data)
        t = ts[a:b]
        c = cids[a:b]
        t_min, t_max = int(t.min()), int(t.max())
        chunk.message_start_time = min(chunk.message_start_time, t_min)
        chunk.message_end_time = max(chunk.message_end_time, t_max)
        st.message_start_time = min(st.message_start_time, t_min)
        st.message_end_time = max(st.message_end_time, t_max)
        self._writer.min_timestamp = min(self._writer.min_timestamp, t_min)
        self._writer.max_timestamp = max(self._writer.max_timestamp, t_max)
        _, first = np.unique(c, return_index=True)
        for cid in c[np.sort(first)].tolist():
            sel = c == cid
            count = int(sel.sum())
            chunk.msgs[cid].extend(zip(t[sel].tolist(), rec_start[sel].tolist()))
            st.channel_stats[cid] += count
            self._writer.counts[cid] += count


def write_flight(bag_path, log, flat: dict, fast: bool = True, clock: bool = True,
                 scene: bool = True) -> dict:
    """Write ``log`` (the first ``log.steps`` rows) as a contract bag at ``bag_path``.

    Parameters
    ----------
    bag_path : str or pathlib.Path
        New rosbag2 folder (must not exist).
    log : payload_bringup.flightlog.FlightLog
        The flight (arrays per control step, world_ned).
    flat : dict
        Resolved parameters (for /sim/params).
    fast : bool
        Append records to rosbags' chunks directly (module doc); False calls
        ``Writer.write`` per message (same bytes, ~7x slower).
    clock : bool
        Also write /clock per step.
    scene : bool
        Also write /tf and /viz/scene every ``viz.period_steps`` steps
        (:mod:`payload_bringup.scene_bag`).

    Returns
    -------
    dict
        ``{topic: message count}``.
    """
    store = bagio.typestore()
    n = int(log.steps)
    t_ns = np.asarray(log.t_ns[:n], dtype=np.int64)
    topics = step_topics(store, log)
    if not clock:
        topics = [x for x in topics if x[0] != '/clock']
    writer = Writer(pathlib.Path(bag_path), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        t0 = int(t_ns[0]) if n else 0
        once = [('/sim/params', 'std_msgs/msg/String',
                 _types(store)['String'](data=params_text(flat))),
                ('/tf_static', 'tf2_msgs/msg/TFMessage', tf_static_msg(store))]
        conns = {}
        for topic, msgtype, _msg in once:
            conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
        for topic, spec, _lay, _vals in topics:
            conns[topic] = writer.add_connection(topic, spec.msgtype, typestore=store)
        # /tf and /viz/scene at the scene steps (payload_bringup.scene_bag), as the graph
        viz = scene_bag.scene_messages(log, flat) if scene else []
        for topic in dict.fromkeys(t for t, _ts, _d in viz):
            conns[topic] = writer.add_connection(topic, scene_bag.TYPES[topic],
                                                 typestore=store)
        for topic, msgtype, msg in once:
            writer.write(conns[topic], t0, store.serialize_cdr(msg, msgtype))
        use_fast = fast and _fast_path_ok(writer)
        appender = _ChunkAppender(writer) if use_fast else None
        j = 0
        for a in range(0, n, BLOCK_STEPS):
            b = min(a + BLOCK_STEPS, n)
            _write_block(writer, appender, conns, topics, t_ns, a, b)
            while j < len(viz) and viz[j][1] <= t_ns[b - 1]:
                topic, ts, data = viz[j]
                writer.write(conns[topic], ts, data)
                j += 1
    finally:
        writer.close()
    counts = {'/sim/params': 1, '/tf_static': 1}
    counts.update({topic: n for topic, *_ in topics})
    for topic, _ts, _data in viz:
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def _write_block(writer, appender, conns, topics, t_ns, a: int, b: int) -> None:
    m = b - a
    t = t_ns[a:b]
    parts, sizes, cids = [], [], []
    for topic, _spec, lay, vals in topics:
        head = np.zeros(1, dtype=RECORD_HEADER)
        head['op'] = MCAP_MESSAGE_OPCODE
        head['length'] = RECORD_HEADER.itemsize - 9 + lay.size
        head['channel'] = conns[topic].id
        rows = encode(lay, t, {k: np.asarray(v)[a:b] for k, v in vals.items()},
                      prefix=head.tobytes())
        rec = rows.view(_header_view(rows.shape[1])).reshape(m)
        rec['log_time'] = t
        rec['publish_time'] = t
        parts.append(rows)
        sizes.append(rows.shape[1])
        cids.append(conns[topic].id)
    block = np.concatenate(parts, axis=1)          # (m, sum sizes): step-major order
    if appender is None:
        conn_list = [conns[topic] for topic, *_ in topics]
        bounds = np.concatenate(([0], np.cumsum(sizes)))
        for k in range(m):
            for j, conn in enumerate(conn_list):
                writer.write(conn, int(t[k]),
                             block[k, bounds[j] + RECORD_HEADER.itemsize:bounds[j + 1]].tobytes())
        return
    n_t = len(topics)
    ends = (np.arange(m)[:, None] * block.shape[1] + np.cumsum(sizes)[None, :]).reshape(-1)
    ts = np.repeat(t, n_t)
    cid = np.tile(np.array(cids, dtype=np.int64), m)
    appender.append(block.reshape(-1), ends, ts, cid)


def _header_view(itemsize: int) -> np.dtype:
    d = RECORD_HEADER
    return np.dtype({'names': list(d.names), 'formats': [d.fields[k][0] for k in d.names],
                     'offsets': [d.fields[k][1] for k in d.names], 'itemsize': itemsize})
