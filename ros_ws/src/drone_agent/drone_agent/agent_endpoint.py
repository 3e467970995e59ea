"""One drone agent's messages in and out as serialized CDR (pure; no ROS): what
``drone_agent_node`` does with each message it receives, so that the node only subscribes
and publishes.

:meth:`AgentEndpoint.on_message` takes the bytes of an onboard ``relative`` or ``imu``
sample or of the ``radio``, decodes and checks them (:mod:`drone_agent.agent_io`; a bad
message raises :class:`Rejected` and is never stored), hands them to the
:class:`drone_agent.agent_runner.AgentRunner` and returns the bytes of the drone command to
publish (a new step's, or the cached one again for the simulator's re-request) with the
computed step.

The lockstep fast path (``timing: lockstep`` with ``control.backend: compiled``, the
runner's ``flat`` set): each message of the senders' layout (their frame ids; any other
takes the general path) is unpacked into its flat floats (``wire.Codec.unpacker``) and
accepted by checks on those floats (drone index, every float finite by one sum, unit
quaternion, ``q_des`` non-zero, ``force_des >= 0``); a message that does not pass them
takes the general path, which rejects it with the general path's reason (or accepts it: it
then travels as the general path's checked values). The step is then one kernel call on the
floats (``agent_compiled.FlatStep``) and the command is packed by one ``struct`` call
(``wire.Codec.packer``). Either path gives the same command bytes and the same
rejections for the same messages (``test/test_agent_endpoint.py``).
"""
from __future__ import annotations

import math

from drone_agent import agent_io
from drone_agent import agent_runner
from payload_common import conversions as cv
from payload_common import frames
from payload_common import lockstep
from payload_common import validate
from payload_common import wire

_NS = 1_000_000_000
SLOTS = ('relative', 'imu', 'radio')


class Rejected(ValueError):
    """A message that failed its decoding or its checks (not stored, nothing computed)."""


def _unit(q: tuple) -> bool:
    """``conversions.finite_array``'s unit-norm test on four finite floats."""
    return abs(math.sqrt(sum([v * v for v in q])) - 1.0) <= validate.UNIT_QUATERNION_TOL


class AgentEndpoint:
    """Agent ``index``'s message handling (module doc); ``runner`` its
    :class:`~drone_agent.agent_runner.AgentRunner`, ``dt_ns`` the control period [ns]
    (the command's ``step`` is its stamp over it)."""

    def __init__(self, runner: agent_runner.AgentRunner, index: int, dt_ns: int) -> None:
        self.runner, self.index, self.dt_ns = runner, int(index), int(dt_ns)
        self.fast = runner.flat is not None
        self.last_cmd: bytes | None = None
        self._encode = wire.DRONE_COMMAND.packer(
            {'frame_id': frames.drone_frame(self.index), 'drone_index': self.index})
        # The messages of the simulator's and the controller's layout (their frame ids)
        # unpack in one struct call; any other layout takes the general path.
        rel, imu, radio = wire.RELATIVE_MEASUREMENT, wire.IMU, wire.PAYLOAD_RADIO
        world = {'frame_id': frames.WORLD_NED}
        self._unpack = (rel.unpacker(world), imu.unpacker(
            {'frame_id': frames.drone_frame(self.index)}), radio.unpacker(world))
        at = wire.Codec.unpacked_index
        self._rel = (at(rel, 'drone_index'), at(rel, 'relative_position_world'))
        self._imu = (at(imu, 'orientation'), at(imu, 'angular_velocity'))
        self._radio = (at(radio, 'drone_index'), at(radio, 'seq'), at(radio, 'orientation'),
                       at(radio, 'q_des_world'))
        self._handlers = {'relative': self._relative, 'imu': self._imu_sample,
                          'radio': self._radio_msg}

    def on_message(self, slot: str, data: bytes) -> tuple:
        """``(command bytes to publish or None, Computed or None)`` for the message
        ``data`` of ``slot`` (:data:`SLOTS`); raises :class:`Rejected`."""
        try:
            status, computed = self._handlers[slot](data)
        except (wire.WireError, cv.BadMessage, ValueError) as exc:   # ValueError: the core
            raise Rejected(str(exc)) from None
        if status == lockstep.DUPLICATE:
            return self.last_cmd, None
        if computed is None or computed.outputs is None:
            return None, computed
        o = computed.outputs
        ns = computed.stamp_ns
        self.last_cmd = self._encode(
            ns // _NS, ns % _NS, ns // self.dt_ns, o.thrust, o.torque_body.tolist(),
            o.u_world.tolist(), o.Phi_d.tolist(), o.q_hat.tolist(), o.dq_hat.tolist())
        return self.last_cmd, computed

    # --- one handler per slot: the fast path's checks, else the general path -----------

    def _relative(self, data: bytes) -> tuple:
        r = self._unpack[0](data) if self.fast else None
        if r is not None:
            i, p = self._rel
            values = r[p:p + 6]
            if r[i] == self.index and validate.floats_finite(values):
                return self.runner.on_flat('relative', r[0] * _NS + r[1], values)
        msg = wire.RELATIVE_MEASUREMENT.decode(data)
        if self.fast:
            return self.runner.on_flat('relative', wire.stamp_ns(msg),
                                       agent_io.relative_flat(msg, self.index))
        return self.runner.on_onboard('relative', wire.stamp_ns(msg),
                                      agent_io.relative_fields(msg, self.index))

    def _imu_sample(self, data: bytes) -> tuple:
        r = self._unpack[1](data) if self.fast else None
        if r is not None:
            q, w = self._imu
            values = r[q:q + 4] + r[w:w + 3]
            if validate.floats_finite(values) and _unit(values[:4]):
                return self.runner.on_flat('imu', r[0] * _NS + r[1], values)
        msg = wire.IMU.decode(data)
        if self.fast:
            return self.runner.on_flat('imu', wire.stamp_ns(msg), agent_io.imu_flat(msg))
        return self.runner.on_onboard('imu', wire.stamp_ns(msg), agent_io.imu_fields(msg))

    def _radio_msg(self, data: bytes) -> tuple:
        r = self._unpack[2](data) if self.fast else None
        if r is not None:
            i, s, o, d = self._radio
            values = r[o:o + 23]
            q0, q1, q2 = r[d:d + 3]
            if (r[i] == self.index and validate.floats_finite(values) and _unit(values[:4])
                    and q0 * q0 + q1 * q1 + q2 * q2 > 0.0 and values[22] >= 0.0):
                return self.runner.on_flat('radio', r[0] * _NS + r[1], values, r[s])
        msg = wire.PAYLOAD_RADIO.decode(data)
        if self.fast:
            seq, stamp_ns, values = agent_io.radio_flat(msg, self.index)
            return self.runner.on_flat('radio', stamp_ns, values, seq)
        return self.runner.on_radio(*agent_io.radio_sample(msg, self.index))
