"""The viewer configurations of payload_bringup (issue 13, item 3) fit the graph.

``payload_bringup/viewers/payload_transport.foxglove.json`` (a Foxglove layout) and
``payload_transport.rviz`` (an RViz2 config) are installed to
``share/payload_bringup/viewers`` (byte-identical), and everything they name exists:

- every topic is a recorded topic of the registry (``payload_common.topics``), so it is in
  every bag and on the live graph; RViz displays subscribe with a type of their class and a
  QoS that matches the registry's publisher (a RELIABLE or TRANSIENT_LOCAL subscription
  never matches a weaker publisher);
- every Foxglove message path (``/topic.field.field``, ``.@rpy.roll``) resolves in the
  topic's message definition (rosbags' ROS 2 Jazzy type store plus the project's types), or,
  for a ``/studio_script/...`` topic, in what the layout's user script of that output
  returns (the scripts run on one step of inputs; their values: tests/test_foxglove_scripts.py);
- every frame (3D panel follow frame, grid frame, RViz fixed and target frame) is one of
  ``payload_common.frames`` and on ``/tf`` or ``/tf_static``;
- every panel of the Foxglove layout tree has a configuration.

The checks can fail: a wrong topic, field, frame or QoS in a copy is found.
"""
import copy
import json
import os
import pathlib
import re

import pytest
import yaml

import foxglove_scripts as fs
from payload_common import frames, topics

ROOT = pathlib.Path(__file__).resolve().parents[1]
VIEWERS = ROOT / 'ros_ws' / 'src' / 'payload_bringup' / 'viewers'
FOXGLOVE = VIEWERS / 'payload_transport.foxglove.json'
RVIZ = VIEWERS / 'payload_transport.rviz'
KNOWN_FRAMES = {frames.WORLD_ENU, frames.WORLD_NED, frames.PAYLOAD_FRD,
                *(frames.drone_frame(i) for i in range(1, topics.N_DRONES + 1))}
RVIZ_TYPES = {'rviz_default_plugins/MarkerArray': 'visualization_msgs/msg/MarkerArray',
              'rviz_default_plugins/Odometry': 'nav_msgs/msg/Odometry',
              'rviz_default_plugins/Pose': 'geometry_msgs/msg/PoseStamped'}
RPY = ('roll', 'pitch', 'yaw')


@pytest.fixture(scope='module')
def store():
    from payload_bringup import bagio
    return bagio.typestore()


@pytest.fixture(scope='module')
def script_fields():
    """``{output topic: field names}`` of the layout's user scripts, from one output each."""
    return outputs_of(json.loads(FOXGLOVE.read_text()))


def outputs_of(layout: dict) -> dict:
    out = {}
    for source in fs.layout_scripts(layout).values():
        probe = fs.run(source, [])
        events = [fs.odom_event(t, 0, (0, 0, 0), (0, 0, 0, 1)) if t.startswith('/sim/')
                  else fs.pose_event(t, 0, (0, 0, 0), (0, 0, 0, 1)) for t in probe['inputs']]
        for t in probe['inputs']:
            _recorded(t)
        globals_ = layout['globalVariables']
        result = fs.run(source, events, globals_)
        assert result['output'].startswith('/studio_script/'), result['output']
        assert len(result['messages']) == 1, result
        out[result['output']] = set(result['messages'][0])
    return out


def _recorded(name: str) -> topics.Topic:
    t = topics.topic(name)
    assert t.recorded, f'{name} is not recorded: not in a bag'
    return t


def check_message_path(store, path: str, script_fields: dict) -> None:
    """``/topic.a.b`` resolves field by field in the topic's type (``@rpy`` on a Quaternion);
    a user script's output topic, in the fields its messages have."""
    m = re.fullmatch(r'(/[\w/]+)((?:\.[\w@]+)*)', path)
    assert m, f'not a message path: {path!r}'
    if m.group(1).startswith('/studio_script/'):
        parts = [p for p in m.group(2).split('.') if p]
        assert m.group(1) in script_fields, f'{path}: no user script outputs {m.group(1)}'
        assert len(parts) == 1 and parts[0] in script_fields[m.group(1)], path
        return
    msgtype = _recorded(m.group(1)).type
    parts = [p for p in m.group(2).split('.') if p]
    while parts:
        part = parts.pop(0)
        if part == '@rpy':
            assert msgtype == 'geometry_msgs/msg/Quaternion', f'{path}: @rpy on {msgtype}'
            assert len(parts) == 1 and parts[0] in RPY, path
            return
        fields = dict(store.fielddefs[msgtype][1])
        assert part in fields, f'{path}: {msgtype} has no field {part!r}'
        kind, spec = fields[part]
        if kind.name == 'NAME':
            msgtype = spec
        else:
            assert not parts, f'{path}: {part!r} is not a message'


def _panel_ids(node) -> list:
    if isinstance(node, str):
        return [node]
    return _panel_ids(node['first']) + _panel_ids(node['second'])


def check_foxglove(store, layout: dict, script_fields: dict) -> None:
    configs = layout['configById']
    for pid in _panel_ids(layout['layout']):
        assert pid in configs, f'panel {pid} has no configuration'
    for pid, cfg in configs.items():
        kind = pid.split('!')[0]
        if kind == '3D':
            assert cfg['followTf'] in KNOWN_FRAMES, cfg['followTf']
            for key in cfg['transforms']:
                assert key.startswith('frame:') and key[6:] in KNOWN_FRAMES, key
            for layer in cfg['layers'].values():
                assert layer.get('frameId', frames.WORLD_ENU) in KNOWN_FRAMES, layer
            shown = [name for name, t in cfg['topics'].items() if t.get('visible')]
            assert {topics.TF, topics.SCENE} <= set(shown), shown
            for name in cfg['topics']:
                _recorded(name)
        elif kind == 'Plot':
            assert cfg['paths'], pid
            for p in cfg['paths']:
                check_message_path(store, p['value'], script_fields)
        elif kind == 'RawMessages':
            check_message_path(store, cfg['topicPath'], script_fields)
        else:
            raise AssertionError(f'panel kind {kind} not checked by this test')


def check_rviz(config: dict) -> None:
    vm = config['Visualization Manager']
    assert vm['Global Options']['Fixed Frame'] in KNOWN_FRAMES
    assert vm['Views']['Current']['Target Frame'] in KNOWN_FRAMES
    classes = [d['Class'] for d in vm['Displays']]
    assert 'rviz_default_plugins/TF' in classes and 'rviz_default_plugins/MarkerArray' in classes
    for d in vm['Displays']:
        if 'Topic' not in d:
            continue
        sub = d['Topic']
        t = _recorded(sub['Value'])
        assert t.type == RVIZ_TYPES[d['Class']], (d['Name'], t.type)
        if sub['Reliability Policy'] == 'Reliable':
            assert t.qos.reliability == 'reliable', d['Name']
        if sub['Durability Policy'] == 'Transient Local':
            assert t.qos.durability == 'transient_local', d['Name']
        if d['Class'] == 'rviz_default_plugins/MarkerArray':
            assert sub['Value'] == topics.SCENE


def _installed(name: str) -> pathlib.Path:
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        path = pathlib.Path(prefix, 'share', 'payload_bringup', 'viewers', name)
        if path.is_file():
            return path
    raise AssertionError(f'{name} is not installed under share/payload_bringup/viewers')


@pytest.mark.parametrize('src', [FOXGLOVE, RVIZ], ids=lambda p: p.suffix)
def test_viewer_config_is_installed(src):
    assert _installed(src.name).read_bytes() == src.read_bytes()


def test_foxglove_layout_names_what_the_graph_has(store, script_fields):
    assert set(script_fields) == {'/studio_script/payload_position_error_world_ned',
                                  '/studio_script/formation_error'}
    check_foxglove(store, json.loads(FOXGLOVE.read_text()), script_fields)


def test_rviz_config_names_what_the_graph_has():
    check_rviz(yaml.safe_load(RVIZ.read_text()))


def test_the_checks_can_fail(store, script_fields):
    layout = json.loads(FOXGLOVE.read_text())
    for mutate in (
            lambda c: c['configById']['Plot!position']['paths'][0].update(
                value='/sim/payload/odom.pose.pose.position.w'),
            lambda c: c['configById']['Plot!euler']['paths'][0].update(
                value='/sim/payload/odom.pose.pose.position.@rpy.roll'),
            lambda c: c['configById']['3D!scene'].update(followTf='payload'),
            lambda c: c['configById']['3D!scene']['topics'].update({'/viz/scenes': {}}),
            lambda c: c['configById'].pop('Plot!formation'),
            lambda c: c['configById']['Plot!formation']['paths'][0].update(
                value='/studio_script/formation_error.err_13_m'),
            lambda c: c['configById']['Plot!position_error']['paths'][0].update(
                value='/studio_script/position_error.x_m')):
        bad = copy.deepcopy(layout)
        mutate(bad)
        with pytest.raises((AssertionError, KeyError)):
            check_foxglove(store, bad, script_fields)
    config = yaml.safe_load(RVIZ.read_text())
    displays = config['Visualization Manager']['Displays']
    marker = next(d for d in displays if d['Class'] == 'rviz_default_plugins/MarkerArray')
    for mutate in (lambda d: d['Topic'].update(Value='/sim/payload/odom'),
                   lambda d: d['Topic'].update({'Durability Policy': 'Transient Local'}),
                   lambda d: d['Topic'].update(Value='/viz/markers')):
        bad = copy.deepcopy(config)
        mutate(next(d for d in bad['Visualization Manager']['Displays']
                    if d['Name'] == marker['Name']))
        with pytest.raises((AssertionError, KeyError)):
            check_rviz(bad)
