"""The ROS side of the topics registry (:mod:`payload_common.topics`).

:func:`qos_profile` turns a registry :class:`~payload_common.topics.QosSpec` into an rclpy
``QoSProfile``; :func:`publisher` and :func:`subscription` create the endpoint of a registry
topic with its type and QoS, so a node names only the topic.
"""
import functools
import importlib

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from payload_common import topics

_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {'volatile': DurabilityPolicy.VOLATILE,
               'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}


def qos_profile(spec: topics.QosSpec) -> QoSProfile:
    """The rclpy profile of ``spec`` (KEEP_LAST ``spec.depth``)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(spec.depth),
                      reliability=_RELIABILITY[spec.reliability],
                      durability=_DURABILITY[spec.durability])


@functools.lru_cache(maxsize=None)
def msg_class(type_name: str):
    """'pkg/msg/Name' -> the rclpy message class."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _name(topic: topics.Topic, relative: bool) -> str:
    return topic.relative if relative else topic.name


def publisher(node, name: str, relative: bool = False):
    """A publisher of registry topic ``name`` (absolute) on ``node``, with its type and QoS;
    ``relative`` uses the name inside the node's namespace (the agents)."""
    t = topics.topic(name)
    return node.create_publisher(msg_class(t.type), _name(t, relative), qos_profile(t.qos))


def subscription(node, name: str, callback, relative: bool = False, raw: bool = False):
    """A subscription to registry topic ``name`` (see :func:`publisher`)."""
    t = topics.topic(name)
    return node.create_subscription(msg_class(t.type), _name(t, relative), callback,
                                    qos_profile(t.qos), raw=raw)


def gate_open(node, extra_subscribers: int) -> bool:
    """Whether the graph seen by ``node`` meets :func:`payload_common.topics.start_gate`."""
    for name, kind, n in topics.start_gate(extra_subscribers):
        count = node.count_publishers(name) if kind == 'pub' else node.count_subscribers(name)
        if count < n:
            return False
    return True
