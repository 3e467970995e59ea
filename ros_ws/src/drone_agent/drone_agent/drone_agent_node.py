"""ROS wrapper of one drone agent (``agent_control`` or ``baseline_agent``); no maths here.

Start one per drone, in its namespace, with its index::

    drone_agent_node --ros-args -r __ns:=/drone_3 -p drone_index:=3 \\
        --params-file payload_transport.yaml -p use_sim_time:=true

Topics, types and QoS from the registry (payload_common.topics; RELIABLE, KEEP_LAST 1000).
Subscribes (onboard information only):
/payload/state (what the payload transmits), relative_measurement (own relative position
and acceleration), imu (own attitude and body rates), link_setpoint (own link set-point).
Publishes: cmd (thrust [N], torque [N m], body FRD), ~/rejected (rejected inputs),
/graph/ready (once, when its own endpoints are matched: the simulator's start gate).
Parameters: drone_index (1..4) and the ``agent`` role of payload_common.params.

Lockstep: step k is computed once the four inputs stamped k are there; a repeat of the last
step's inputs re-publishes the cached command (the simulator's re-request). Each input is
decoded and checked when it arrives; a bad one is rejected then and never stored, so the
step waits for a good copy. Messages travel as serialized CDR (payload_common.wire).
"""
from drone_agent import agent_control as core
from drone_agent import config as agent_config
from payload_common import conversions as cv
from payload_common import frames
from payload_common import lockstep
from payload_common import so3
from payload_common import topics
from payload_common import wire
from payload_common.ros.node_runtime import RejectCounter, run
from payload_common.ros.ros_params import declare_for_role, declare_int
from payload_common.ros.topics import publisher, ReadyAnnouncer, subscription
from rclpy.node import Node

# Input slot -> (topic: absolute, or relative inside the drone's namespace; codec).
INPUTS = {'payload': (topics.PAYLOAD_STATE, wire.PAYLOAD_STATE),
          'relative': (topics.RELATIVE_MEASUREMENT, wire.RELATIVE_MEASUREMENT),
          'imu': (topics.IMU, wire.IMU),
          'setpoint': (topics.LINK_SETPOINT, wire.LINK_SETPOINT)}
SLOTS = tuple(INPUTS)


class DroneAgentNode(Node):
    """One drone's onboard agent (see module doc)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('drone_agent', **kwargs)
        self._index = declare_int(self, 'drone_index', 1, 1, topics.N_DRONES,
                                  'index of this drone (joint rho_i of Assumption-1)',
                                  read_only=True)
        flat = declare_for_role(self, 'agent')
        self._cfg, self._dt = agent_config.build(flat, self._index)
        self._law = agent_config.law(self._cfg)   # paper / tracking, or the baseline
        self._state = self._law.initial_state(self._cfg)
        self._sync = lockstep.StepCollector(SLOTS)
        self._last_cmd = None
        self._frame = frames.drone_frame(self._index)

        own = topics.drone_topic
        self._pub_cmd = publisher(self, own(self._index, topics.DRONE_CMD), relative=True)
        self._reject = RejectCounter(self)
        for slot, (name, codec) in INPUTS.items():
            subscription(self, name if name.startswith('/') else own(self._index, name),
                         lambda data, s=slot, c=codec: self._on_input(s, c, data),
                         relative=True, raw=True)
        self._ready = ReadyAnnouncer(self, topics.agent(self._index))  # start gate

    def _on_input(self, slot: str, codec: wire.Codec, data: bytes) -> None:
        """Decode and check one input as it arrives (the simulator's three come before the
        set-point, so only the set-point's share of the work is left on the critical path);
        compute the step when its last input is in."""
        try:
            msg = codec.decode(data)
            fields = slot_fields(slot, msg, self._index)
        except (wire.WireError, cv.BadMessage) as exc:
            self._reject(slot, str(exc))
            return
        status, inputs = self._sync.add(slot, wire.stamp_ns(msg), (msg, fields))
        if status == lockstep.DUPLICATE and self._last_cmd is not None:
            self._pub_cmd.publish(self._last_cmd)
        if inputs is None:
            return
        try:
            core_inputs = agent_inputs(part for _msg, part in inputs.values())
            self._state, out = self._law.step(self._cfg, self._state, core_inputs, self._dt)
        except ValueError as exc:
            self._reject(slot, str(exc))
            return
        pay = inputs['payload'][0]
        self._last_cmd = wire.DRONE_COMMAND.encode({
            'sec': pay['sec'], 'nanosec': pay['nanosec'], 'frame_id': self._frame,
            'step': pay['step'], 'drone_index': self._index, 'thrust': out.thrust,
            'torque_body': out.torque_body, 'force_des_world': out.u_world,
            'attitude_des_euler': out.Phi_d, 'q_hat_world': out.q_hat,
            'dq_hat_world': out.dq_hat})
        self._pub_cmd.publish(self._last_cmd)


def slot_fields(slot: str, msg: dict, index: int) -> dict:
    """One decoded input message -> its share of the core's :class:`AgentInputs` fields.

    Raises BadMessage (non-finite or non-unit values, a message for another drone).
    """
    fa = cv.finite_array
    if slot == 'payload':
        return {'R_world_payload': so3.quat_to_rot(fa(msg['orientation'],
                                                      'payload orientation', True)),
                'omega_payload_frd': fa(msg['angular_velocity_body'], 'angular_velocity'),
                'domega_payload_frd': fa(msg['angular_acceleration_body'],
                                         'angular_acceleration'),
                'acc_payload_world': fa(msg['acceleration_world'], 'acceleration')}
    if slot == 'imu':
        return {'R_world_drone': so3.quat_to_rot(fa(msg['orientation'], 'imu orientation',
                                                    True)),
                'omega_drone_frd': fa(msg['angular_velocity'], 'imu angular_velocity')}
    if msg['drone_index'] != index:
        raise cv.BadMessage(f'{slot} message for drone {msg["drone_index"]} on the topics '
                            f'of drone {index}')
    if slot == 'relative':
        return {'rel_pos_world': fa(msg['relative_position_world'], 'relative_position'),
                'rel_acc_world': fa(msg['relative_acceleration_world'],
                                    'relative_acceleration')}
    if slot == 'setpoint':
        return {'q_des_world': fa(msg['q_des_world'], 'q_des'),
                'dq_des_world': fa(msg['dq_des_world'], 'dq_des'),
                'force_des': cv.finite_float(msg['force_des'], 'force_des')}
    raise KeyError(f'unknown input slot {slot!r}')


def agent_inputs(parts) -> core.AgentInputs:
    """The :func:`slot_fields` of the four inputs of one step -> the core's inputs (raises
    ValueError from the core's own checks, e.g. a negative force)."""
    merged = {}
    for part in parts:
        merged.update(part)
    return core.AgentInputs(**merged)


def to_inputs(msgs: dict, index: int) -> core.AgentInputs:
    """The four decoded messages of one step -> the core's inputs (what the node computes
    from :func:`slot_fields` as the messages arrive).

    Raises BadMessage (non-finite or non-unit values, wrong drone) or ValueError (the core's
    own checks, e.g. a negative force).
    """
    return agent_inputs(slot_fields(slot, msgs[slot], index) for slot in SLOTS)


def main(args=None) -> None:
    raise SystemExit(run(DroneAgentNode, 'drone_agent', args))
