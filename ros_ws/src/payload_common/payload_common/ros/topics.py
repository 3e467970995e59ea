"""The ROS side of the topics registry (:mod:`payload_common.topics`).

:func:`qos_profile` turns a registry :class:`~payload_common.topics.QosSpec` into an rclpy
``QoSProfile``; :func:`publisher` and :func:`subscription` create the endpoint of a registry
topic with its type and QoS, so a node names only the topic.

The start-up handshake: each lockstep partner (``topics.PARTNERS``) runs a
:class:`ReadyAnnouncer`, which says once on ``/graph/ready`` that the node's own lockstep
endpoints are matched (``topics.matches_needed``); the simulator's :class:`StartGate` opens
when the graph's counts are met (:func:`gate_open`), its own endpoints are matched, every
partner has announced and ``extra`` recorders have said so on ``/recorder/ready``.
"""
import functools
import importlib

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from payload_common import topics
from payload_common.ros.ros_params import declare_int
from payload_common.timing import LogThrottle

_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {'volatile': DurabilityPolicy.VOLATILE,
               'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}


def qos_profile(spec: topics.QosSpec, deadline_s: float | None = None) -> QoSProfile:
    """The rclpy profile of ``spec`` (KEEP_LAST ``spec.depth``), with a QoS deadline of
    ``deadline_s`` [s] if given."""
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(spec.depth),
                         reliability=_RELIABILITY[spec.reliability],
                         durability=_DURABILITY[spec.durability])
    if deadline_s:
        profile.deadline = Duration(nanoseconds=int(round(deadline_s * 1e9)))
    return profile


@functools.lru_cache(maxsize=None)
def msg_class(type_name: str):
    """'pkg/msg/Name' -> the rclpy message class."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _name(topic: topics.Topic, relative: bool) -> str:
    return topic.relative if relative else topic.name


def publisher(node, name: str, relative: bool = False, timing: str = 'lockstep',
              deadline_s: float | None = None, on_deadline=None):
    """A publisher of registry topic ``name`` (absolute) on ``node``, with its type and its
    QoS in ``timing``; ``relative`` uses the name inside the node's namespace (the agents).
    ``deadline_s`` adds a QoS deadline, ``on_deadline(info)`` is rclpy's offered-deadline
    event callback (``info.total_count``, ``info.total_count_change``)."""
    t = topics.topic(name)
    events = PublisherEventCallbacks(deadline=on_deadline) if on_deadline else None
    return node.create_publisher(msg_class(t.type), _name(t, relative),
                                 qos_profile(t.qos_for(timing), deadline_s),
                                 event_callbacks=events)


def raw_publisher(node, name: str, **kwargs):
    """:func:`publisher` (same arguments) as ``send(data: bytes)``: serialized CDR through
    the rclpy handle (``Publisher.handle.publish_raw``, what ``Publisher.publish`` calls for
    bytes) without that method's per-call type dispatch and destruction guard (~1 us of its
    ~2 us outside the middleware per message; the simulator sends 18 a step). The node
    keeps the publisher, which outlives every call (destroyed with the node after its spin
    loop, node_runtime.run); anything but bytes is a TypeError."""
    return publisher(node, name, **kwargs).handle.publish_raw


def subscription(node, name: str, callback, relative: bool = False, raw: bool = False,
                 timing: str = 'lockstep', deadline_s: float | None = None,
                 on_deadline=None):
    """A subscription to registry topic ``name`` (see :func:`publisher`; ``on_deadline`` is
    the requested-deadline event callback)."""
    t = topics.topic(name)
    events = SubscriptionEventCallbacks(deadline=on_deadline) if on_deadline else None
    return node.create_subscription(msg_class(t.type), _name(t, relative), callback,
                                    qos_profile(t.qos_for(timing), deadline_s), raw=raw,
                                    event_callbacks=events)


def gate_open(node, extra_subscribers: int) -> bool:
    """Whether the graph seen by ``node`` meets :func:`payload_common.topics.start_gate`."""
    for name, kind, n in topics.start_gate(extra_subscribers):
        count = node.count_publishers(name) if kind == 'pub' else node.count_subscribers(name)
        if count < n:
            return False
    return True


def missing_matches(node, name: str, extra_subscribers: int = 0) -> list:
    """The entries of ``topics.matches_needed(name)`` that the lockstep endpoints of ``node``
    do not meet yet, as ``'/topic (pub): 0 of 5'`` strings (empty: all matched). Counts are
    the endpoints' own (``get_subscription_count`` / ``get_publisher_count``)."""
    need = topics.matches_needed(name, extra_subscribers)
    have = {(p.topic_name, 'pub'): p.get_subscription_count() for p in node.publishers}
    have.update({(s.topic_name, 'sub'): s.get_publisher_count() for s in node.subscriptions})
    return [f'{t} ({kind}): ' + (f'{have[(t, kind)]} of {n}' if (t, kind) in have else
                                 'no such endpoint (is the node in its namespace?)')
            for (t, kind), n in need.items() if have.get((t, kind), 0) < n]


class ReadyAnnouncer:
    """Publishes the node's fully qualified name once on ``/graph/ready`` as soon as its own
    lockstep endpoints are matched (:func:`missing_matches`), checked every 50 ms of wall
    time. Create it after the node's lockstep endpoints.

    Declares the node parameter ``wait_extra_subscribers`` (default 0; ``fly`` sets it to
    the number of recorders, as it sets the simulator's ``sim.wait_extra_subscribers``):
    each of the node's publishers of a recorded topic must have matched that many
    subscribers more than the registry's own. A count that leaves the recorders out is met
    by a recorder alone, while the partner it is for is still unmatched; a step-0 sample is
    then never sent to it (docs/test_flakes.md, cause 6).
    """

    def __init__(self, node, name: str) -> None:
        self._node, self._name = node, name
        self.extra_subscribers = declare_int(
            node, 'wait_extra_subscribers', 0, 0, 100,
            'recorders each of this node\'s recorded lockstep publishers must also have '
            'matched before it says it is ready for step 0', read_only=True)
        self._pub = publisher(node, topics.GRAPH_READY)
        self.sent = False
        self._log = LogThrottle(5.0)
        self._timer = node.create_timer(0.05, self._check,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _check(self) -> None:
        missing = [] if self.sent else missing_matches(self._node, self._name,
                                                       self.extra_subscribers)
        if self.sent or missing:
            if missing and self._log.due():   # not rclpy's throttle (timing.LogThrottle)
                self._node.get_logger().info(f'not ready for step 0: {"; ".join(missing)}')
            return
        self.sent = True
        self._pub.publish(msg_class(topics.topic(topics.GRAPH_READY).type)(
            data=self._node.get_fully_qualified_name()))
        self._timer.cancel()


class StartGate:
    """The simulator's gate before step 0 (module doc). Create it after the simulator's
    lockstep endpoints; :meth:`why_closed` says what is still missing (None: open)."""

    def __init__(self, node, extra_subscribers: int, observers: int = 0) -> None:
        self._node, self._extra = node, int(extra_subscribers)
        self._observers = int(observers)
        self.log = LogThrottle(5.0)   # for the caller's "start gate closed" message
        self.recorders, self.partners = set(), set()
        subscription(node, topics.RECORDER_READY, lambda m: self.recorders.add(m.data))
        subscription(node, topics.GRAPH_READY, lambda m: self.partners.add(m.data))

    def why_closed(self) -> str | None:
        if not gate_open(self._node, self._extra):
            return 'not every lockstep endpoint is in the graph yet'
        waiting = [p for p in topics.PARTNERS if topics.fully_qualified(p) not in self.partners]
        if waiting:
            return f'waiting for /graph/ready from {", ".join(waiting)}'
        if len(self.recorders) < self._extra:
            return f'{len(self.recorders)} of {self._extra} recorders ready'
        observers = self.partners - {topics.fully_qualified(p) for p in topics.PARTNERS}
        if len(observers) < self._observers:
            return f'{len(observers)} of {self._observers} observers ready on /graph/ready'
        missing = missing_matches(self._node, topics.SIM, self._extra)
        return f'own endpoints not matched: {"; ".join(missing)}' if missing else None
