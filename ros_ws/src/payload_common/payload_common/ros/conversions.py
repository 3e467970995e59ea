"""numpy / sim time -> message objects (the message half of payload_common.conversions).

Only what is still built as a message object lives here (the lockstep messages travel as
CDR bytes, payload_common.wire). Quaternions are [x, y, z, w].
"""
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion, TransformStamped
import numpy as np
from payload_msgs.msg import CommandStatus, SimStatus
from tf2_msgs.msg import TFMessage

from payload_common import frames


def array_to_quaternion(q) -> Quaternion:
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds of sim time -> builtin_interfaces/Time (raises on negative)."""
    ns = int(ns)
    if ns < 0:
        raise ValueError(f'negative time {ns} ns')
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def world_tf_static():
    """tf2_msgs/TFMessage of the one static transform ``world`` (ENU) -> ``world_ned``
    (payload_common.frames), stamped 0."""
    tf = TransformStamped(child_frame_id=frames.WORLD_NED)
    tf.header.stamp = ns_to_stamp(0)
    tf.header.frame_id = frames.WORLD_ENU
    tf.transform.rotation = array_to_quaternion(frames.quat_enu_ned())
    return TFMessage(transforms=[tf])


def sim_status(act, finished: bool, rejected: int, t_ns: int) -> SimStatus:
    """payload_msgs/SimStatus of a simulator-server ``Status`` (``finished``: a ``Finish``)
    action (payload_sim.lockstep_server) at sim time ``t_ns`` [ns], ``rejected`` messages so
    far."""
    msg = SimStatus(step=act.step, command_timeouts=act.timeouts,
                    missing_drones=[int(i) for i in act.missing], rejected_messages=rejected,
                    finished=finished, reason=act.reason)
    if act.latency_ms is not None:
        msg.step_latency_median_ms, msg.step_latency_p99_ms = act.latency_ms
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frames.WORLD_NED
    return msg


def command_status(fields: dict) -> CommandStatus:
    """payload_msgs/CommandStatus of ``payload_sim.realtime_loop.command_status`` fields."""
    msg = CommandStatus(step=int(fields['step']), late_ticks=int(fields['late_ticks']),
                        command_age=np.asarray(fields['command_age'], dtype=float),
                        mode=np.asarray(fields['mode'], dtype=np.uint8))
    for name in ('hold_ticks', 'level_ticks', 'hold_events', 'level_events'):
        setattr(msg, name, np.asarray(fields[name], dtype=np.uint64))
    msg.header.stamp = ns_to_stamp(fields['t_ns'])
    return msg
