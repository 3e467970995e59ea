"""Node files convert and call: each is under 150 lines, and none types a topic name, a QoS
or a frame name (they come from payload_common.topics and payload_common.frames)."""
import ast
import pathlib

import pytest
from payload_common import frames, topics

SRC = pathlib.Path(__file__).resolve().parents[1] / 'ros_ws' / 'src'
NODE_FILES = sorted(p for p in SRC.glob('*/*/*_node.py') if p.parents[1].name == p.parent.name)
MAX_LINES = 150


def test_the_node_files_are_found():
    names = {p.name for p in NODE_FILES}
    assert {'sim_node.py', 'controller_node.py', 'drone_agent_node.py',
            'recorder_node.py'} <= names


@pytest.mark.parametrize('path', NODE_FILES, ids=lambda p: p.name)
def test_node_file_is_short(path):
    n = len(path.read_text().splitlines())
    assert n < MAX_LINES, f'{path.name} has {n} lines (the rule: under {MAX_LINES})'


def _strings(tree) -> set:
    """String constants of the module, docstrings excepted."""
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docs.add(id(first.value))
    return {n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs}


FORBIDDEN = ({t.name for t in topics.TOPICS.values()}
             | {frames.WORLD_ENU, frames.WORLD_NED, frames.PAYLOAD_FRD, frames.drone_frame(1)})


@pytest.mark.parametrize('path', NODE_FILES, ids=lambda p: p.name)
def test_node_file_types_no_topic_or_frame_name(path):
    tree = ast.parse(path.read_text())
    typed = _strings(tree) & FORBIDDEN
    typed |= {s for s in _strings(tree) if s.startswith('/drone_') or 'base_link' in s}
    assert not typed, f'{path.name} types {sorted(typed)}: use payload_common.topics/frames'
    qos = [n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and n.id == 'QoSProfile']
    assert not qos, f'{path.name} builds a QoSProfile: use payload_common.ros.topics'


def test_registry_is_consistent():
    """Every topic has a publisher; per-drone lockstep topics are one per drone; the start
    gate is what the simulator waited for before the registry existed."""
    for t in topics.TOPICS.values():
        assert t.publishers, t.name
        assert t.codec is None or t.codec.type_name == t.type
    assert len([t for t in topics.TOPICS.values() if t.relative == topics.DRONE_CMD]) == 4
    gate = {(name, kind): n for name, kind, n in topics.start_gate(1)}
    assert gate[(topics.PAYLOAD_STATE, 'sub')] == 1 + 1  # the controller (agents: radio)
    assert gate[(topics.drone_cmd(3), 'sub')] == 2 and gate[(topics.drone_cmd(3), 'pub')] == 1
    assert gate[(topics.radio(2), 'pub')] == 1 and gate[(topics.radio(2), 'sub')] == 2
    radio = topics.topic(topics.radio(2))
    assert radio.qos_for('lockstep') == topics.LOCKSTEP
    assert radio.qos_for('realtime') == topics.QosSpec('best_effort', 'volatile', 1)
    # the onboard links stay RELIABLE in real time, with a short queue (docs/realtime.md)
    for name in (topics.drone_cmd(2), topics.imu(2), topics.relative_measurement(2),
                 topics.PAYLOAD_STATE):
        assert topics.topic(name).qos_for('realtime') == topics.ONBOARD_REALTIME
    assert topics.ONBOARD_REALTIME.reliability == 'reliable'
    assert topics.topic(topics.drone_odom(2)).qos_for('realtime') == topics.LOCKSTEP
    with pytest.raises(ValueError, match='timing'):
        radio.qos_for('fast')
    assert topics.recorder_qos(topics.radio(2), 'realtime') == topics.QosSpec(
        'best_effort', 'volatile', topics.LOCKSTEP.depth)
    assert topics.recorder_qos(topics.radio(2), 'lockstep') == topics.LOCKSTEP
    # the agents read no simulator topic about the payload: only their radio
    assert {t.name for t in topics.subscribed_by(topics.agent(2))} == {
        topics.relative_measurement(2), topics.imu(2), topics.radio(2)}
    assert topics.link_setpoint(2) not in topics.TOPICS  # bags before issue 10 only
    assert gate[(topics.PAYLOAD_ODOM, 'sub')] == 1 and gate[(topics.CLOCK, 'sub')] == 1
    assert (topics.SIM_STATUS, 'sub') not in gate
    assert (topics.PAYLOAD_ODOM, 'sub') not in {(n, k) for n, k, _ in topics.start_gate(0)}
    with pytest.raises(KeyError, match='not a topic of the graph'):
        topics.topic('/drone_5/cmd')
