"""Write a :class:`~payload_bringup.flightlog.FlightLog` as a bag of the graph's contract.

The bag is rosbag2 MCAP (``rosbags.rosbag2.Writer(path, version=9,
storage_plugin=StoragePlugin.MCAP)``) with the topics, types, frames and stamps of
:mod:`payload_bringup.bagcontract`, which the graph's recorder writes too, so
:mod:`payload_bringup.analyze` reads both the same way.

Encoding: every per-step topic has one fixed layout (constant frame ids), so
:meth:`payload_common.wire.Codec.encode_array` (the codec of the nodes' wire path) encodes
all its messages of a block of steps at once; the MCAP message record header (opcode,
length, channel, sequence, log and publish time) is encoded in the same rows.

Writing: with ``fast=False`` every message goes through rosbags' public
``Writer.write(connection, timestamp, data)``. With ``fast=True`` (the default) the ready
records are appended to rosbags' pending chunk in slices
(:mod:`payload_bringup.mcap_append`, private rosbags internals, used only with the rosbags
version it was verified with, else the public path). Both write byte-identical bags
(a test compares them). Measured side by side on this project's machine (2 cores), a
60 s flight (12001 steps x 15 messages, 180 k messages, 68 MB): see docs/results.md
("Bags": writing a 60 s in-process bag) for the figures of both paths.
"""
from __future__ import annotations

import pathlib

import numpy as np
from payload_common import frames, params, validate

from payload_bringup import bagcontract, kinematics, mcap_append, scene_bag

N_DRONES = bagcontract.N_DRONES
_APPLIED = frozenset(t.name for t in bagcontract.applied_topics())
BLOCK_STEPS = 1000         # steps encoded at once (bounds the memory)


def step_values(log, topic: bagcontract.StepTopic) -> dict:
    """The codec field values of ``topic`` for every row of ``log`` (plus its constants)."""
    name = topic.name
    values = dict(topic.constants)
    values['t_ns'] = log.t_ns
    if name == bagcontract.PAYLOAD_ODOM:
        values.update(position=log.pos, orientation=log.quat,
                      linear=kinematics.child_velocity(log.quat, log.vel),
                      angular=log.omega_body)
    elif name == bagcontract.REFERENCE:
        values.update(position=log.ref_pos, orientation=log.ref_quat)
    for i in range(1, N_DRONES + 1):
        j = i - 1
        if name == bagcontract.drone_odom(i):
            values.update(position=log.drone_pos[:, j], orientation=log.drone_quat[:, j],
                          linear=kinematics.child_velocity(log.drone_quat[:, j],
                                                           log.drone_vel[:, j]),
                          angular=log.drone_omega_body[:, j])
        elif name == bagcontract.radio(i):
            steps = np.arange(log.steps, dtype=np.uint64)
            values.update(seq=steps, step=steps, position=log.tx_pos,
                          orientation=log.tx_quat, velocity_world=log.tx_vel,
                          acceleration_world=log.tx_acc,
                          angular_velocity_body=log.tx_omega_body,
                          angular_acceleration_body=log.tx_domega_body,
                          q_des_world=log.q_des[:, j], dq_des_world=log.dq_des[:, j],
                          force_des=log.force_des[:, j])
        elif name == bagcontract.drone_applied(i):
            values.update(step=np.arange(log.steps, dtype=np.uint64),
                          thrust=log.thrust_applied[:, j], torque_body=log.torque_applied[:, j])
        elif name == bagcontract.drone_cmd(i):
            values.update(step=np.arange(log.steps, dtype=np.uint64),
                          thrust=log.thrust[:, j], torque_body=log.torque_body[:, j],
                          force_des_world=log.u_world[:, j],
                          attitude_des_euler=log.attitude_des[:, j],
                          q_hat_world=log.q_hat[:, j], dq_hat_world=log.dq_hat[:, j])
    return values


def topic_fields(log, topic: bagcontract.StepTopic) -> dict:
    """The numeric arrays of ``topic`` as the bag holds them (:func:`step_values` of the
    rows written, without the constants): what :func:`payload_bringup.bagread.decode_topic`
    reads back from the bag, to round-off (the in-process report, analyze.log_series)."""
    n = _integrated_steps(log) if topic.name in _APPLIED else int(log.steps)
    return {k: np.asarray(v)[:n] for k, v in step_values(log, topic).items()
            if k not in topic.constants}


def message_counts(log, flat: dict, clock: bool = True, scene: bool = True) -> dict:
    """``{topic: message count}`` of the bag :func:`write_flight` writes (its return value)."""
    n = int(log.steps)
    counts = {bagcontract.PARAMS: 1, bagcontract.TF_STATIC: 1}
    counts.update({t.name: (_integrated_steps(log) if t.name in _APPLIED else n)
                   for t in bagcontract.step_topics() if clock or t.name != bagcontract.CLOCK})
    if scene and n:
        s = len(scene_bag.scene_steps(n, flat))
        counts.update({scene_bag.TF: s, scene_bag.SCENE: 2 * s})
    return counts


def tf_static_msg(store):
    """world (ENU) -> world_ned, as the simulator node publishes it."""
    t = store.types
    q = frames.quat_enu_ned()
    stamp = t['builtin_interfaces/msg/Time'](sec=0, nanosec=0)
    vec = t['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0)
    tf = t['geometry_msgs/msg/TransformStamped'](
        header=t['std_msgs/msg/Header'](stamp=stamp, frame_id=frames.WORLD_ENU),
        child_frame_id=frames.WORLD_NED,
        transform=t['geometry_msgs/msg/Transform'](
            translation=vec, rotation=t['geometry_msgs/msg/Quaternion'](
                x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))))
    return t['tf2_msgs/msg/TFMessage'](transforms=[tf])


def write_flight(bag_path, log, flat: dict, fast: bool = True, clock: bool = True,
                 scene: bool = True) -> dict:
    """Write ``log`` as a contract bag at ``bag_path``; return ``{topic: message count}``.

    Parameters
    ----------
    bag_path : str or pathlib.Path
        New rosbag2 folder (must not exist).
    log : payload_bringup.flightlog.FlightLog
        The flight (one row per control step, world_ned).
    flat : dict
        Resolved parameters (for /sim/params).
    fast : bool
        Append the records to rosbags' chunks (module doc) when the installed rosbags is
        the verified one; False: ``Writer.write`` per message (same bytes).
    clock : bool
        Also write /clock per step.
    scene : bool
        Also write /tf and /viz/scene every ``viz.period_steps`` steps
        (:mod:`payload_bringup.scene_bag`), each after the block of steps that holds it.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from payload_bringup import bagio   # rosbags: imported here (analyze.log_series is not)
    store = bagio.typestore()
    n = int(log.steps)
    topics = [t for t in bagcontract.step_topics() if clock or t.name != bagcontract.CLOCK]
    writer = Writer(pathlib.Path(bag_path), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        once = [(bagcontract.PARAMS, bagcontract.PARAMS_TYPE,
                 store.types[bagcontract.PARAMS_TYPE](data=params.params_file_text(flat))),
                (bagcontract.TF_STATIC, bagcontract.TF_STATIC_TYPE, tf_static_msg(store))]
        conns = {name: writer.add_connection(name, msgtype, typestore=store)
                 for name, msgtype, _msg in once}
        conns.update({t.name: writer.add_connection(t.name, t.msgtype, typestore=store)
                      for t in topics})
        viz = scene_bag.scene_messages(log, flat) if scene else []
        conns.update({name: writer.add_connection(name, scene_bag.TYPES[name], typestore=store)
                      for name in dict.fromkeys(name for name, _t, _d in viz)})
        t0 = int(log.t_ns[0]) if n else 0
        for name, msgtype, msg in once:
            writer.write(conns[name], t0, store.serialize_cdr(msg, msgtype))
        appender = mcap_append.ChunkAppender.for_writer(writer) if fast else None
        values = [step_values(log, t) for t in topics]
        applied = {t.name for t in bagcontract.applied_topics()}
        main = [k for k, t in enumerate(topics) if t.name not in applied]
        late = [k for k, t in enumerate(topics) if t.name in applied]
        n_applied = _integrated_steps(log)
        j = 0
        for a in range(0, n, BLOCK_STEPS):
            b = min(a + BLOCK_STEPS, n)
            for sel, end in ((main, b), (late, min(b, n_applied))):
                if sel and end > a:
                    _write_block(writer, appender, [conns[topics[k].name] for k in sel],
                                 [topics[k] for k in sel], [values[k] for k in sel],
                                 log.t_ns, a, end)
            while j < len(viz) and viz[j][1] <= log.t_ns[b - 1]:
                name, t_ns, data = viz[j]
                writer.write(conns[name], t_ns, data)
                j += 1
    finally:
        writer.close()
    return message_counts(log, flat, clock, scene)


def _integrated_steps(log) -> int:
    """Rows with what the actuators delivered: every step but a last one that was
    published and answered but not integrated (the flight ended there); 0 for a log that
    has none (a synthetic flight)."""
    arr = np.asarray(log.thrust_applied)[:int(log.steps)]
    filled = ~np.isnan(arr).any(axis=1)          # rows never filled stay NaN
    n = int(filled.sum())
    validate.finite_array('thrust_applied', arr[:n])
    validate.finite_array('torque_applied', np.asarray(log.torque_applied)[:n])
    return n


def _rows(value, a: int, b: int):
    arr = np.asarray(value)
    return arr[a:b] if arr.ndim else arr


def _write_block(writer, appender, conns, topics, values, t_ns, a: int, b: int) -> None:
    """Steps ``a..b-1``: every topic's records, interleaved step by step."""
    m = b - a
    t = np.asarray(t_ns[a:b], dtype=np.int64)
    parts = []
    for conn, topic, vals in zip(conns, topics, values):
        size = len(topic.codec.encode(topic.strings))
        prefix = mcap_append.record_header(conn.id, size)
        rows = topic.codec.encode_array(m, {k: _rows(v, a, b) for k, v in vals.items()},
                                        topic.strings, prefix=prefix)
        mcap_append.set_times(rows, t)
        parts.append(rows)
    sizes = [p.shape[1] for p in parts]
    block = np.concatenate(parts, axis=1)          # (m, sum sizes): step-major order
    if appender is not None:
        appender.append_block(block, sizes, t, [c.id for c in conns])
        return
    head = mcap_append.RECORD_HEADER.itemsize
    bounds = np.concatenate(([0], np.cumsum(sizes)))
    for k in range(m):
        for j, conn in enumerate(conns):
            writer.write(conn, int(t[k]), block[k, bounds[j] + head:bounds[j + 1]].tobytes())
