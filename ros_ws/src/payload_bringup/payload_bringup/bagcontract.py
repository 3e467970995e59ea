"""The bag contract: which topics a flight bag holds, of which type, encoded by which codec.

Names, types and codecs come from the graph's topics registry (:mod:`payload_common.topics`);
this module adds what a bag of the in-process mode needs on top: the constant frame ids
and drone indices of each per-step topic and the order the writer interleaves them. Read
by the bag writer (:mod:`payload_bringup.bagwrite`, the in-process mode) and
the bag reader/analysis (:mod:`payload_bringup.analyze`); the graph's recorder writes the
same topics (and more). Per control step k (t_k = k / rate_hz; header stamps and bag
timestamps are sim time [ns]):

- ``/clock`` rosgraph_msgs/Clock;
- ``/sim/payload/odom`` and ``/sim/drone_<i>/odom`` nav_msgs/Odometry, frame ``world_ned``,
  child ``payload_frd`` / ``drone_<i>/base_link_frd``; pose = position and
  ``q_world_child`` [x, y, z, w]; twist.linear = ``R_world_child^T v_world`` (child frame,
  REP-105), twist.angular = body rates; covariances zero;
- ``/payload/reference`` geometry_msgs/PoseStamped (``world_ned``);
- ``/drone_<i>/radio`` payload_msgs/PayloadRadio (``world_ned``, drone_index i, seq = k):
  what the payload transmitted at step k and link i's set-point;
- ``/drone_<i>/cmd`` payload_msgs/DroneCommand (``drone_<i>/base_link_frd``, drone_index i);
- ``/sim/drone_<i>/applied`` payload_msgs/DroneCommand: what the actuators delivered over
  step k (thrust, torque_body; the diagnostics fields zero), stamped t_k, for every step
  the simulator integrated (not the last one).

Once at the first step: ``/sim/params`` std_msgs/String (the YAML of
:func:`payload_common.params.params_file_text`) and ``/tf_static`` tf2_msgs/TFMessage
(``world`` ENU -> ``world_ned``). The graph's recorder also has ``/sim/status``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from payload_common import frames, topics, wire

N_DRONES = topics.N_DRONES
CLOCK = topics.CLOCK
PARAMS = topics.SIM_PARAMS
TF_STATIC = topics.TF_STATIC
STATUS = topics.SIM_STATUS
PAYLOAD_ODOM = topics.PAYLOAD_ODOM
REFERENCE = topics.REFERENCE
PARAMS_TYPE = topics.topic(PARAMS).type
TF_STATIC_TYPE = topics.topic(TF_STATIC).type
STATUS_TYPE = topics.topic(STATUS).type
drone_odom = topics.drone_odom
drone_cmd = topics.drone_cmd
drone_applied = topics.drone_applied
radio = topics.radio
link_setpoint = topics.link_setpoint   # bags recorded before issue 10
LEGACY_TOPICS = tuple(link_setpoint(i) for i in range(1, N_DRONES + 1))


@dataclass(frozen=True)
class StepTopic:
    """A topic with one message per control step, all of one fixed layout.

    ``strings``: the constant string fields (frame ids); ``constants``: constant numeric
    fields (the drone index).
    """

    name: str
    strings: dict = field(default_factory=dict)
    constants: dict = field(default_factory=dict)

    @property
    def codec(self) -> wire.Codec:
        return topics.topic(self.name).codec

    @property
    def msgtype(self) -> str:
        return self.codec.type_name


def _odom(name: str, child: str) -> StepTopic:
    return StepTopic(name, {'frame_id': frames.WORLD_NED, 'child_frame_id': child})


def step_topics() -> list:
    """Every per-step topic of the contract, in the order the writer interleaves them."""
    out = [StepTopic(CLOCK), _odom(PAYLOAD_ODOM, frames.PAYLOAD_FRD)]
    out += [_odom(drone_odom(i), frames.drone_frame(i)) for i in range(1, N_DRONES + 1)]
    out.append(StepTopic(REFERENCE, {'frame_id': frames.WORLD_NED}))
    out += [StepTopic(radio(i), {'frame_id': frames.WORLD_NED}, {'drone_index': i})
            for i in range(1, N_DRONES + 1)]
    out += [StepTopic(drone_cmd(i), {'frame_id': frames.drone_frame(i)}, {'drone_index': i})
            for i in range(1, N_DRONES + 1)]
    out += applied_topics()
    return out


def applied_topics() -> list:
    """The actuators' delivered thrust and torque (one message per integrated step)."""
    return [StepTopic(drone_applied(i), {'frame_id': frames.drone_frame(i)},
                      {'drone_index': i}) for i in range(1, N_DRONES + 1)]


def analysed_topics() -> dict:
    """``{topic: codec}`` of the topics the analysis decodes (all but /clock; and the
    set-points of bags recorded before issue 10)."""
    out = {t.name: t.codec for t in step_topics() if t.name != CLOCK}
    out.update(dict.fromkeys(LEGACY_TOPICS, wire.LINK_SETPOINT))
    return out
