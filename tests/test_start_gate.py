"""The simulator's start gate waits for its partners' own word, not for the graph's counts.

The flake this guards against (docs/test_flakes.md, cause 1): the simulator saw every
endpoint of the graph (its discovery's counts), waited its settle time and sent step 0, but
drone 1 had not yet matched one of its inputs; the step was lost, re-requested after
``sim.command_timeout_s`` and its /clock went out twice. Here, in one process, a stand-in
graph satisfies every count the old gate looked at (``topics.start_gate``): the gate must
stay closed until the controller and the four agents have announced on /graph/ready.
"""
import contextlib
import time

import pytest
from payload_common import topics

N = topics.N_DRONES


def test_matches_needed_are_the_partners_own_endpoints():
    """Pure registry: what each node's own endpoints must match before step 0."""
    ctrl = topics.matches_needed(topics.CONTROLLER)
    assert ctrl == {(topics.PAYLOAD_STATE, 'sub'): 1,
                    **{(topics.radio(i), 'pub'): 1 for i in range(1, N + 1)}}
    # the agents read no simulator topic about the payload: their radio only
    assert topics.matches_needed(topics.agent(2)) == {
        (topics.relative_measurement(2), 'sub'): 1, (topics.imu(2), 'sub'): 1,
        (topics.radio(2), 'sub'): 1, (topics.drone_cmd(2), 'pub'): 1}
    sim = topics.matches_needed(topics.SIM, extra_subscribers=1)
    assert sim[(topics.PAYLOAD_STATE, 'pub')] == 1 + 1   # controller, recorder
    assert sim[(topics.CLOCK, 'pub')] == 1                    # the recorder only
    assert sim[(topics.drone_cmd(3), 'sub')] == 1
    assert (topics.CLOCK, 'pub') not in topics.matches_needed(topics.SIM)  # nobody waits
    ready = topics.topic(topics.GRAPH_READY)
    assert set(ready.publishers) == set(topics.PARTNERS) and ready.subscribers == (topics.SIM,)
    assert ready.qos.durability == 'transient_local' and ready.qos.depth >= len(topics.PARTNERS)
    assert not ready.recorded


def _spin_until(executor, cond, timeout_s=20.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
        if cond():
            return True
    return False


def _old_gate(sim):
    """The gate before the handshake: the graph's counts only."""
    def gate() -> bool:
        return all((sim.count_publishers(t) if k == 'pub' else sim.count_subscribers(t)) >= n
                   for t, k, n in topics.start_gate(0))
    return gate


@contextlib.contextmanager
def _sim_and_stand_in(rclpy_context, overrides=()):
    """The simulator node (parameter ``overrides``) and, on a node ``fake``, every lockstep
    endpoint of the controller and the agents, spun by one executor; yields ``(sim, fake,
    ex, step0)``, ``step0`` the list the simulator's /payload/state samples go to."""
    import rclpy
    from payload_common.ros.topics import publisher, subscription
    from payload_sim.sim_node import PayloadSimNode
    from rclpy.executors import SingleThreadedExecutor
    sim = PayloadSimNode(context=rclpy_context, parameter_overrides=list(overrides))
    fake = rclpy.create_node('stand_in_graph', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(sim)
    ex.add_node(fake)
    keep, step0 = [], []
    try:
        keep.append(subscription(fake, topics.PAYLOAD_STATE, step0.append, raw=True))
        keep.append(publisher(fake, topics.REFERENCE))
        for i in range(1, N + 1):
            for name in (topics.relative_measurement(i), topics.imu(i), topics.radio(i)):
                keep.append(subscription(fake, name, lambda _m: None))
            keep.append(publisher(fake, topics.radio(i)))
            keep.append(publisher(fake, topics.drone_cmd(i)))
        yield sim, fake, ex, step0
    finally:
        ex.shutdown()
        fake.destroy_node()
        sim.destroy_node()


@pytest.mark.ros
def test_gate_waits_for_the_observers_outside_the_graph(rclpy_context):
    """``sim.wait_observers`` 1 (./fly with a radio-outage scheduler): every partner ready
    and every /clock subscriber of the graph matched (the agents' and the controller's
    sim-time subscriptions), the gate stays closed until one more name is heard on
    /graph/ready. A count of /clock subscribers was met by the graph's own, and a scheduler
    that matched late saw no sim time of a 2.5 s flight and applied no outage."""
    from payload_common.ros.topics import publisher, subscription
    from rclpy.parameter import Parameter
    from std_msgs.msg import String
    with _sim_and_stand_in(rclpy_context, [
            Parameter('sim.wait_observers', Parameter.Type.INTEGER, 1)]) as (
            sim, fake, ex, step0):
        clocks = []
        sim_time = [subscription(fake, topics.CLOCK, clocks.append) for _ in range(6)]
        ready = publisher(fake, topics.GRAPH_READY)
        for p in topics.PARTNERS:
            ready.publish(String(data=topics.fully_qualified(p)))
        assert _spin_until(ex, lambda: 'graph/ready from' not in (sim._gate.why_closed() or '')
                           and all(s.get_publisher_count() for s in sim_time))
        _spin_until(ex, lambda: False, 1.5)
        assert not step0, 'stepped before the observer was ready'
        assert '0 of 1 observers' in sim._gate.why_closed()
        ready.publish(String(data='/fault_scheduler'))
        assert _spin_until(ex, lambda: step0 and clocks), 'did not step with the observer'


@pytest.mark.ros
def test_gate_stays_closed_until_the_partners_have_announced(rclpy_context):
    from payload_common.ros.topics import publisher
    from std_msgs.msg import String
    with _sim_and_stand_in(rclpy_context) as (sim, fake, ex, step0):
        assert _spin_until(ex, _old_gate(sim)), 'the stand-in graph never matched'
        _spin_until(ex, lambda: False, 3.0)   # three times the settle time (1 s)
        assert not step0, 'stepped on the graph counts alone'
        assert 'graph/ready' in sim._gate.why_closed()
        ready = publisher(fake, topics.GRAPH_READY)
        names = [topics.fully_qualified(p) for p in topics.PARTNERS]
        for name in names[:-1]:
            ready.publish(String(data=name))
        _spin_until(ex, lambda: False, 1.5)
        assert not step0, 'stepped with one agent not ready'
        assert topics.PARTNERS[-1] in sim._gate.why_closed()
        ready.publish(String(data=names[-1]))
        assert _spin_until(ex, lambda: step0), 'did not step once every partner was ready'


def _announcer_pair(rclpy_context, overrides=()):
    """A ``payload_controller`` node (with parameter ``overrides``), an ``other`` node for
    the far ends, an executor spinning both, and the list /graph/ready messages go to."""
    import rclpy
    from payload_common.ros.topics import subscription
    from rclpy.executors import SingleThreadedExecutor
    node = rclpy.create_node('payload_controller', context=rclpy_context,
                             parameter_overrides=list(overrides))
    other = rclpy.create_node('other', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    ex.add_node(other)
    heard = []
    subscription(other, topics.GRAPH_READY, heard.append)
    return node, other, ex, heard


@pytest.mark.ros
def test_ready_announcer_waits_for_its_own_matches(rclpy_context):
    """A partner announces once, when its own subscription has a publisher and its own
    publisher its subscriber, not before."""
    from payload_common.ros.topics import missing_matches, publisher, ReadyAnnouncer
    from payload_common.ros.topics import subscription
    node, other, ex, heard = _announcer_pair(rclpy_context)
    try:
        absent = missing_matches(node, topics.CONTROLLER)   # no lockstep endpoint yet
        assert len(absent) == 1 + N and all('no such endpoint' in m for m in absent)
        sub = subscription(node, topics.PAYLOAD_STATE, lambda _m: None)
        outs = [publisher(node, topics.radio(i)) for i in range(1, N + 1)]
        announcer = ReadyAnnouncer(node, topics.CONTROLLER)
        publisher(other, topics.PAYLOAD_STATE)
        for i in range(1, N):   # every set-point but the last has its subscriber
            subscription(other, topics.radio(i), lambda _m: None)
        assert _spin_until(ex, lambda: sub.get_publisher_count() > 0
                           and outs[N - 2].get_subscription_count() > 0)
        _spin_until(ex, lambda: False, 0.5)
        assert not announcer.sent and not heard
        subscription(other, topics.radio(N), lambda _m: None)
        assert _spin_until(ex, lambda: heard)
        _spin_until(ex, lambda: False, 0.3)
        assert [m.data for m in heard] == ['/payload_controller'] and announcer.sent
    finally:
        ex.shutdown()
        node.destroy_node()
        other.destroy_node()


@pytest.mark.parametrize('recorders', [0, 1])
@pytest.mark.ros
def test_ready_announcer_counts_the_recorders(rclpy_context, recorders):
    """Cause 6 (docs/test_flakes.md): a publisher's match count must not be met by a
    recorder standing in for the partner it is for. A recorder subscribes to every
    set-point, no agent does yet: with ``wait_extra_subscribers`` 0 (the count before the
    fix) the controller already says it is ready, and a step-0 set-point would go to the
    recorder only; with 1 it waits for each agent as well."""
    from payload_common.ros.topics import missing_matches, publisher, ReadyAnnouncer
    from payload_common.ros.topics import subscription
    from rclpy.parameter import Parameter
    node, other, ex, heard = _announcer_pair(rclpy_context, [
        Parameter('wait_extra_subscribers', Parameter.Type.INTEGER, recorders)])
    try:
        subscription(node, topics.PAYLOAD_STATE, lambda _m: None)
        outs = [publisher(node, topics.radio(i)) for i in range(1, N + 1)]
        recorded_only = [publisher(node, name) for name in (topics.REFERENCE, topics.SCENE)]
        announcer = ReadyAnnouncer(node, topics.CONTROLLER)
        assert announcer.extra_subscribers == recorders
        publisher(other, topics.PAYLOAD_STATE)
        for i in range(1, N + 1):   # the recorder's subscriptions
            subscription(other, topics.radio(i), lambda _m: None)
        for pub in recorded_only:
            subscription(other, pub.topic_name, lambda _m: None)
        assert _spin_until(ex, lambda: all(p.get_subscription_count() == 1 for p in outs))
        if recorders == 0:
            assert _spin_until(ex, lambda: heard), 'the recorder alone met the old count'
            return
        _spin_until(ex, lambda: False, 0.5)
        assert not announcer.sent and not heard
        for i in range(1, N + 1):   # the agents' subscriptions
            subscription(other, topics.radio(i), lambda _m: None)
        assert _spin_until(ex, lambda: heard), missing_matches(node, topics.CONTROLLER, 1)
        assert [m.data for m in heard] == ['/payload_controller']
    finally:
        ex.shutdown()
        node.destroy_node()
        other.destroy_node()


@pytest.mark.ros
def test_shutdown_tolerates_the_signal_handlers_race(monkeypatch, ros_domain_id):
    """rclpy's signal handler may shut the context down between ``try_shutdown``'s ``ok()``
    check and its own shutdown, which then raises: ``node_runtime.shutdown`` accepts that
    (the context is down), and still raises when the context stays up."""
    import rclpy
    from payload_common.ros import node_runtime
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    real = rclpy.try_shutdown

    def racing(context=None):
        real(context=context)                          # the signal handler got there first
        raise RuntimeError('failed to shutdown: rcl_shutdown already called')
    monkeypatch.setattr(rclpy, 'try_shutdown', racing)
    node_runtime.shutdown(context)
    assert not rclpy.ok(context=context)
    other = rclpy.context.Context()
    rclpy.init(context=other, domain_id=ros_domain_id)

    def failing(context=None):
        raise RuntimeError('something else')
    monkeypatch.setattr(rclpy, 'try_shutdown', failing)
    with pytest.raises(RuntimeError, match='something else'):
        node_runtime.shutdown(other)
    monkeypatch.setattr(rclpy, 'try_shutdown', real)
    node_runtime.shutdown(other)
    assert not rclpy.ok(context=other)


@pytest.mark.ros
def test_raw_publisher_sends_the_bytes_and_refuses_messages(rclpy_context):
    """ros.topics.raw_publisher (the simulator's and the controller's per-step sends): the
    bytes arrive as they were given; the publisher is the node's; a message object is a
    TypeError (publish_raw takes bytes only)."""
    import rclpy
    from payload_common import wire
    from payload_common.ros.topics import raw_publisher, subscription
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    node = rclpy.create_node('raw_publisher_test', context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    try:
        got = []
        subscription(node, topics.CLOCK, got.append, raw=True)
        send = raw_publisher(node, topics.CLOCK)
        assert list(node.publishers)[-1].topic_name == topics.CLOCK
        assert _spin_until(ex, lambda: node.count_subscribers(topics.CLOCK) == 1)
        data = wire.CLOCK.encode({'sec': 3, 'nanosec': 7})
        assert _spin_until(ex, lambda: send(data) or got)
        assert got[0] == data
        with pytest.raises(TypeError):
            send(Clock())
    finally:
        ex.shutdown()
        node.destroy_node()
