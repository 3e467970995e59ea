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
import numpy as np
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


def relative_flat(msg: dict, index: int) -> tuple:
    """:func:`relative_fields` as the six floats ``rel_pos_world + rel_acc_world`` (the
    lockstep fast path's form, :mod:`drone_agent.agent_endpoint`)."""
    f = relative_fields(msg, index)
    return tuple(f['rel_pos_world'].tolist()) + tuple(f['rel_acc_world'].tolist())


def imu_flat(msg: dict) -> tuple:
    """Decoded sensor_msgs/Imu, checked -> ``(x, y, z, w, p, q, r)``: the unit quaternion
    ``q_world_drone`` and ``omega_drone_frd`` [rad/s] (the lockstep fast path's form,
    :mod:`drone_agent.agent_endpoint`)."""
    fa = cv.finite_array
    return (tuple(fa(msg['orientation'], 'imu orientation', True).tolist())
            + tuple(fa(msg['angular_velocity'], 'imu angular_velocity').tolist()))


def imu_fields(msg: dict) -> dict:
    """Decoded sensor_msgs/Imu -> ``R_world_drone``, ``omega_drone_frd`` [rad/s]."""
    return imu_from_flat(imu_flat(msg))


def relative_from_flat(v: tuple) -> dict:
    """:func:`relative_flat`'s six floats -> :func:`relative_fields`' arrays."""
    return {'rel_pos_world': np.array(v[:3]), 'rel_acc_world': np.array(v[3:])}


def imu_from_flat(v: tuple) -> dict:
    """:func:`imu_flat`'s seven floats -> :func:`imu_fields`' ``R_world_drone`` and
    ``omega_drone_frd``."""
    return {'R_world_drone': so3.quat_to_rot(np.array(v[:4])),
            'omega_drone_frd': np.array(v[4:])}


# The radio's values in the fast path's form (radio_flat): the message's own order from
# the payload orientation to force_des (the position is not used by an agent).
RADIO_FLAT = (('orientation', 4), ('velocity_world', 3), ('acceleration_world', 3),
              ('angular_velocity_body', 3), ('angular_acceleration_body', 3),
              ('q_des_world', 3), ('dq_des_world', 3), ('force_des', 1))


def radio_flat(msg: dict, index: int) -> tuple:
    """Decoded PayloadRadio, checked -> ``(seq, stamp_ns, values)``, ``values`` the 23
    floats of :data:`RADIO_FLAT` (velocity as sent: an agent does not use it)."""
    _own(msg, index, 'radio')
    fa = cv.finite_array
    q_des = fa(msg['q_des_world'], 'q_des')
    if not float(q_des @ q_des) > 0.0:
        raise cv.BadMessage('radio q_des_world is zero')
    force = cv.finite_float(msg['force_des'], 'force_des')
    if force < 0.0:
        raise cv.BadMessage(f'radio force_des must be >= 0, got {force}')
    quat = fa(msg['orientation'], 'payload orientation', True)
    omega = fa(msg['angular_velocity_body'], 'angular_velocity')
    domega = fa(msg['angular_acceleration_body'], 'angular_acceleration')
    dq_des = fa(msg['dq_des_world'], 'dq_des')
    acc = fa(msg['acceleration_world'], 'acceleration')
    values = (tuple(quat.tolist()) + tuple(float(v) for v in msg['velocity_world'])
              + tuple(acc.tolist()) + tuple(omega.tolist()) + tuple(domega.tolist())
              + tuple(q_des.tolist()) + tuple(dq_des.tolist()) + (force,))
    return int(msg['seq']), wire.stamp_ns(msg), values


def sample_from_flat(stamp_ns: int, v: tuple) -> rf.RadioSample:
    """:func:`radio_flat`'s values -> :class:`~drone_agent.radio_fallback.RadioSample`."""
    return rf.RadioSample(
        stamp_ns=stamp_ns, R_world_payload=so3.quat_to_rot(np.array(v[0:4])),
        omega_payload_frd=np.array(v[10:13]), domega_payload_frd=np.array(v[13:16]),
        q_des_world=np.array(v[16:19]), dq_des_world=np.array(v[19:22]), force_des=v[22],
        acc_payload_world=np.array(v[7:10]))


def radio_sample(msg: dict, index: int) -> tuple:
    """Decoded PayloadRadio -> ``(seq, RadioSample)``."""
    seq, stamp_ns, values = radio_flat(msg, index)
    return seq, sample_from_flat(stamp_ns, values)


def to_inputs(msgs: dict, index: int):
    """The decoded ``relative``, ``imu`` and ``radio`` messages of one lockstep step -> the
    core's inputs (what the node computes, the radio being fresh). Raises BadMessage or
    ValueError (the core's own checks)."""
    _seq, sample = radio_sample(msgs['radio'], index)
    _case, _age, fields = rf.radio_fields(rf.FallbackConfig(1.0, 1.0), sample,
                                          sample.stamp_ns)
    return core.AgentInputs(**relative_fields(msgs['relative'], index),
                            **imu_fields(msgs['imu']), **fields)
