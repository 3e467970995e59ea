"""ROS wrapper of the simulator (``payload_sim.simulator``); owns sim time. No maths here.

Lockstep: the node publishes the measurements of step k (stamped t_k = k dt, /clock first),
then waits until the four ``DroneCommand`` of step k have arrived, integrates to k+1 and
publishes again. So a run is deterministic whatever the load, and as fast as the graph
allows. A command that does not arrive within ``sim.command_timeout_s`` (wall time) is
reported (log, /sim/status with the missing drones, ``command_timeouts`` counter) and
re-requested by re-publishing step k's messages; it is never replaced. After
``sim.max_timeouts`` consecutive timeouts the simulator gives up: /sim/status
``finished=true`` with the reason, and the node exits with code 1.

Start-up: stepping begins when every lockstep topic has its publishers and subscribers
and ``sim.wait_extra_subscribers`` recorders have said on ``/recorder/ready`` that all their
topics are matched (so the bag misses no step).

Publishes (node_runtime.LOCKSTEP_QOS: RELIABLE, KEEP_LAST 1000, unless stated):
    /clock                         rosgraph_msgs/Clock, every sim.clock_period_steps steps
                                   (default 10) and at the last step
    /payload/state                 payload_msgs/PayloadState (the payload's sensor module)
    /drone_<i>/relative_measurement payload_msgs/RelativeMeasurement (noisy, world_ned)
    /drone_<i>/imu                 sensor_msgs/Imu (drone attitude, body rates; FRD)
    /sim/payload/odom              nav_msgs/Odometry, ground truth (world_ned -> payload_frd)
    /sim/drone_<i>/odom            nav_msgs/Odometry, ground truth (-> drone_<i>/base_link_frd)
    /sim/status                    payload_msgs/SimStatus (every status_every steps, events)
    /sim/params                    std_msgs/String, TRANSIENT_LOCAL: the resolved parameters
    /tf_static                     tf2_msgs/TFMessage, TRANSIENT_LOCAL: world (ENU) -> world_ned
    ~/rejected                     payload_msgs/RejectCount
Subscribes: /drone_<i>/cmd payload_msgs/DroneCommand.
Twist convention of the odometries (REP-105): linear and angular velocity in the child frame.
"""
import time

from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from payload_common import conversions as cv
from payload_common import frames
from payload_common import lockstep
from payload_common import params
from payload_common import so3
from payload_common import wire
from payload_common.ros_params import declare_for_role, ParameterError
from payload_common.node_runtime import LOCKSTEP_QOS, RejectCounter, run
from payload_msgs.msg import DroneCommand, PayloadState, RelativeMeasurement
from payload_msgs.msg import SimStatus
from payload_sim import simulator
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
N_DRONES = 4
# sensor_msgs/Imu: linear acceleration not provided (covariance[0] = -1, REP-145).
NO_LINEAR_ACCELERATION = (-1.0,) + (0.0,) * 8
SETTLE_S = 1.0          # [s] wall time between "graph complete" and step 0
STATUS_EVERY = 20       # [steps] /sim/status period while flying


class PayloadSimNode(Node):
    """The simulator node (see module doc)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('payload_sim', **kwargs)
        flat = declare_for_role(self, 'sim')
        extra_desc = ParameterDescriptor(
            description='observers (recorders) to wait for on every published topic',
            integer_range=[IntegerRange(from_value=0, to_value=100, step=1)])
        try:
            self._extra = self.declare_parameter('sim.wait_extra_subscribers', 0,
                                                 extra_desc).value
        except Exception as exc:  # rclpy raises several types for a bad override
            raise ParameterError(f'parameter sim.wait_extra_subscribers: {exc} '
                                 '(allowed range [0, 100])') from None
        self._flat = flat
        self._cfg = simulator.build(flat)
        self._run = simulator.start(self._cfg)
        self._timeout_s = flat['sim.command_timeout_s']
        self._clock_period = flat['sim.clock_period_steps']
        self._max_timeouts = flat['sim.max_timeouts']
        self._sync = lockstep.StepCollector(range(1, N_DRONES + 1))
        self._started = False
        self._ready_since = None
        self._finished = False
        self._finished_at = 0.0
        self._exit_code = 0
        self._step_msgs = []
        self._truth_msgs = None
        self._published_at = 0.0
        self._timeouts = 0
        self._consecutive = 0
        self._latency_s = []  # per step: publish of the inputs -> all four commands [s]

        pub = self.create_publisher
        self._pub_clock = pub(ClockMsg, '/clock', LOCKSTEP_QOS)
        self._pub_state = pub(PayloadState, '/payload/state', LOCKSTEP_QOS)
        self._pub_rel = [pub(RelativeMeasurement, f'/drone_{i}/relative_measurement',
                             LOCKSTEP_QOS) for i in range(1, N_DRONES + 1)]
        self._pub_imu = [pub(Imu, f'/drone_{i}/imu', LOCKSTEP_QOS)
                         for i in range(1, N_DRONES + 1)]
        self._pub_odom = pub(Odometry, '/sim/payload/odom', LOCKSTEP_QOS)
        self._pub_drone_odom = [pub(Odometry, f'/sim/drone_{i}/odom', LOCKSTEP_QOS)
                                for i in range(1, N_DRONES + 1)]
        self._pub_status = pub(SimStatus, '/sim/status', LOCKSTEP_QOS)
        self._pub_params = pub(String, '/sim/params', LATCHED_QOS)
        self._pub_tf = pub(TFMessage, '/tf_static', LATCHED_QOS)
        self._reject = RejectCounter(self, lambda: cv.ns_to_stamp(self._run.t_ns(self._cfg)))
        self._recorders_ready = set()
        self.create_subscription(String, '/recorder/ready',
                                 lambda m: self._recorders_ready.add(m.data), LATCHED_QOS)
        for i in range(1, N_DRONES + 1):
            self.create_subscription(DroneCommand, f'/drone_{i}/cmd',
                                     lambda m, i=i: self._on_cmd(i, m), LOCKSTEP_QOS,
                                     raw=True)
        self.create_timer(0.05, self._on_watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- start-up -------------------------------------------------------------------------
    def _graph_ready(self) -> bool:
        """Every lockstep topic has its publisher and subscribers, and every topic the
        graph publishes has ``wait_extra_subscribers`` more (the recorders)."""
        e = self._extra
        need = [('/payload/state', 'sub', 1 + N_DRONES + e), ('/sim/payload/odom', 'sub', e),
                ('/payload/reference', 'pub', 1), ('/payload/reference', 'sub', e),
                ('/clock', 'sub', e)]
        for i in range(1, N_DRONES + 1):
            need += [(f'/drone_{i}/relative_measurement', 'sub', 1 + e),
                     (f'/drone_{i}/imu', 'sub', 1 + e),
                     (f'/drone_{i}/link_setpoint', 'pub', 1),
                     (f'/drone_{i}/link_setpoint', 'sub', 1 + e),
                     (f'/drone_{i}/cmd', 'pub', 1), (f'/drone_{i}/cmd', 'sub', 1 + e),
                     (f'/sim/drone_{i}/odom', 'sub', e)]
        for topic, kind, n in need:
            count = self.count_publishers(topic) if kind == 'pub' else \
                self.count_subscribers(topic)
            if count < n:
                return False
        return len(self._recorders_ready) >= e

    def _start(self) -> None:
        self._started = True
        tf = TransformStamped()
        tf.header.stamp = cv.ns_to_stamp(0)
        tf.header.frame_id = frames.WORLD_ENU
        tf.child_frame_id = frames.WORLD_NED
        tf.transform.rotation = cv.array_to_quaternion(frames.quat_enu_ned())
        self._pub_tf.publish(TFMessage(transforms=[tf]))
        self._pub_params.publish(String(data=params.params_file_text(self._flat)))
        self.get_logger().info(
            f'graph complete: flying {self._cfg.n_steps} steps of {self._cfg.dt * 1e3:g} ms')
        self._publish_step()

    # -- lockstep ---------------------------------------------------------------------------
    def _publish_step(self) -> None:
        """Measure step k (draws its noise once) and publish; cache for re-requests."""
        self._step_msgs = lockstep_messages(self._cfg, self._run)
        self._truth_msgs = None
        self._send_step()
        if self._run.k % STATUS_EVERY == 0:
            self._publish_status('')
        if self._run.k >= self._cfg.n_steps:
            self._finish('duration reached', 0)

    def _send_step(self) -> None:
        """Lockstep inputs first (the critical path), then clock and ground truth: the
        odometries are computed and encoded only after the inputs are out, while the
        controller and the agents work."""
        clock, state, rels, imus = self._step_msgs
        for pub_r, r, pub_i, m in zip(self._pub_rel, rels, self._pub_imu, imus):
            pub_r.publish(r)
            pub_i.publish(m)
        self._pub_state.publish(state)
        self._published_at = time.monotonic()
        k = self._run.k
        if k % self._clock_period == 0 or k >= self._cfg.n_steps:
            self._pub_clock.publish(clock)
        if self._truth_msgs is None:
            self._truth_msgs = truth_messages(self._cfg, self._run)
        odom, drone_odoms = self._truth_msgs
        self._pub_odom.publish(odom)
        for pub_o, o in zip(self._pub_drone_odom, drone_odoms):
            pub_o.publish(o)

    def _on_cmd(self, index: int, data: bytes) -> None:
        if self._finished:
            return
        try:
            msg = wire.DRONE_COMMAND.decode(data)
            if msg['drone_index'] != index:
                raise cv.BadMessage(f'drone_index {msg["drone_index"]} on /drone_{index}/cmd')
            thrust = cv.finite_float(msg['thrust'], 'thrust')
            torque = cv.finite_array(msg['torque_body'], 'torque_body')
        except (wire.WireError, cv.BadMessage) as exc:
            self._reject(f'/drone_{index}/cmd', str(exc))
            return
        ns = wire.stamp_ns(msg)
        status, cmds = self._sync.add(index, ns, (thrust, torque))
        if cmds is None:
            return
        if ns != self._run.t_ns(self._cfg):
            return  # commands for a step we are not at (cannot happen in lockstep)
        self._consecutive = 0
        self._latency_s.append(time.monotonic() - self._published_at)
        thrusts = [cmds[i][0] for i in range(1, N_DRONES + 1)]
        torques = [cmds[i][1] for i in range(1, N_DRONES + 1)]
        try:
            self._run = simulator.advance(self._cfg, self._run, thrusts, torques)
        except ValueError as exc:
            self._finish(f'simulation failed at step {self._run.k}: {exc}', 1)
            return
        self._publish_step()

    def _on_watchdog(self) -> None:
        if self._finished:
            return
        if not self._started:
            if not self._graph_ready():
                self._ready_since = None
                self.get_logger().info('waiting for the graph (controller, four agents, '
                                       'recorder)', throttle_duration_sec=5.0)
            elif self._ready_since is None:
                self._ready_since = time.monotonic()
            elif time.monotonic() - self._ready_since >= SETTLE_S:
                self._start()
            return
        if time.monotonic() - self._published_at < self._timeout_s:
            return
        missing = self._missing()
        self._timeouts += 1
        self._consecutive += 1
        reason = (f'no command from drone(s) {missing} for step {self._run.k} within '
                  f'{self._timeout_s:g} s (timeout {self._consecutive}/{self._max_timeouts})')
        self.get_logger().error(reason)
        self._publish_status(reason, missing)
        if self._consecutive >= self._max_timeouts:
            self._finish(f'gave up: {reason}', 1, missing)
            return
        self._send_step()  # re-request: the nodes answer a repeated step from their cache

    def _missing(self) -> list:
        pending = self._sync.missing().get(self._run.t_ns(self._cfg))
        return list(pending) if pending is not None else list(range(1, N_DRONES + 1))

    # -- status -----------------------------------------------------------------------------
    def _publish_status(self, reason: str, missing=(), finished: bool = False) -> None:
        msg = SimStatus(step=self._run.k, command_timeouts=self._timeouts,
                        missing_drones=[int(i) for i in missing],
                        rejected_messages=self._reject.count, finished=finished,
                        reason=reason)
        if self._latency_s and (finished or self._run.k % (10 * STATUS_EVERY) == 0):
            lat = sorted(self._latency_s)
            msg.step_latency_median_ms = 1e3 * lat[len(lat) // 2]
            msg.step_latency_p99_ms = 1e3 * lat[min(len(lat) - 1, int(0.99 * len(lat)))]
        msg.header.stamp = cv.ns_to_stamp(self._run.t_ns(self._cfg))
        msg.header.frame_id = 'world_ned'
        self._pub_status.publish(msg)

    def _finish(self, reason: str, code: int, missing=()) -> None:
        self._finished = True
        self._finished_at = time.monotonic()
        self._exit_code = code
        self._publish_status(reason, missing, finished=True)
        log = self.get_logger().info if code == 0 else self.get_logger().error
        log(f'finished: {reason}')

    @property
    def exit_code(self) -> int:
        return self._exit_code

    @property
    def done(self) -> bool:
        """True once the run failed and /sim/status had time to reach its subscribers
        (node_runtime.run then exits with :attr:`exit_code`); a successful run stays up."""
        return bool(self._exit_code) and time.monotonic() - self._finished_at > 0.5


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


def truth_messages(cfg: simulator.SimConfig, run: simulator.SimRun) -> tuple:
    """The ground truth of step ``run.k`` as CDR bytes: payload and drone odometries (no
    noise drawn: the order relative to :func:`lockstep_messages` does not matter)."""
    kin = simulator.truth(cfg, run)
    stamp = wire.stamp_fields(run.t_ns(cfg))
    st = run.state
    drone_odoms = [_odom(stamp, frames.drone_frame(i + 1), kin.pos_world[i],
                         so3.rot_to_quat(st.R_world_drone[i]), kin.vel_world[i],
                         st.omega_drone[i], st.R_world_drone[i]) for i in range(N_DRONES)]
    odom = _odom(stamp, frames.PAYLOAD_FRD, st.pos_world, so3.rot_to_quat(st.R_world_payload),
                 st.vel_world, st.omega_payload, st.R_world_payload)
    return odom, drone_odoms


def main(args=None) -> None:
    raise SystemExit(run(PayloadSimNode, 'payload_sim', args))


if __name__ == '__main__':
    main()
