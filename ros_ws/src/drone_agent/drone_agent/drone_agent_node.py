"""ROS wrapper of one drone agent (``drone_agent.agent_runner``); no maths here.

Start one per drone, in its namespace, with its index::

    drone_agent_node --ros-args -r __ns:=/drone_3 -p drone_index:=3 \\
        --params-file payload_transport.yaml -p use_sim_time:=true

Topics, types and QoS from the registry (payload_common.topics). Subscribes (onboard
information only): relative_measurement (own relative position and acceleration), imu (own
attitude and body rates) - the onboard links, RELIABLE - and radio (what the payload
transmits and the own link set-point, from the controller; real time: BEST_EFFORT,
KEEP_LAST 1, deadline radio.deadline_s with missed deadlines counted). Publishes: cmd
(thrust [N], torque [N m], body FRD), ~/rejected, ~/timing, /graph/ready (once, when its
own endpoints are matched: the simulator's start gate). Parameters: drone_index (1..4) and
the ``agent`` role of payload_common.params.

Triggers (drone_agent.agent_runner): lockstep, once relative, imu and radio stamped k are
there (a repeat re-publishes the cached command: the simulator's re-request); real time,
each onboard sample, with the newest radio sample by its age (drone_agent.radio_fallback).
Each input is decoded and checked when it arrives (drone_agent.agent_endpoint: bytes in,
the command's bytes out; in lockstep with the compiled law its fast path); a bad one is
rejected and never stored. Messages travel as serialized CDR (raw subscriptions,
payload_common.wire) for speed.
"""
import time

from drone_agent.agent_endpoint import AgentEndpoint, Rejected
from drone_agent import agent_runner
from drone_agent import config as agent_config
from drone_agent import radio_fallback
from payload_common import lockstep
from payload_common import topics
from payload_common.ros.node_runtime import RejectCounter, run
from payload_common.ros.timing import TimingPublisher
from payload_common.ros.ros_params import declare_for_role, declare_int
from payload_common.ros.topics import publisher, ReadyAnnouncer, subscription
from payload_common.timing import TimingStats
from rclpy.node import Node

COUNTERS = ('radio_lost', 'deadline_missed') + tuple(
    f'fallback_{c}' for c in radio_fallback.CASES)
ONBOARD = {'relative': topics.RELATIVE_MEASUREMENT, 'imu': topics.IMU}


class DroneAgentNode(Node):
    """One drone's onboard agent (see module doc)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('drone_agent', **kwargs)
        self._index = declare_int(self, 'drone_index', 1, 1, topics.N_DRONES,
                                  'index of this drone (joint rho_i of Assumption-1)',
                                  read_only=True)
        flat = declare_for_role(self, 'agent')
        cfg, dt = agent_config.build(flat, self._index)
        timing = flat['timing']
        self._endpoint = AgentEndpoint(agent_runner.AgentRunner(
            cfg, dt, radio_fallback.build(flat), timing), self._index,
            lockstep.dt_ns_from_rate(flat['rate_hz']))
        self._stats = TimingStats(inputs=('radio',), counters=COUNTERS)
        self._stamp_ns = 0

        def own(name):
            return topics.drone_topic(self._index, name)
        self._pub_cmd = publisher(self, own(topics.DRONE_CMD), relative=True, timing=timing)
        self._reject = RejectCounter(self)
        self._timing = TimingPublisher(self, self._stats, timing, lambda: self._stamp_ns)
        for slot, name in ONBOARD.items():
            subscription(self, own(name), lambda d, s=slot: self._on(s, d),
                         relative=True, raw=True, timing=timing)
        deadline = flat['radio.deadline_s'] if timing == agent_runner.REALTIME else None
        subscription(self, own(topics.RADIO), lambda d: self._on('radio', d), relative=True,
                     raw=True,
                     timing=timing, deadline_s=deadline,
                     on_deadline=self._on_deadline if deadline else None)
        self._ready = ReadyAnnouncer(self, topics.agent(self._index))  # start gate

    def _on_deadline(self, info) -> None:
        self._stats.count('deadline_missed', info.total_count_change)

    def _on(self, slot: str, data: bytes) -> None:
        t0 = time.perf_counter()
        lost = self._endpoint.runner.radio_lost
        try:
            cmd, computed = self._endpoint.on_message(slot, data)
        except Rejected as exc:
            self._reject(slot, str(exc))
            return
        if cmd is not None:
            self._pub_cmd.publish(cmd)
        if slot == 'radio':
            self._stats.count('radio_lost', self._endpoint.runner.radio_lost - lost)
        if computed is None:
            return
        self._stats.count(f'fallback_{computed.case}')
        self._stamp_ns = computed.stamp_ns
        if computed.outputs is not None:
            self._stats.latency(time.perf_counter() - t0)
            self._stats.age('radio', computed.age_s)

    def close(self) -> None:
        self._timing.close()


def main(args=None) -> None:
    raise SystemExit(run(DroneAgentNode, 'drone_agent', args))
