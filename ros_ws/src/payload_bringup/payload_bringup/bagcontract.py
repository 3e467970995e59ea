"""The bag contract: which topics a flight bag holds, of which type, encoded by which codec.

One table read by the bag writer (:mod:`payload_bringup.bagwrite`, the in-process mode) and
the bag reader/analysis (:mod:`payload_bringup.analyze`); the graph's recorder writes the
same topics (and more). Per control step k (t_k = k / rate_hz; header stamps and bag
timestamps are sim time [ns]):

- ``/clock`` rosgraph_msgs/Clock;
- ``/sim/payload/odom`` and ``/sim/drone_<i>/odom`` nav_msgs/Odometry, frame ``world_ned``,
  child ``payload_frd`` / ``drone_<i>/base_link_frd``; pose = position and
  ``q_world_child`` [x, y, z, w]; twist.linear = ``R_world_child^T v_world`` (child frame,
  REP-105), twist.angular = body rates; covariances zero;
- ``/payload/reference`` geometry_msgs/PoseStamped (``world_ned``);
- ``/drone_<i>/link_setpoint`` payload_msgs/LinkSetpoint (``world_ned``, drone_index i);
- ``/drone_<i>/cmd`` payload_msgs/DroneCommand (``drone_<i>/base_link_frd``, drone_index i).

Once at the first step: ``/sim/params`` std_msgs/String (the YAML of
:func:`payload_common.params.params_file_text`) and ``/tf_static`` tf2_msgs/TFMessage
(``world`` ENU -> ``world_ned``). The graph's recorder also has ``/sim/status``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from payload_common import frames, wire

N_DRONES = 4
CLOCK = '/clock'
PARAMS = '/sim/params'
TF_STATIC = '/tf_static'
STATUS = '/sim/status'
PAYLOAD_ODOM = '/sim/payload/odom'
REFERENCE = '/payload/reference'
PARAMS_TYPE = 'std_msgs/msg/String'
TF_STATIC_TYPE = 'tf2_msgs/msg/TFMessage'
STATUS_TYPE = 'payload_msgs/msg/SimStatus'


def drone_odom(i: int) -> str:
    """Odometry topic of drone ``i`` (1-based)."""
    return f'/sim/drone_{i}/odom'


def drone_cmd(i: int) -> str:
    return f'/drone_{i}/cmd'


def link_setpoint(i: int) -> str:
    return f'/drone_{i}/link_setpoint'


@dataclass(frozen=True)
class StepTopic:
    """A topic with one message per control step, all of one fixed layout.

    ``strings``: the constant string fields (frame ids); ``constants``: constant numeric
    fields (the drone index).
    """

    name: str
    codec: wire.Codec
    strings: dict = field(default_factory=dict)
    constants: dict = field(default_factory=dict)

    @property
    def msgtype(self) -> str:
        return self.codec.type_name


def _odom(name: str, child: str) -> StepTopic:
    return StepTopic(name, wire.ODOMETRY, {'frame_id': frames.WORLD_NED, 'child_frame_id': child})


def step_topics() -> list:
    """Every per-step topic of the contract, in the order the writer interleaves them."""
    out = [StepTopic(CLOCK, wire.CLOCK), _odom(PAYLOAD_ODOM, frames.PAYLOAD_FRD)]
    out += [_odom(drone_odom(i), frames.drone_frame(i)) for i in range(1, N_DRONES + 1)]
    out.append(StepTopic(REFERENCE, wire.POSE_STAMPED, {'frame_id': frames.WORLD_NED}))
    out += [StepTopic(link_setpoint(i), wire.LINK_SETPOINT, {'frame_id': frames.WORLD_NED},
                      {'drone_index': i}) for i in range(1, N_DRONES + 1)]
    out += [StepTopic(drone_cmd(i), wire.DRONE_COMMAND, {'frame_id': frames.drone_frame(i)},
                      {'drone_index': i}) for i in range(1, N_DRONES + 1)]
    return out


def analysed_topics() -> dict:
    """``{topic: codec}`` of the topics the analysis decodes (all but /clock)."""
    return {t.name: t.codec for t in step_topics() if t.name != CLOCK}
