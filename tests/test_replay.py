"""Bag regression: the reference bag's recorded inputs, fed again through the nodes' cores,
give the recorded outputs (B6 layer 6).

- In process: every step of the bag, for the payload controller and the four agents, through
  the nodes' own conversions (``controller_node.to_measurement``, ``agent_io.to_inputs``)
  and configurations (``config.build``) into the cores; outputs equal the recorded
  ``/drone_<i>/link_setpoint``, ``/payload/reference`` and ``/drone_<i>/cmd`` to 1e-9. The
  bag predates the radio: ``/drone_<i>/radio`` is composed from it (:func:`compose_radio`).
- Over DDS: the recorded serialized bytes (plus /clock) published, one step at a time, into
  a live ``drone_agent_node`` and ``payload_controller_node`` (lockstep pacing: a step's
  inputs, wait for that step's outputs, then the next); published outputs equal the recorded.
- A 1 % change of one gain makes both replays differ by more than 1e-6 (the test can fail).

The cores are configured from ``bags/reference/params.yaml``, the full resolved parameters of
the run that recorded the bag (its /sim/params has only the simulator's role; the test checks
that both agree), so the tests follow whatever the bag recorded: after a change of a core's
behaviour, re-record with ``tools/record_reference_bag.sh`` (bags/README.md).
"""
from __future__ import annotations

import functools
import pathlib
import time
from dataclasses import dataclass

import numpy as np
import pytest

from payload_bringup.processes import ros_args
from payload_common import params, wire

pytestmark = pytest.mark.ros
ROOT = pathlib.Path(__file__).resolve().parents[1]
REFERENCE = ROOT / 'bags' / 'reference'
N_DRONES = 4
TOL = 1e-9
PERTURBED = 1e-6
CMD_FIELDS = {'thrust': 'thrust', 'torque_body': 'torque_body',
              'force_des_world': 'u_world', 'attitude_des_euler': 'Phi_d',
              'q_hat_world': 'q_hat', 'dq_hat_world': 'dq_hat'}
SETPOINT_FIELDS = ('q_des_world', 'dq_des_world', 'force_des')


def _codec(topic: str) -> wire.Codec:
    if topic == '/clock':
        return wire.CLOCK
    if topic == '/payload/reference':
        return wire.POSE_STAMPED
    if topic == '/payload/state':
        return wire.PAYLOAD_STATE
    return {'relative_measurement': wire.RELATIVE_MEASUREMENT, 'imu': wire.IMU,
            'link_setpoint': wire.LINK_SETPOINT, 'radio': wire.PAYLOAD_RADIO,
            'cmd': wire.DRONE_COMMAND}[topic.rsplit('/')[-1]]


def compose_radio(raw: dict) -> None:
    """Add ``/drone_<i>/radio`` to ``raw``: the reference bag predates the radio (issue 10),
    so each radio message is composed from the recorded /payload/state and
    /drone_<i>/link_setpoint exactly as the controller composes it
    (payload_controller.radio.radio_values; its sequence number is the step in lockstep)."""
    from types import SimpleNamespace

    from payload_controller.radio import radio_values
    for i in range(1, N_DRONES + 1):
        out = raw.setdefault(f'/drone_{i}/radio', {})
        for ns, data in raw[f'/drone_{i}/link_setpoint'].items():
            if ns not in raw['/payload/state'] or ns in out:
                continue
            state = wire.PAYLOAD_STATE.decode(raw['/payload/state'][ns])
            sp = wire.LINK_SETPOINT.decode(data)
            link = SimpleNamespace(q_des_world=sp['q_des_world'],
                                   dq_des_world=sp['dq_des_world'], force_des=sp['force_des'])
            out[ns] = wire.PAYLOAD_RADIO.encode(radio_values(state, link, i, state['step']))


REPLAYED = ['/clock', '/payload/state', '/payload/reference'] + [
    f'/drone_{i}/{t}' for i in range(1, N_DRONES + 1)
    for t in ('relative_measurement', 'imu', 'link_setpoint', 'cmd')]


@dataclass(frozen=True)
class Recording:
    """The reference bag: parameters and, per topic, ``{stamp ns: serialized bytes}``."""

    flat: dict
    sim_params: dict
    raw: dict
    steps: tuple     # stamps [ns] of /payload/state, in order

    def decoded(self, topic: str, ns: int) -> dict:
        return _codec(topic).decode(self.raw[topic][ns])


@functools.lru_cache(maxsize=None)
def load_reference(bag: pathlib.Path = REFERENCE) -> Recording:
    """Read the bag with rosbags (first message of each stamp: a repeat is a re-request)."""
    from rosbags.rosbag2 import Reader
    assert (bag / 'metadata.yaml').is_file(), \
        f'{bag}: no reference bag (tools/record_reference_bag.sh)'
    raw: dict = {t: {} for t in REPLAYED}
    sim_text = None
    with Reader(bag) as reader:
        for conn, _ts, data in reader.messages():
            if conn.topic in raw:
                data = bytes(data)
                raw[conn.topic].setdefault(wire.stamp_ns(_codec(conn.topic).decode(data)), data)
            elif conn.topic == '/sim/params' and sim_text is None:
                from rosbags.typesys import get_typestore, Stores
                store = get_typestore(Stores.ROS2_JAZZY)
                sim_text = store.deserialize_cdr(bytes(data), conn.msgtype).data
    assert sim_text is not None, f'{bag}: no /sim/params'
    sim = params.parse_param_text(sim_text, None, '/sim/params')
    # Parameters the schema no longer has are dropped; new ones take their defaults.
    flat = params.resolve(params.read_param_file(bag / 'params.yaml'), strict=False)
    compose_radio(raw)
    return Recording(flat=flat, sim_params=sim, raw=raw,
                     steps=tuple(sorted(raw['/payload/state'])))


def _perturbed(flat: dict, name: str, factor: float) -> dict:
    key = f'gains.{flat["controller"]}.{name}'
    value = flat[key]
    out = dict(flat)
    out[key] = [v * factor for v in value] if isinstance(value, list) else value * factor
    return out


def _err(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))


# --- in-process replay ----------------------------------------------------------------------

def replay_agent(rec: Recording, index: int, flat: dict | None = None,
                 max_steps: int | None = None) -> tuple:
    """Feed drone ``index``'s recorded inputs through the core as the node does.

    Returns ``(max error per command field, steps compared)``.
    """
    from drone_agent import agent_control as core
    from drone_agent import config as agent_config
    from drone_agent.agent_io import to_inputs
    cfg, dt = agent_config.build(rec.flat if flat is None else flat, index)
    state = core.initial_state(cfg)
    topics = {'relative': f'/drone_{index}/relative_measurement',
              'imu': f'/drone_{index}/imu', 'radio': f'/drone_{index}/radio'}
    cmd_topic = f'/drone_{index}/cmd'
    errs = dict.fromkeys(CMD_FIELDS, 0.0)
    n = 0
    for ns in rec.steps[:max_steps]:
        if not all(ns in rec.raw[t] for t in topics.values()):
            break   # the last measurements of a run may have no set-point
        msgs = {slot: rec.decoded(t, ns) for slot, t in topics.items()}
        state, out = core.step(cfg, state, to_inputs(msgs, index), dt)
        if ns not in rec.raw[cmd_topic]:
            break
        cmd = rec.decoded(cmd_topic, ns)
        assert (cmd['step'], cmd['drone_index']) == (msgs['relative']['step'], index)
        for field, attr in CMD_FIELDS.items():
            errs[field] = max(errs[field], _err(cmd[field], getattr(out, attr)))
        n += 1
    return errs, n


def replay_controller(rec: Recording, flat: dict | None = None,
                      max_steps: int | None = None) -> tuple:
    """Feed the recorded /payload/state through the controller core as the node does."""
    from payload_common import conversions as cv
    from payload_common import so3
    from payload_controller import config as ctrl_config
    from payload_controller import payload_control as core
    from payload_controller.controller_node import to_measurement
    cfg, dt = ctrl_config.build(rec.flat if flat is None else flat)
    state = core.initial_state(cfg)
    errs = {**dict.fromkeys(SETPOINT_FIELDS, 0.0), 'ref_position': 0.0, 'ref_orientation': 0.0}
    n = 0
    for ns in rec.steps[:max_steps]:
        if ns not in rec.raw['/drone_1/link_setpoint']:
            break
        msg = rec.decoded('/payload/state', ns)
        state, out = core.step(cfg, state, to_measurement(msg), cv.ns_to_seconds(ns), dt)
        for i, link in enumerate(out.links, start=1):
            sp = rec.decoded(f'/drone_{i}/link_setpoint', ns)
            assert (sp['step'], sp['drone_index']) == (msg['step'], i)
            for field in SETPOINT_FIELDS:
                errs[field] = max(errs[field], _err(sp[field], getattr(link, field)))
        ref = rec.decoded('/payload/reference', ns)
        errs['ref_position'] = max(errs['ref_position'], _err(ref['position'], out.ref.pos_world))
        quat = so3.rot_to_quat(so3.euler_zyx_to_rot(out.ref.euler_des))
        errs['ref_orientation'] = max(errs['ref_orientation'], _err(ref['orientation'], quat))
        n += 1
    return errs, n


def test_reference_bag_is_small_and_self_describing():
    rec = load_reference()
    size = sum(p.stat().st_size for p in REFERENCE.iterdir())
    assert size < 5_000_000, f'bags/reference is {size / 1e6:.1f} MB: keep it under 5 MB'
    assert len(rec.steps) >= 300
    # params.yaml belongs to this bag: it agrees with the simulator's /sim/params.
    assert rec.sim_params, 'empty /sim/params'
    for name, value in rec.sim_params.items():
        if name in rec.flat:
            assert rec.flat[name] == value, f'{name}: params.yaml {rec.flat[name]!r}, ' \
                                            f'/sim/params {value!r}'
    # Every step has its stamps in order (no gap) on every replayed topic.
    steps = np.array(rec.steps)
    assert np.all(np.diff(steps) == steps[1] - steps[0])
    for topic in REPLAYED:
        if topic == '/clock':     # every sim.clock_period_steps steps (bags since 2cc3077)
            period = int(rec.flat.get('sim.clock_period_steps', 1))
            assert len(rec.raw[topic]) >= (len(rec.steps) - 1) // period, topic
            continue
        assert len(rec.raw[topic]) >= len(rec.steps) - 1, topic


@pytest.mark.parametrize('index', range(1, N_DRONES + 1))
def test_inprocess_replay_of_each_agent_equals_the_bag(index):
    rec = load_reference()
    t0 = time.perf_counter()
    errs, n = replay_agent(rec, index)
    wall = time.perf_counter() - t0
    print(f'agent {index}: {n} steps replayed in process in {wall:.2f} s; max errors {errs}')
    assert n >= len(rec.steps) - 1
    assert max(errs.values()) <= TOL, errs


def test_inprocess_replay_of_the_controller_equals_the_bag():
    rec = load_reference()
    t0 = time.perf_counter()
    errs, n = replay_controller(rec)
    wall = time.perf_counter() - t0
    print(f'controller: {n} steps replayed in process in {wall:.2f} s; max errors {errs}')
    assert n >= len(rec.steps) - 1
    assert max(errs.values()) <= TOL, errs


def test_inprocess_replay_detects_a_one_percent_gain_change():
    """k_q x 1.01 (agents) and k_p x 1.01 (controller): both replays differ by > 1e-6."""
    rec = load_reference()
    errs, _ = replay_agent(rec, 1, _perturbed(rec.flat, 'k_q', 1.01), max_steps=300)
    assert max(errs.values()) > PERTURBED, errs
    errs, _ = replay_controller(rec, _perturbed(rec.flat, 'k_p', 1.01), max_steps=300)
    assert max(errs.values()) > PERTURBED, errs


# --- replay over DDS -----------------------------------------------------------------------

class _Player:
    """Publishes recorded bytes with the graph's lockstep QoS and collects raw outputs."""

    def __init__(self, context, inputs: list, outputs: list):
        import importlib

        import rclpy
        from payload_common.ros.topics import qos_profile
        from payload_common.topics import LOCKSTEP
        from rclpy.executors import SingleThreadedExecutor
        self.node = rclpy.create_node('bag_player', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

        def cls(topic):
            pkg, _, name = _codec(topic).type_name.split('/')
            return getattr(importlib.import_module(f'{pkg}.msg'), name)
        qos = qos_profile(LOCKSTEP)
        self.pubs = {t: self.node.create_publisher(cls(t), t, qos) for t in inputs}
        self.got: dict = {t: {} for t in outputs}
        self.subs = [self.node.create_subscription(cls(t), t, lambda d, t=t: self._on(t, d),
                                                   qos, raw=True) for t in outputs]

    def _on(self, topic: str, data: bytes) -> None:
        self.got[topic].setdefault(wire.stamp_ns(_codec(topic).decode(data)), bytes(data))

    def spin_until(self, cond, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def wait_connected(self, timeout_s: float = 30.0) -> bool:
        """Until every publisher and subscription of the player is matched (the
        endpoints' own match counts, not the graph's: a graph count can run ahead)."""
        return self.spin_until(
            lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values())
            and all(s.get_publisher_count() > 0 for s in self.subs), timeout_s)

    def play(self, rec: Recording, n_steps: int, timeout_s: float = 10.0) -> int:
        """Lockstep: publish step k's inputs, wait for all of step k's outputs, go on."""
        played = 0
        for ns in rec.steps[:n_steps]:
            # /clock is sent every sim.clock_period_steps steps only; the others every step.
            if not all(ns in rec.raw[t] for t in self.pubs if t != '/clock') or \
                    not all(ns in rec.raw[t] for t in self.got):
                break
            # As the simulator does: a step whose outputs do not come is re-requested (the
            # nodes answer a repeated step from their cache), at most timeout_s long.
            deadline = time.monotonic() + timeout_s
            ok = False
            while not ok and time.monotonic() < deadline:
                for topic, pub in self.pubs.items():
                    if ns in rec.raw[topic]:
                        pub.publish(rec.raw[topic][ns])
                ok = self.spin_until(lambda: all(ns in g for g in self.got.values()), 1.0)
            assert ok, f'no output for step {ns * 1e-9:.3f} s within {timeout_s} s'
            played += 1
        return played


def _compare(rec: Recording, got: dict, fields: dict) -> dict:
    """Max |published - recorded| per topic and field, over the published steps."""
    errs = {}
    for topic, names in fields.items():
        for ns, data in got[topic].items():
            new, old = _codec(topic).decode(data), rec.decoded(topic, ns)
            for f in names:
                key = f'{topic}:{f}'
                errs[key] = max(errs.get(key, 0.0), _err(new[f], old[f]))
    return errs


def _replay_agent_dds(processes, context, index: int, n_steps: int, overrides=None) -> tuple:
    rec = load_reference()
    processes.start_node(f'drone_{index}', 'drone_agent', 'drone_agent_node', ros_args(
        [REFERENCE / 'params.yaml'],
        {'use_sim_time': True, 'drone_index': index, **(overrides or {})},
        namespace=f'/drone_{index}'))
    cmd = f'/drone_{index}/cmd'
    player = _Player(context, ['/clock', f'/drone_{index}/relative_measurement',
                               f'/drone_{index}/imu', f'/drone_{index}/radio'], [cmd])
    assert player.wait_connected(), processes.procs[-1].log_text()
    t0 = time.perf_counter()
    played = player.play(rec, n_steps)
    wall = time.perf_counter() - t0
    errs = _compare(rec, player.got, {cmd: list(CMD_FIELDS)})
    print(f'agent {index} over DDS: {played} steps in {wall:.2f} s '
          f'({wall / max(played, 1) * 1e3:.2f} ms per step); max error {max(errs.values()):.3g}')
    assert {wire.DRONE_COMMAND.decode(d)['step'] for d in player.got[cmd].values()} == \
        {rec.decoded('/payload/state', ns)['step'] for ns in rec.steps[:played]}
    return errs, played


def _replay_controller_dds(processes, context, n_steps: int, overrides=None) -> tuple:
    rec = load_reference()
    processes.start_node('payload_controller', 'payload_controller', 'payload_controller_node',
                         ros_args([REFERENCE / 'params.yaml'],
                                  {'use_sim_time': True, **(overrides or {})}))
    outputs = [f'/drone_{i}/radio' for i in range(1, N_DRONES + 1)]
    player = _Player(context, ['/clock', '/payload/state'], outputs + ['/payload/reference'])
    assert player.wait_connected(), processes.procs[-1].log_text()
    t0 = time.perf_counter()
    played = player.play(rec, n_steps)
    wall = time.perf_counter() - t0
    fields = {t: [*SETPOINT_FIELDS, 'seq', 'position', 'orientation'] for t in outputs}
    fields['/payload/reference'] = ['position', 'orientation']
    errs = _compare(rec, player.got, fields)
    print(f'controller over DDS: {played} steps in {wall:.2f} s '
          f'({wall / max(played, 1) * 1e3:.2f} ms per step); max error {max(errs.values()):.3g}')
    return errs, played


DDS_STEPS = None   # every step of the bag (about 1.2 ms per step)


@pytest.mark.graph
def test_dds_replay_into_a_live_agent_equals_the_bag(processes, rclpy_context):
    errs, played = _replay_agent_dds(processes, rclpy_context, 2, DDS_STEPS)
    assert played >= len(load_reference().steps[:DDS_STEPS]) - 1
    assert max(errs.values()) <= TOL, errs


@pytest.mark.graph
def test_dds_replay_into_a_live_controller_equals_the_bag(processes, rclpy_context):
    errs, played = _replay_controller_dds(processes, rclpy_context, DDS_STEPS)
    assert played >= len(load_reference().steps[:DDS_STEPS]) - 1
    assert max(errs.values()) <= TOL, errs


@pytest.mark.graph
def test_dds_replay_detects_a_one_percent_gain_change(processes, rclpy_context):
    """The same replays with ``-p gains.<controller>.k_q`` (agent) and ``k_p`` (controller)
    x 1.01 on the command line: the published outputs differ from the bag by > 1e-6."""
    rec = load_reference()
    name = f'gains.{rec.flat["controller"]}'
    errs, _ = _replay_agent_dds(processes, rclpy_context, 2, 200,
                                {f'{name}.k_q': rec.flat[f'{name}.k_q'] * 1.01})
    assert max(errs.values()) > PERTURBED, errs
    errs, _ = _replay_controller_dds(processes, rclpy_context, 200,
                                     {f'{name}.k_p': rec.flat[f'{name}.k_p'] * 1.01})
    assert max(errs.values()) > PERTURBED, errs
