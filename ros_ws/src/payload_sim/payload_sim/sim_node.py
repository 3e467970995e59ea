"""ROS wrapper of the simulator's server (``payload_sim.lockstep_server``; real time:
``payload_sim.realtime`` ticked on the wall clock by ``payload_sim.realtime_loop``, docs/
realtime.md): converts, calls (``sim_messages`` encodes). A failed run ends with /sim/status
``finished=true``, its reason, exit code 1. Start gate: ``ros.topics.StartGate``. Topics,
QoS: the registry (``payload_common.topics``); /clock and (real time) /sim/command_status
every sim.clock_period_steps steps; /tf, /viz/scene every viz.period_steps; ~/timing."""
import time

from payload_common import conversions as cv
from payload_common import params
from payload_common import topics
from payload_common import wire
from payload_common.ros import conversions as rcv
from payload_common.ros.node_runtime import RejectCounter, run
from payload_common.ros.ros_params import declare_for_role, declare_int
from payload_common.ros.timing import TimingPublisher
from payload_common.ros.topics import publisher, raw_publisher, StartGate, subscription
from payload_sim import lockstep_server as ls
from payload_sim import realtime_loop as rtl
from payload_sim import simulator
from payload_sim.sim_messages import decode_command, SceneMessages, StepMessages
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import String

DRONES = range(1, topics.N_DRONES + 1)


class PayloadSimNode(Node):
    """The simulator node (see module doc)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('payload_sim', **kwargs)
        self._flat = declare_for_role(self, 'sim')
        self._extra = declare_int(self, 'sim.wait_extra_subscribers', 0, 0, 100,
                                  'observers (recorders) to wait for on every published topic')
        self._observers = declare_int(self, 'sim.wait_observers', 0, 0, 100,
                                      'observers to hear from on /graph/ready (the harness)')
        self._cfg = simulator.build(self._flat)
        self._messages = StepMessages(self._cfg)   # the step's CDR (sim_messages)
        timing = self._flat['timing']   # the onboard links' QoS (topics.ONBOARD_REALTIME)
        self._clock_period = self._flat['sim.clock_period_steps']
        self.exit_code, self._step_msgs, self._truth_msgs = 0, None, None
        self._pub_clock = raw_publisher(self, topics.CLOCK)   # send(bytes): ros.topics
        self._pub_state = raw_publisher(self, topics.PAYLOAD_STATE, timing=timing)
        self._pub_rel = [raw_publisher(self, topics.relative_measurement(i), timing=timing)
                         for i in DRONES]
        self._pub_imu = [raw_publisher(self, topics.imu(i), timing=timing) for i in DRONES]
        self._pub_truth = ([raw_publisher(self, topics.PAYLOAD_ODOM)]   # truth_messages' order
                           + [raw_publisher(self, topics.drone_odom(i)) for i in DRONES]
                           + [raw_publisher(self, topics.drone_applied(i)) for i in DRONES])
        self._pub_status, self._pub_params, self._pub_tf = (publisher(self, name) for name in (
            topics.SIM_STATUS, topics.SIM_PARAMS, topics.TF_STATIC))
        self._scene = SceneMessages(self._flat, self._cfg)  # /tf, /viz/scene: module doc
        self._pub_viz = (publisher(self, topics.TF), publisher(self, topics.SCENE))
        self._reject = RejectCounter(self, lambda: rcv.ns_to_stamp(self._server.t_ns()))
        for i in DRONES:
            subscription(self, topics.drone_cmd(i), lambda m, i=i: self._on_cmd(i, m),
                         raw=True, timing=timing)
        self._gate = StartGate(self, self._extra, self._observers)
        self._server = rtl.server(self._cfg, self._flat)  # step 0: DDS matches meanwhile
        self.create_timer(0.05, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        stats = rtl.stats_for(timing)
        self._timing = TimingPublisher(self, stats, timing, self._server.t_ns)
        pub_cs = publisher(self, topics.COMMAND_STATUS)  # in the contract in both modes
        self._loop = rtl.RealtimeLoop(self._server, stats, self._do, lambda f: pub_cs.publish(
            rcv.command_status(f)), self.get_logger().warning, timing == 'realtime')

    def _on_timer(self) -> None:
        why = None if self._server.started else self._gate.why_closed()
        if why and self._gate.log.due():   # timing.LogThrottle, not rclpy's (ms per call)
            self.get_logger().info(f'start gate closed: {why}')
        self._do(self._server.on_tick(time.monotonic(), why is None))

    def _on_cmd(self, index: int, data: bytes) -> None:
        if self._server.finished is not None:
            return
        try:
            ns, thrust, torque = decode_command(data, index)
        except (wire.WireError, cv.BadMessage) as exc:
            self._reject(topics.drone_cmd(index), str(exc))
            return
        with self._loop.lock:  # real time: the tick thread integrates with the held commands
            self._do(self._server.on_command(index, ns, thrust, torque, time.monotonic()))

    def _do(self, actions: list) -> None:
        """Carry out the server's actions (lockstep_server module doc)."""
        for act in actions:
            kind = type(act)
            if kind is ls.Publish:
                self._step_msgs = self._messages.lockstep(self._server.run)
                self._truth_msgs = None  # encoded after the inputs are out (_send)
                self._send()
                for pub, data in zip(self._pub_viz, self._scene(self._server.run) or ()):
                    pub.publish(data)  # last: nothing waits for /tf, /viz/scene
            elif kind is ls.Resend:
                self._send()
            elif kind is ls.Start:
                self._start()
            else:
                self._status(act)

    def _start(self) -> None:
        self._pub_tf.publish(rcv.world_tf_static())
        self._pub_params.publish(String(data=params.params_file_text(self._flat)))
        self.get_logger().info(
            f'graph complete: flying {self._cfg.n_steps} steps of {self._cfg.dt * 1e3:g} ms')
        self._loop.start()  # real time: the tick thread

    def _send(self) -> None:
        """Lockstep inputs first (the critical path), then clock and ground truth."""
        clock, state, rels, imus = self._step_msgs
        for pub_r, r, pub_i, m in zip(self._pub_rel, rels, self._pub_imu, imus):
            pub_r(r)
            pub_i(m)
        self._pub_state(state)
        self._server.sent(time.monotonic())
        if (k := self._server.run.k) % self._clock_period == 0 or k >= self._cfg.n_steps:
            self._pub_clock(clock)
        if self._truth_msgs is None:
            self._truth_msgs = self._messages.truth(self._server.run)
        for pub, data in zip(self._pub_truth, self._truth_msgs):
            if data is not None:
                pub(data)

    def _status(self, act: ls.Status) -> None:
        finished = isinstance(act, ls.Finish)
        self._pub_status.publish(rcv.sim_status(act, finished, self._reject.count,
                                                self._server.t_ns()))
        if finished:
            self.exit_code = act.exit_code
            self._timing.publish()   # the run's final figures
            log = self.get_logger().error if act.exit_code else self.get_logger().info
            log(f'finished: {act.reason}')
        elif act.reason:
            self.get_logger().error(act.reason)

    def close(self) -> None:
        self._loop.close()
        self._timing.close()

    @property
    def done(self) -> bool:
        """A failed run ends 0.5 s after /sim/status said so (a successful one stays up)."""
        return bool(self.exit_code) and time.monotonic() - self._server.finished_at > 0.5


def main(args=None) -> None:
    raise SystemExit(run(PayloadSimNode, 'payload_sim', args))
