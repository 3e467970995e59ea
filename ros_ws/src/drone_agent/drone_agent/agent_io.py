"""A drone agent's decoded input messages -> its core's input fields (pure; no ROS).

The node receives serialized CDR and decodes it with :mod:`payload_common.wire` into dicts
of floats; these functions check them (:class:`payload_common.conversions.BadMessage` for a
non-finite or non-unit value, or a message meant for another drone) and return the share of
:class:`drone_agent.agent_control.AgentInputs` each message carries: onboard ``relative``
(relative position / acceleration), onboard ``imu`` (attitude, body rates) and the
``radio`` (:class:`drone_agent.radio_fallback.RadioSample`: what the payload transmits and
this drone's link set-point).
"""
from __future__ import annotations

from drone_agent import agent_control as core
from drone_agent import radio_fallback as rf
from payload_common import conversions as cv
from payload_common import so3
from payload_common import wire


def _own(msg: dict, index: int, what: str) -> None:
    if msg['drone_index'] != index:
        raise cv.BadMessage(f'{what} message for drone {msg["drone_index"]} on the topics of '
                            f'drone {index}')


def relative_fields(msg: dict, index: int) -> dict:
    """Decoded RelativeMeasurement -> ``rel_pos_world`` [m], ``rel_acc_world`` [m/s^2]."""
    _own(msg, index, 'relative')
    fa = cv.finite_array
    return {'rel_pos_world': fa(msg['relative_position_world'], 'relative_position'),
            'rel_acc_world': fa(msg['relative_acceleration_world'], 'relative_acceleration')}


def imu_fields(msg: dict) -> dict:
    """Decoded sensor_msgs/Imu -> ``R_world_drone``, ``omega_drone_frd`` [rad/s]."""
    fa = cv.finite_array
    return {'R_world_drone': so3.quat_to_rot(fa(msg['orientation'], 'imu orientation', True)),
            'omega_drone_frd': fa(msg['angular_velocity'], 'imu angular_velocity')}


def radio_sample(msg: dict, index: int) -> tuple:
    """Decoded PayloadRadio -> ``(seq, RadioSample)``."""
    _own(msg, index, 'radio')
    fa = cv.finite_array
    q_des = fa(msg['q_des_world'], 'q_des')
    if not float(q_des @ q_des) > 0.0:
        raise cv.BadMessage('radio q_des_world is zero')
    force = cv.finite_float(msg['force_des'], 'force_des')
    if force < 0.0:
        raise cv.BadMessage(f'radio force_des must be >= 0, got {force}')
    return int(msg['seq']), rf.RadioSample(
        stamp_ns=wire.stamp_ns(msg),
        R_world_payload=so3.quat_to_rot(fa(msg['orientation'], 'payload orientation', True)),
        omega_payload_frd=fa(msg['angular_velocity_body'], 'angular_velocity'),
        domega_payload_frd=fa(msg['angular_acceleration_body'], 'angular_acceleration'),
        q_des_world=q_des, dq_des_world=fa(msg['dq_des_world'], 'dq_des'), force_des=force,
        acc_payload_world=fa(msg['acceleration_world'], 'acceleration'))


def to_inputs(msgs: dict, index: int):
    """The decoded ``relative``, ``imu`` and ``radio`` messages of one lockstep step -> the
    core's inputs (what the node computes, the radio being fresh). Raises BadMessage or
    ValueError (the core's own checks)."""
    _seq, sample = radio_sample(msgs['radio'], index)
    _case, _age, fields = rf.radio_fields(rf.FallbackConfig(1.0, 1.0), sample,
                                          sample.stamp_ns)
    return core.AgentInputs(**relative_fields(msgs['relative'], index),
                            **imu_fields(msgs['imu']), **fields)
