"""numpy / sim time -> message objects (the message half of payload_common.conversions).

Only what is still built as a message object lives here (the lockstep messages travel as
CDR bytes, payload_common.wire). Quaternions are [x, y, z, w].
"""
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion, TransformStamped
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
