"""The simulator's outputs of one step as CDR bytes (pure: payload_common.wire, no ROS).

:func:`lockstep_messages` are the lockstep inputs (clock, payload state, relative
measurements, IMUs), :func:`truth_messages` the ground truth (odometries), and
:func:`decode_command` checks a received command; topics and frames are those of
``payload_sim.sim_node``. Twist convention of the odometries (REP-105): linear
and angular velocity in the child frame.

The node encodes with :class:`StepMessages`: the same bytes (``test/test_sim_messages.py``)
from ``wire`` packers built once, with the constant frame ids and the constant fields
(covariances) in their layouts, one ``struct`` call per message and no dicts; the two
functions are the readable form of what it sends.
"""
from payload_common import conversions as cv
from payload_common import frames
from payload_common import scene
from payload_common import scene_cdr
from payload_common import so3
from payload_common import topics
from payload_common import wire
from payload_sim import simulator

N_DRONES = 4
# sensor_msgs/Imu: linear acceleration not provided (covariance[0] = -1, REP-145).
NO_LINEAR_ACCELERATION = (-1.0,) + (0.0,) * 8


def _odom(stamp: dict, child: str, pos, quat, vel_world, omega_body, r_world_body) -> bytes:
    return wire.ODOMETRY.encode({**stamp, 'frame_id': frames.WORLD_NED, 'child_frame_id': child,
                                 'position': pos, 'orientation': quat,
                                 'linear': r_world_body.T @ vel_world, 'angular': omega_body})


def lockstep_messages(cfg: simulator.SimConfig, run: simulator.SimRun) -> tuple:
    """The lockstep inputs of step ``run.k`` as CDR bytes: clock, payload state, relative
    measurements, imus (see the module doc for topics and frames). Draws the step's noise."""
    meas = simulator.measure(cfg, run)
    stamp = wire.stamp_fields(run.t_ns(cfg))
    p = meas.payload
    state = wire.PAYLOAD_STATE.encode({
        **stamp, 'frame_id': frames.WORLD_NED, 'step': run.k, 'position': p.pos_world,
        'orientation': p.quat_world_payload, 'velocity_world': p.vel_world,
        'acceleration_world': p.acc_world, 'angular_velocity_body': p.omega_body,
        'angular_acceleration_body': p.domega_body})
    rels, imus = [], []
    for i in range(N_DRONES):
        rels.append(wire.RELATIVE_MEASUREMENT.encode({
            **stamp, 'frame_id': frames.WORLD_NED, 'step': run.k, 'drone_index': i + 1,
            'relative_position_world': meas.relative.pos_rel_world[i],
            'relative_acceleration_world': meas.relative.acc_rel_world[i]}))
        imus.append(wire.IMU.encode({
            **stamp, 'frame_id': frames.drone_frame(i + 1),
            'orientation': meas.drones.quat_world_drone[i],
            'angular_velocity': meas.drones.omega_body[i],
            'linear_acceleration_covariance': NO_LINEAR_ACCELERATION}))
    return wire.CLOCK.encode(stamp), state, rels, imus


def truth_messages(cfg: simulator.SimConfig, run: simulator.SimRun) -> list:
    """The ground truth of step ``run.k`` as CDR bytes, in the order payload odometry,
    drone odometries, then what the actuators delivered over the previous step (stamped
    ``t_{k-1}``; None at step 0). No noise drawn: the order relative to
    :func:`lockstep_messages` does not matter."""
    kin = simulator.truth(cfg, run)
    stamp = wire.stamp_fields(run.t_ns(cfg))
    st = run.state
    drone_odoms = [_odom(stamp, frames.drone_frame(i + 1), kin.pos_world[i],
                         so3.rot_to_quat(st.R_world_drone[i]), kin.vel_world[i],
                         st.omega_drone[i], st.R_world_drone[i]) for i in range(N_DRONES)]
    odom = _odom(stamp, frames.PAYLOAD_FRD, st.pos_world, so3.rot_to_quat(st.R_world_payload),
                 st.vel_world, st.omega_payload, st.R_world_payload)
    applied = [None] * N_DRONES
    if run.applied is not None and run.k > 0:
        prev = wire.stamp_fields((run.k - 1) * cfg.dt_ns)
        applied = [wire.DRONE_COMMAND.encode({
            **prev, 'frame_id': frames.drone_frame(i + 1), 'step': run.k - 1,
            'drone_index': i + 1, 'thrust': run.applied.thrust[i],
            'torque_body': run.applied.torque_body[i]}) for i in range(N_DRONES)]
    return [odom, *drone_odoms, *applied]


class StepMessages:
    """:func:`lockstep_messages` and :func:`truth_messages` of one configuration, byte for
    byte, at a fraction of their cost (module doc): :meth:`lockstep`, :meth:`truth`."""

    def __init__(self, cfg: simulator.SimConfig) -> None:
        self._cfg = cfg
        world = {'frame_id': frames.WORLD_NED}
        drones = range(1, N_DRONES + 1)
        self._clock = wire.CLOCK.packer({})
        self._state = wire.PAYLOAD_STATE.packer(world)
        self._rel = [wire.RELATIVE_MEASUREMENT.packer({**world, 'drone_index': i})
                     for i in drones]
        self._imu = [wire.IMU.packer({
            'frame_id': frames.drone_frame(i), 'orientation_covariance': None,
            'angular_velocity_covariance': None, 'linear_acceleration': None,
            'linear_acceleration_covariance': NO_LINEAR_ACCELERATION}) for i in drones]
        no_cov = {**world, 'pose_covariance': None, 'twist_covariance': None}
        self._odom = [wire.ODOMETRY.packer({**no_cov, 'child_frame_id': child}) for child in
                      (frames.PAYLOAD_FRD, *(frames.drone_frame(i) for i in drones))]
        self._applied = [wire.DRONE_COMMAND.packer({
            'frame_id': frames.drone_frame(i), 'drone_index': i, 'force_des_world': None,
            'attitude_des_euler': None, 'q_hat_world': None, 'dq_hat_world': None})
            for i in drones]

    def lockstep(self, run: simulator.SimRun) -> tuple:
        """:func:`lockstep_messages` of ``run`` (draws the step's noise)."""
        meas = simulator.measure(self._cfg, run)
        k = run.k
        sec, nanosec = divmod(k * self._cfg.dt_ns, 1_000_000_000)
        p = meas.payload
        state = self._state(sec, nanosec, k, p.pos_world.tolist(),
                            p.quat_world_payload.tolist(), p.vel_world.tolist(),
                            p.acc_world.tolist(), p.omega_body.tolist(),
                            p.domega_body.tolist())
        rel = meas.relative
        rels = [pack(sec, nanosec, k, pos, acc) for pack, pos, acc in zip(
            self._rel, rel.pos_rel_world.tolist(), rel.acc_rel_world.tolist())]
        imus = [pack(sec, nanosec, quat, omega) for pack, quat, omega in zip(
            self._imu, meas.drones.quat_world_drone.tolist(), meas.drones.omega_body.tolist())]
        return self._clock(sec, nanosec), state, rels, imus

    def truth(self, run: simulator.SimRun) -> list:
        """:func:`truth_messages` of ``run``."""
        k, st = run.k, run.state
        sec, nanosec = divmod(k * self._cfg.dt_ns, 1_000_000_000)
        kin = simulator.truth(self._cfg, run)
        out = [self._odom[0](sec, nanosec, st.pos_world.tolist(),
                             so3.rot_to_quat(st.R_world_payload).tolist(),
                             (st.R_world_payload.T @ st.vel_world).tolist(),
                             st.omega_payload.tolist())]
        rot, vel = st.R_world_drone, kin.vel_world
        for i, pos, omega in zip(range(N_DRONES), kin.pos_world.tolist(),
                                 st.omega_drone.tolist()):
            out.append(self._odom[i + 1](sec, nanosec, pos, so3.rot_to_quat(rot[i]).tolist(),
                                         (rot[i].T @ vel[i]).tolist(), omega))
        if run.applied is None or k == 0:
            return out + [None] * N_DRONES
        sec, nanosec = divmod((k - 1) * self._cfg.dt_ns, 1_000_000_000)
        return out + [pack(sec, nanosec, k - 1, thrust, torque) for pack, thrust, torque in zip(
            self._applied, run.applied.thrust.tolist(), run.applied.torque_body.tolist())]


# A command in the layout the agents send (frame id drone_<i>/base_link_frd): its numbers
# in one struct call (wire.Codec.unpacker: sec, nanosec, step, drone_index, thrust, torque,
# ...); any other layout goes through wire.Codec.decode.
_UNPACK_COMMAND = {i: wire.DRONE_COMMAND.unpacker({'frame_id': frames.drone_frame(i)})
                   for i in range(1, N_DRONES + 1)}


def decode_command(data: bytes, index: int) -> tuple:
    """A DroneCommand received on drone ``index``'s topic -> ``(ns, thrust [N], torque_body
    (3,) [N m])``. Raises WireError or BadMessage (non-finite values, another drone's)."""
    unpack = _UNPACK_COMMAND.get(index)
    r = None if unpack is None else unpack(data)
    if r is None:
        msg = wire.DRONE_COMMAND.decode(data)
        ns, drone, thrust, torque = (wire.stamp_ns(msg), msg['drone_index'], msg['thrust'],
                                     msg['torque_body'])
    else:
        ns, drone, thrust, torque = r[0] * 1_000_000_000 + r[1], r[3], r[4], r[5:8]
    if drone != index:
        raise cv.BadMessage(f'drone_index {drone} on {topics.drone_cmd(index)}')
    return ns, cv.finite_float(thrust, 'thrust'), cv.finite_array(torque, 'torque_body')


class SceneMessages:
    """/tf and the ground-truth part of /viz/scene at the scene steps (payload_common.scene):
    ``(tf, markers)`` CDR bytes, or None between scene steps. Holds the payload trail."""

    def __init__(self, flat: dict, cfg: simulator.SimConfig) -> None:
        self.cfg = scene.SceneConfig.from_params(flat)
        self._trail = scene.Trail(self.cfg, cfg.dt_ns)
        self._sim_cfg = cfg

    def __call__(self, run: simulator.SimRun):
        if not self.cfg.is_scene_step(run.k):
            return None
        st, t_ns = run.state, run.t_ns(self._sim_cfg)
        quat = so3.rot_to_quat(st.R_world_payload)
        drone_pos = simulator.truth(self._sim_cfg, run).pos_world
        drone_quat = [so3.rot_to_quat(r) for r in st.R_world_drone]
        tfs = scene.truth_transforms(st.pos_world, quat, drone_pos, drone_quat)
        markers = scene.actual_markers(self.cfg, st.pos_world, quat, drone_pos, drone_quat,
                                       self._trail.add(run.k, st.pos_world))
        return (scene_cdr.encode_tf_message(tfs, t_ns),
                scene_cdr.encode_marker_array(markers, t_ns))
