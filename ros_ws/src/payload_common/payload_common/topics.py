"""The one registry of the graph's topics: name, type, QoS, codec, who publishes and who
subscribes (plain data, no ROS import).

Read by the nodes (through :mod:`payload_common.ros.topics`, which turns a :class:`QosSpec`
into an rclpy ``QoSProfile``), the graph launcher (the recorder's topic list, the
simulator's start gate), the recorder, the bag writer and the analysis. A topic name is
written here and nowhere else.

Per-drone topics live in the drone's namespace (:func:`drone_namespace`): the agent of
drone i is started in ``/drone_<i>`` and uses the relative name (:attr:`Topic.relative`),
everyone else the absolute one (:func:`drone_topic`).

Endpoints are named by node (fully qualified, without the leading slash):
``payload_sim``, ``payload_controller``, ``drone_<i>/drone_agent`` and ``recorder``.
"""
from __future__ import annotations

from dataclasses import dataclass

from payload_common import wire

N_DRONES = 4

SIM = 'payload_sim'
CONTROLLER = 'payload_controller'
RECORDER = 'recorder'


def drone_namespace(index: int) -> str:
    """Namespace of drone ``index`` (1..N_DRONES): ``/drone_<i>``."""
    if not 1 <= int(index) <= N_DRONES:
        raise ValueError(f'drone index must be 1..{N_DRONES}, got {index}')
    return f'/drone_{int(index)}'


def agent(index: int) -> str:
    """Node name of the agent of drone ``index`` (1..N_DRONES)."""
    return f'{drone_namespace(index)[1:]}/drone_agent'


AGENTS = tuple(agent(i) for i in range(1, N_DRONES + 1))
# The simulator's lockstep partners: each announces on /graph/ready (GRAPH_READY) when its
# own lockstep endpoints are matched (matches_needed); the simulator steps only then.
PARTNERS = (CONTROLLER, *AGENTS)


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile as plain data (``payload_common.ros.topics.qos_profile`` builds it).

    reliability: 'reliable' or 'best_effort'; durability: 'volatile' or 'transient_local';
    history KEEP_LAST with ``depth`` samples.
    """

    reliability: str
    durability: str
    depth: int

    def __post_init__(self) -> None:
        if self.reliability not in ('reliable', 'best_effort'):
            raise ValueError(f'reliability {self.reliability!r}')
        if self.durability not in ('volatile', 'transient_local'):
            raise ValueError(f'durability {self.durability!r}')
        if not int(self.depth) >= 1:
            raise ValueError(f'depth must be >= 1, got {self.depth}')


# Lockstep and recorded streams: RELIABLE (a step must not be lost), volatile, KEEP_LAST 1000.
# The depth is the slack of a slow reader: the lockstep partners are never more than one
# step behind, but the recorder may lag on a loaded machine, and a RELIABLE KEEP_LAST writer
# drops samples older than its depth for a reader that has not acknowledged them (5 s at
# 200 Hz).
LOCKSTEP = QosSpec('reliable', 'volatile', 1000)
# One-shot configuration (/tf_static, /sim/params, /recorder/ready): a late subscriber still
# gets it. Depth 10 leaves room for several publishers of an unkeyed topic (/tf_static).
LATCHED = QosSpec('reliable', 'transient_local', 10)
# Events of a node (its ~/rejected counter, its ~/timing), watched by tools.
EVENTS = QosSpec('reliable', 'volatile', 10)
# The radio in real time (docs/realtime.md): a late sample is worth less than none, so
# BEST_EFFORT, KEEP_LAST 1; its deadline is the parameter radio.deadline_s. In lockstep the
# radio is a lockstep topic like the others (LOCKSTEP).
RADIO_REALTIME = QosSpec('best_effort', 'volatile', 1)
# The onboard links in real time: RELIABLE (on a vehicle they are a wire) but a short queue,
# so a node that fell behind computes on the newest samples instead of working through
# seconds of stale ones (the recorder keeps its depth: recorder_qos). Depth 2 lets an
# agent pair the relative measurement and the IMU of one stamp when it is one sample behind.
ONBOARD_REALTIME = QosSpec('reliable', 'volatile', 2)
TIMINGS = ('lockstep', 'realtime')
# The start-up handshake (/graph/ready): latched, and deep enough to hold one message of
# every lockstep partner for a simulator that matches late.
READY = QosSpec('reliable', 'transient_local', 100)


@dataclass(frozen=True)
class Topic:
    """One topic of the graph.

    ``name`` is absolute; ``relative`` is the name its namespaced node uses (equal to
    ``name`` for topics outside a drone's namespace). ``codec`` is the
    :class:`payload_common.wire.Codec` of its fixed-layout messages (None: built as message
    objects). ``recorded``: part of the bag contract (the recorder subscribes at start and
    waits until each one has a publisher). ``lockstep``: the simulator starts only when this
    topic has all its publishers and subscribers. ``realtime_qos``: its QoS in
    ``timing: realtime`` when it differs from ``qos`` (:meth:`qos_for`).
    """

    name: str
    type: str
    qos: QosSpec
    publishers: tuple
    subscribers: tuple
    codec: wire.Codec | None = None
    recorded: bool = True
    lockstep: bool = False
    relative: str = ''
    realtime_qos: QosSpec | None = None

    def __post_init__(self) -> None:
        if not self.name.startswith('/'):
            raise ValueError(f'topic name must be absolute: {self.name!r}')
        if not self.relative:
            object.__setattr__(self, 'relative', self.name)
        if self.codec is not None and self.codec.type_name != self.type:
            raise ValueError(f'{self.name}: codec {self.codec.type_name} for type {self.type}')

    def qos_for(self, timing: str) -> QosSpec:
        """The QoS of this topic in ``timing`` ('lockstep' or 'realtime')."""
        if timing not in TIMINGS:
            raise ValueError(f'timing must be one of {TIMINGS}, got {timing!r}')
        return self.realtime_qos if timing == 'realtime' and self.realtime_qos else self.qos

    @property
    def entry(self) -> str:
        """``name:type`` (the recorder's ``topics`` parameter)."""
        return f'{self.name}:{self.type}'


def drone_topic(index: int, relative: str) -> str:
    """Absolute name of the per-drone topic ``relative`` of drone ``index``."""
    return f'{drone_namespace(index)}/{relative}'


def rejected(node: str) -> str:
    """The ``~/rejected`` counter topic of ``node`` (payload_common.ros.node_runtime)."""
    return f'/{node}/rejected'


def timing(node: str) -> str:
    """The ``~/timing`` statistics topic of ``node`` (payload_msgs/NodeTiming;
    payload_common.ros.timing)."""
    return f'/{node}/timing'


# Names outside the drones' namespaces.
CLOCK = '/clock'
TF_STATIC = '/tf_static'
TF = '/tf'
SCENE = '/viz/scene'
SIM_STATUS = '/sim/status'
SIM_PARAMS = '/sim/params'
PAYLOAD_ODOM = '/sim/payload/odom'
PAYLOAD_STATE = '/payload/state'
REFERENCE = '/payload/reference'
RECORDER_READY = '/recorder/ready'
GRAPH_READY = '/graph/ready'
COMMAND_STATUS = '/sim/command_status'
# Relative names inside each drone's namespace.
RELATIVE_MEASUREMENT = 'relative_measurement'
IMU = 'imu'
RADIO = 'radio'
LEGACY_LINK_SETPOINT = 'link_setpoint'
DRONE_CMD = 'cmd'


def drone_odom(index: int) -> str:
    """Ground-truth odometry of drone ``index`` (outside its namespace: the agent must not
    see it)."""
    return f'/sim{drone_namespace(index)}/odom'


def drone_applied(index: int) -> str:
    """What drone ``index``'s actuators delivered over a step (ground truth, beside its
    command ``/drone_<i>/cmd``; with ideal actuators the command itself)."""
    return f'/sim{drone_namespace(index)}/applied'


def relative_measurement(index: int) -> str:
    return drone_topic(index, RELATIVE_MEASUREMENT)


def imu(index: int) -> str:
    return drone_topic(index, IMU)


def radio(index: int) -> str:
    """The radio from the payload's computer (the controller node) to drone ``index``:
    what the payload transmits and the drone's link set-point (payload_msgs/PayloadRadio)."""
    return drone_topic(index, RADIO)


def link_setpoint(index: int) -> str:
    """The set-point topic of bags recorded before issue 10 (payload_msgs/LinkSetpoint;
    not a topic of the graph any more: :func:`radio` carries the set-point). Read only by
    the analysis and the replay of such bags."""
    return drone_topic(index, LEGACY_LINK_SETPOINT)


def drone_cmd(index: int) -> str:
    return drone_topic(index, DRONE_CMD)


def _registry() -> dict:
    ls, rec = LOCKSTEP, (RECORDER,)
    topics = [
        Topic(CLOCK, 'rosgraph_msgs/msg/Clock', ls, (SIM,), rec, wire.CLOCK, lockstep=True),
        Topic(TF_STATIC, 'tf2_msgs/msg/TFMessage', LATCHED, (SIM,), rec),
        # every viz.period_steps steps (payload_common.scene): the moving frames (ground
        # truth) and the scene, ground-truth part from the simulator, desired part from the
        # controller; in the start gate so that the recorder has them from step 0
        Topic(TF, 'tf2_msgs/msg/TFMessage', ls, (SIM,), rec, wire.tf_message(1 + N_DRONES),
              lockstep=True),
        Topic(SCENE, 'visualization_msgs/msg/MarkerArray', ls, (SIM, CONTROLLER), rec,
              lockstep=True),
        Topic(SIM_STATUS, 'payload_msgs/msg/SimStatus', ls, (SIM,), rec),
        Topic(SIM_PARAMS, 'std_msgs/msg/String', LATCHED, (SIM,), rec, recorded=False),
        Topic(PAYLOAD_ODOM, 'nav_msgs/msg/Odometry', ls, (SIM,), rec, wire.ODOMETRY,
              lockstep=True),
        # the payload's own sensors -> the payload's computer (onboard); the agents get
        # what the payload transmits over their radio topics only
        Topic(PAYLOAD_STATE, 'payload_msgs/msg/PayloadState', ls, (SIM,),
              (CONTROLLER, RECORDER), wire.PAYLOAD_STATE, lockstep=True,
              realtime_qos=ONBOARD_REALTIME),
        Topic(REFERENCE, 'geometry_msgs/msg/PoseStamped', ls, (CONTROLLER,), rec,
              wire.POSE_STAMPED, lockstep=True),
        Topic(rejected(CONTROLLER), 'payload_msgs/msg/RejectCount', EVENTS, (CONTROLLER,),
              rec),
        Topic(rejected(SIM), 'payload_msgs/msg/RejectCount', EVENTS, (SIM,), rec),
        # real time: the drones' own flight controllers (payload_sim.flight_controller)
        Topic(COMMAND_STATUS, 'payload_msgs/msg/CommandStatus', ls, (SIM,), rec),
        Topic(timing(SIM), 'payload_msgs/msg/NodeTiming', EVENTS, (SIM,), rec),
        Topic(timing(CONTROLLER), 'payload_msgs/msg/NodeTiming', EVENTS, (CONTROLLER,), rec),
        Topic(RECORDER_READY, 'std_msgs/msg/String', LATCHED, (RECORDER,), (SIM,),
              recorded=False),
        Topic(GRAPH_READY, 'std_msgs/msg/String', READY, PARTNERS, (SIM,), recorded=False),
    ]
    for i in range(1, N_DRONES + 1):
        me = agent(i)
        topics += [
            Topic(drone_odom(i), 'nav_msgs/msg/Odometry', ls, (SIM,), rec, wire.ODOMETRY,
                  lockstep=True),
            # the rotors' mean thrust and torque over step k (published with step k + 1's
            # ground truth, stamped t_k; the diagnostics fields of the type are zero)
            Topic(drone_applied(i), 'payload_msgs/msg/DroneCommand', ls, (SIM,), rec,
                  wire.DRONE_COMMAND, lockstep=True),
            Topic(relative_measurement(i), 'payload_msgs/msg/RelativeMeasurement', ls, (SIM,),
                  (me, RECORDER), wire.RELATIVE_MEASUREMENT, lockstep=True,
                  relative=RELATIVE_MEASUREMENT, realtime_qos=ONBOARD_REALTIME),
            Topic(imu(i), 'sensor_msgs/msg/Imu', ls, (SIM,), (me, RECORDER), wire.IMU,
                  lockstep=True, relative=IMU, realtime_qos=ONBOARD_REALTIME),
            Topic(radio(i), 'payload_msgs/msg/PayloadRadio', ls, (CONTROLLER,),
                  (me, RECORDER), wire.PAYLOAD_RADIO, lockstep=True, relative=RADIO,
                  realtime_qos=RADIO_REALTIME),
            Topic(drone_cmd(i), 'payload_msgs/msg/DroneCommand', ls, (me,), (SIM, RECORDER),
                  wire.DRONE_COMMAND, lockstep=True, relative=DRONE_CMD,
                  realtime_qos=ONBOARD_REALTIME),
            Topic(rejected(me), 'payload_msgs/msg/RejectCount', EVENTS, (me,), rec),
            Topic(timing(me), 'payload_msgs/msg/NodeTiming', EVENTS, (me,), rec),
        ]
    return {t.name: t for t in topics}


TOPICS = _registry()


def recorder_qos(name: str, timing: str) -> QosSpec:
    """The recorder's QoS for ``name`` in ``timing``: the registry's reliability (a RELIABLE
    reader never matches a BEST_EFFORT writer, so the real-time radio is recorded
    BEST_EFFORT) with at least the lockstep depth (it takes its queues every poll period)."""
    if timing not in TIMINGS:
        raise ValueError(f'timing must be one of {TIMINGS}, got {timing!r}')
    spec = TOPICS[name].qos_for(timing) if name in TOPICS else LOCKSTEP
    return QosSpec(spec.reliability, spec.durability, max(spec.depth, LOCKSTEP.depth))


def topic(name: str) -> Topic:
    """The registry entry of ``name`` (absolute); KeyError names the unknown topic."""
    try:
        return TOPICS[name]
    except KeyError:
        raise KeyError(f'{name!r} is not a topic of the graph (payload_common.topics)') \
            from None


def contract() -> list:
    """The recorded topics (the bag contract), in registry order."""
    return [t for t in TOPICS.values() if t.recorded]


def published_by(node: str) -> list:
    return [t for t in TOPICS.values() if node in t.publishers]


def subscribed_by(node: str) -> list:
    return [t for t in TOPICS.values() if node in t.subscribers]


def start_gate(extra_subscribers: int) -> list:
    """``[(name, 'pub' | 'sub', count)]`` the simulator waits for before step 0.

    Every lockstep topic needs its publishers other than the simulator and its subscribers
    other than the recorder; every recorded lockstep topic also needs ``extra_subscribers``
    more subscribers (the recorders).
    """
    need = []
    for t in TOPICS.values():
        if not t.lockstep:
            continue
        pubs = [n for n in t.publishers if n != SIM]
        subs = [n for n in t.subscribers if n != RECORDER]
        extra = extra_subscribers if t.recorded else 0
        if pubs:
            need.append((t.name, 'pub', len(pubs)))
        if subs or extra:
            need.append((t.name, 'sub', len(subs) + extra))
    return need


def matches_needed(node: str, extra_subscribers: int = 0) -> dict:
    """``{(topic name, 'pub' | 'sub'): n}``: the matches the lockstep endpoints of ``node``
    must have before step 0 (the start-up handshake).

    A publisher needs its topic's subscribers other than the recorder (plus
    ``extra_subscribers`` on a recorded topic: the simulator waits for the recorders, a
    partner does not), a subscription its topic's publishers. These are the endpoint's own
    match counts: the graph's counts of :func:`start_gate` only say that ``node`` has
    discovered the other side, not that the other side has matched it, and a volatile sample
    sent in between is lost (docs/test_flakes.md, cause 1). Entries needing 0 are left out.
    """
    need = {}
    for t in TOPICS.values():
        if not t.lockstep:
            continue
        if node in t.publishers:
            n = len([s for s in t.subscribers if s != RECORDER])
            n += extra_subscribers if t.recorded else 0
            if n:
                need[(t.name, 'pub')] = n
        if node in t.subscribers:
            need[(t.name, 'sub')] = len(t.publishers)
    return need


def fully_qualified(node: str) -> str:
    """The ROS fully qualified name of registry node ``node`` (``/drone_1/drone_agent``)."""
    return '/' + node
