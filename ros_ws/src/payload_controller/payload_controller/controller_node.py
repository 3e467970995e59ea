"""ROS wrapper of the payload controller (``payload_control`` / ``baseline_control``); no maths.

Topics, types and QoS from the registry (payload_common.topics; RELIABLE, KEEP_LAST 1000):
Subscribes:
    /payload/state          payload_msgs/PayloadState   the payload's sensor module
Publishes:
    /drone_<i>/link_setpoint payload_msgs/LinkSetpoint  q_i^d, dq_i^d (world_ned), f_i^d [N]
    /payload/reference       geometry_msgs/PoseStamped  desired payload pose (world_ned)
    /viz/scene               visualization_msgs/MarkerArray, every viz.period_steps steps:
                             desired links and reference (payload_common.scene)
    ~/rejected               payload_msgs/RejectCount   count of rejected input messages
    /graph/ready             std_msgs/String            once, when its endpoints are matched
Parameters: the ``controller`` role of payload_common.params (payload mass and inertia,
joint offsets, link length, formation, reference, gains.<controller>.*).

Lockstep: one output set per input stamp; a repeat of the last input re-publishes the
cached outputs (the simulator's re-request after a lost message). Messages travel as
serialized CDR (raw subscription, payload_common.wire) for speed.
"""
from payload_common import conversions as cv
from payload_common import frames
from payload_common import lockstep
from payload_common.lockstep import dt_ns_from_rate
from payload_common import reference
from payload_common import scene
from payload_common import scene_cdr
from payload_common import so3
from payload_common import topics
from payload_common import wire
from payload_common.ros.node_runtime import RejectCounter, run
from payload_common.ros.ros_params import declare_for_role
from payload_common.ros.topics import publisher, ReadyAnnouncer, subscription
from payload_controller import config as ctrl_config
from payload_controller import payload_control as core
from rclpy.node import Node


class PayloadControllerNode(Node):
    """Payload controller (see module doc)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('payload_controller', **kwargs)
        flat = declare_for_role(self, 'controller')
        self._cfg, self._dt = ctrl_config.build(flat)
        self._law = ctrl_config.law(self._cfg)   # paper / tracking, or the baseline
        self._state = self._law.initial_state(self._cfg)
        self._sync = lockstep.StepCollector(('payload',))
        self._last = None
        self._pubs = [publisher(self, topics.link_setpoint(i))
                      for i in range(1, topics.N_DRONES + 1)]
        self._pub_ref = publisher(self, topics.REFERENCE)
        self._scene = scene.SceneConfig.from_params(flat)
        self._window = scene.ReferenceWindow(
            lambda t: reference.sample(self._cfg.reference, t).pos_world,
            dt_ns_from_rate(flat['rate_hz']), self._scene)
        self._pub_scene = publisher(self, topics.SCENE)
        self._reject = RejectCounter(self)
        subscription(self, topics.PAYLOAD_STATE, self._on_state, raw=True)
        self._ready = ReadyAnnouncer(self, topics.CONTROLLER)  # the simulator's start gate

    def _on_state(self, data: bytes) -> None:
        try:
            msg = wire.PAYLOAD_STATE.decode(data)
        except wire.WireError as exc:
            self._reject(topics.PAYLOAD_STATE, str(exc))
            return
        ns = wire.stamp_ns(msg)
        status, inputs = self._sync.add('payload', ns, msg)
        if status == lockstep.DUPLICATE and self._last is not None:
            self._publish(*self._last)
        if inputs is None:
            return
        try:
            meas = to_measurement(msg)
            self._state, out = self._law.step(self._cfg, self._state, meas,
                                              cv.ns_to_seconds(ns), self._dt)
        except ValueError as exc:
            self._reject(topics.PAYLOAD_STATE, str(exc))
            return
        stamp = {'sec': msg['sec'], 'nanosec': msg['nanosec'], 'frame_id': frames.WORLD_NED}
        setpoints = [wire.LINK_SETPOINT.encode({
            **stamp, 'step': msg['step'], 'drone_index': i, 'q_des_world': link.q_des_world,
            'dq_des_world': link.dq_des_world, 'force_des': link.force_des})
            for i, link in enumerate(out.links, start=1)]
        ref = wire.POSE_STAMPED.encode({
            **stamp, 'position': out.ref.pos_world,
            'orientation': so3.rot_to_quat(so3.euler_zyx_to_rot(out.ref.euler_des))})
        self._last = (setpoints, ref)
        self._publish(setpoints, ref)
        if self._scene.is_scene_step(msg['step']):   # after the lockstep outputs
            self._pub_scene.publish(self._desired_scene(msg['step'], ns, meas, out))

    def _desired_scene(self, k: int, ns: int, meas, out) -> bytes:
        markers = scene.desired_markers(
            self._scene, meas.pos_world, meas.quat_world_payload,
            [link.q_des_world for link in out.links], out.ref.pos_world, self._window(k))
        return scene_cdr.encode_marker_array(markers, ns)

    def _publish(self, setpoints, ref) -> None:
        for pub, sp in zip(self._pubs, setpoints):
            pub.publish(sp)
        self._pub_ref.publish(ref)


def to_measurement(msg: dict) -> core.PayloadMeasurement:
    """Decoded PayloadState -> the core's input (raises BadMessage on bad fields)."""
    fa = cv.finite_array
    return core.PayloadMeasurement(
        pos_world=fa(msg['position'], 'payload position'),
        vel_world=fa(msg['velocity_world'], 'payload velocity'),
        quat_world_payload=fa(msg['orientation'], 'payload orientation', True),
        omega_body=fa(msg['angular_velocity_body'], 'payload angular velocity'))


def main(args=None) -> None:
    raise SystemExit(run(PayloadControllerNode, 'payload_controller', args))
