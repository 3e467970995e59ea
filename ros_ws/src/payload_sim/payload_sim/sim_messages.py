"""The simulator's outputs of one step as CDR bytes (pure: payload_common.wire, no ROS).

:func:`lockstep_messages` are the lockstep inputs (clock, payload state, relative
measurements, IMUs), :func:`truth_messages` the ground truth (odometries), and
:func:`decode_command` checks a received command; topics and frames are those of
``payload_sim.sim_node``. Twist convention of the odometries (REP-105): linear
and angular velocity in the child frame.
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


def decode_command(data: bytes, index: int) -> tuple:
    """A DroneCommand received on drone ``index``'s topic -> ``(ns, thrust [N], torque_body
    (3,) [N m])``. Raises WireError or BadMessage (non-finite values, another drone's)."""
    msg = wire.DRONE_COMMAND.decode(data)
    if msg['drone_index'] != index:
        raise cv.BadMessage(f'drone_index {msg["drone_index"]} on {topics.drone_cmd(index)}')
    return (wire.stamp_ns(msg), cv.finite_float(msg['thrust'], 'thrust'),
            cv.finite_array(msg['torque_body'], 'torque_body'))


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
