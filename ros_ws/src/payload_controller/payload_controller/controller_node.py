"""ROS wrapper of the payload controller (``payload_control`` / ``baseline_control``); no maths.

Topics, types and QoS from the registry (payload_common.topics):
Subscribes:
    /payload/state     payload_msgs/PayloadState  the payload's own sensors (onboard link)
Publishes:
    /drone_<i>/radio   payload_msgs/PayloadRadio  the radio to drone i: what the payload
                       transmits and link i's set-point q_i^d, dq_i^d (world_ned), f_i^d [N],
                       with a sequence number (lockstep: RELIABLE; real time: BEST_EFFORT,
                       KEEP_LAST 1, deadline radio.deadline_s, missed deadlines counted)
    /payload/reference geometry_msgs/PoseStamped  desired payload pose (world_ned)
    /viz/scene         visualization_msgs/MarkerArray, every viz.period_steps steps
    ~/rejected, ~/timing, /graph/ready (once, when its endpoints are matched)
Parameters: the ``controller`` role of payload_common.params.

Trigger: each payload sample, in both timing modes. Lockstep: a repeat of the last input
re-publishes the cached outputs (the simulator's re-request). Messages travel as
serialized CDR (raw subscription, payload_common.wire) for speed.
"""
import time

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
from payload_common.ros.timing import TimingPublisher
from payload_common.ros.topics import publisher, raw_publisher, ReadyAnnouncer, subscription
from payload_common.timing import catch_up, lost_from_sequence, periods_since, TimingStats
from payload_controller import config as ctrl_config
from payload_controller import payload_control as core
from payload_controller.radio import floats, RadioPackers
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
        self._seq, self._step = 0, None
        self._stamp_ns = 0
        timing = flat['timing']
        # samples_skipped: payload samples never computed (real time, behind: newest first)
        self._stats = TimingStats(counters=('deadline_missed', 'samples_skipped'))
        deadline = flat['radio.deadline_s'] if timing == 'realtime' else None
        self._pubs = [raw_publisher(self, topics.radio(i), timing=timing, deadline_s=deadline,
                                    on_deadline=self._on_deadline if deadline else None)
                      for i in range(1, topics.N_DRONES + 1)]   # send(bytes): ros.topics
        self._pub_ref = raw_publisher(self, topics.REFERENCE)
        self._radios = RadioPackers()   # the outputs' CDR: packers built once (wire)
        self._pack_ref = wire.POSE_STAMPED.packer({'frame_id': frames.WORLD_NED})
        self._scene = scene.SceneConfig.from_params(flat)
        self._window = scene.ReferenceWindow(
            lambda t: reference.sample(self._cfg.reference, t).pos_world,
            dt_ns_from_rate(flat['rate_hz']), self._scene)
        self._pub_scene = publisher(self, topics.SCENE)
        self._reject = RejectCounter(self)
        self._timing = TimingPublisher(self, self._stats, timing, lambda: self._stamp_ns)
        subscription(self, topics.PAYLOAD_STATE, self._on_state, raw=True, timing=timing)
        self._ready = ReadyAnnouncer(self, topics.CONTROLLER)  # the simulator's start gate

    def _on_deadline(self, info) -> None:
        self._stats.count('deadline_missed', info.total_count_change)

    def _on_state(self, data: bytes) -> None:
        t0 = time.perf_counter()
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
            self._state, out = catch_up(   # samples skipped in real time: replayed
                lambda s, t, dt: self._law.step(self._cfg, s, meas, t, dt), self._state,
                cv.ns_to_seconds(ns), self._dt,
                periods_since(self._dt, self._stamp_ns if self._last else None, ns))
        except ValueError as exc:
            self._reject(topics.PAYLOAD_STATE, str(exc))
            return
        radios = self._radios.encode(msg, out.links, self._seq)
        self._seq += 1
        ref = self._pack_ref(msg['sec'], msg['nanosec'], floats(out.ref.pos_world), floats(
            so3.rot_to_quat(so3.euler_zyx_to_rot(out.ref.euler_des))))
        self._last = (radios, ref)
        self._publish(radios, ref)
        self._stamp_ns = ns
        self._stats.latency(time.perf_counter() - t0)
        self._stats.count('samples_skipped', lost_from_sequence(self._step, msg['step']))
        self._step = max(msg['step'], -1 if self._step is None else self._step)
        if self._scene.is_scene_step(msg['step']):   # after the lockstep outputs
            self._pub_scene.publish(self._desired_scene(msg['step'], ns, meas, out))

    def _desired_scene(self, k: int, ns: int, meas, out) -> bytes:
        markers = scene.desired_markers(
            self._scene, meas.pos_world, meas.quat_world_payload,
            [link.q_des_world for link in out.links], out.ref.pos_world, self._window(k))
        return scene_cdr.encode_marker_array(markers, ns)

    def _publish(self, radios, ref) -> None:
        for pub, r in zip(self._pubs, radios):
            pub(r)
        self._pub_ref(ref)

    def close(self) -> None:
        self._timing.close()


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
