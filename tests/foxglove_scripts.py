"""Compile and run the Foxglove user scripts of the layout outside Foxglove (tests only).

The scripts (``payload_bringup/viewers/scripts/*.ts``, embedded in the layout) are
TypeScript; dukpy compiles them (its bundled TypeScript compiler, ES5 output in the
System.register module format) and runs them in its embedded JavaScript interpreter
(Duktape), with a few lines standing in for Foxglove's module loader. A script gets the
events Foxglove would give it, ``{topic, message}`` in log-time order, each message a plain
mapping of the fields the script reads, and the layout's global variables.
"""
from __future__ import annotations

import functools
import json
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
VIEWERS = ROOT / 'ros_ws' / 'src' / 'payload_bringup' / 'viewers'
SCRIPTS = VIEWERS / 'scripts'
LAYOUT = VIEWERS / 'payload_transport.foxglove.json'

_LOADER = """
var __exports = {};
var System = {register: function (deps, body) {
  var mod = body(function (name, value) { __exports[name] = value; return value; },
                 {id: 'script'});
  mod.execute();
}};
"""
_RUN = """
var out = [];
var events = dukpy['events'];
for (var i = 0; i < events.length; i++) {
  if (__exports.inputs.indexOf(events[i].topic) < 0) { continue; }  // Foxglove sends inputs only
  var r = __exports['default'](events[i], dukpy['globals']);
  if (r !== undefined) { out.push(r); }
}
({inputs: __exports.inputs, output: __exports.output, messages: out});
"""


@functools.lru_cache(maxsize=None)
def compiled(source: str) -> str:
    """The script's JavaScript (dukpy's TypeScript compiler)."""
    import dukpy
    return dukpy.typescript_compile(source)


def run(source: str, events: list, globals_: dict | None = None) -> dict:
    """Run one script on those of ``events`` on its inputs (as Foxglove delivers them);
    ``{'inputs', 'output', 'messages'}`` (its outputs)."""
    import dukpy
    js = dukpy.JSInterpreter()
    js.evaljs(_LOADER + compiled(source))
    return js.evaljs(_RUN, events=events, globals=globals_ or {})


def layout_scripts(layout: dict | None = None) -> dict:
    """``{name: source}`` of the user scripts embedded in the layout."""
    layout = layout if layout is not None else json.loads(LAYOUT.read_text())
    return {node['name']: node['sourceCode'] for node in layout['userNodes'].values()}


def _stamp(ns: int) -> dict:
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


def _xyz(v) -> dict:
    return {'x': float(v[0]), 'y': float(v[1]), 'z': float(v[2])}


def odom_event(topic: str, t_ns: int, pos, quat) -> dict:
    """A nav_msgs/Odometry event (the fields the scripts read)."""
    return {'topic': topic, 'message': {
        'header': {'stamp': _stamp(t_ns), 'frame_id': 'world_ned'},
        'pose': {'pose': {'position': _xyz(pos), 'orientation': dict(
            zip('xyzw', (float(c) for c in quat)))}}}}


def pose_event(topic: str, t_ns: int, pos, quat) -> dict:
    """A geometry_msgs/PoseStamped event."""
    return {'topic': topic, 'message': {
        'header': {'stamp': _stamp(t_ns), 'frame_id': 'world_ned'},
        'pose': {'position': _xyz(pos), 'orientation': dict(
            zip('xyzw', (float(c) for c in quat)))}}}


def bag_events(bag, topic_names) -> list:
    """The events of ``topic_names`` in a bag, in log-time order (rosbags, as recorded)."""
    from rosbags.rosbag2 import Reader
    from payload_bringup import bagio
    store = bagio.typestore()
    out = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in set(topic_names)]
        for conn, _t, data in reader.messages(connections=conns):
            m = store.deserialize_cdr(data, conn.msgtype)
            ns = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            pose = m.pose.pose if conn.msgtype == 'nav_msgs/msg/Odometry' else m.pose
            p, q = pose.position, pose.orientation
            make = odom_event if conn.msgtype == 'nav_msgs/msg/Odometry' else pose_event
            out.append(make(conn.topic, ns, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)))
    return out
