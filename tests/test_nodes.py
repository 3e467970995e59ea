"""Each node alone: invalid parameters stop it with a clear message and a non-zero exit
code; non-finite or out-of-range input messages are rejected and counted, never used."""
import math
import subprocess
import time

import pytest

from payload_bringup.processes import resolve_executable, ros_args
from payload_common import wire

pytestmark = [pytest.mark.ros, pytest.mark.graph]


@pytest.mark.parametrize('package,exe,args,expected', [
    ('drone_agent', 'drone_agent_node', {'gains.tracking.k_q': -1.0},
     ["'gains.tracking.k_q'", '[0, inf]']),
    ('drone_agent', 'drone_agent_node', {'drone_index': 7}, ['drone_index', '[1, 4]']),
    ('payload_controller', 'payload_controller_node', {'formation.r_x': 9.0},
     ['r_x_des', 'Remark']),
    ('payload_controller', 'payload_controller_node', {'controller': 'fast'},
     ["'controller' must be one of"]),
    ('payload_sim', 'payload_sim_node', {'payload.mass': -5.0},
     ["'payload.mass'", '[1e-06, inf]']),
    ('payload_sim', 'payload_sim_node', {'drones.mass': [1.0, 1.0]},
     ["'drones.mass' must have 4 elements"]),
    ('payload_sim', 'payload_sim_node', {'sim.clock_period_steps': 0},
     ["'sim.clock_period_steps'", '[1, 10000]']),
    ('payload_bringup', 'recorder_node', {'bag_path': '/tmp/never_written_bag',
                                          'poll_period_s': 0.0},
     ['poll_period_s must be in (0, 10] s']),
])
def test_invalid_parameter_stops_the_node(node_env, package, exe, args, expected):
    proc = subprocess.run([str(resolve_executable(package, exe, node_env)),
                           *ros_args(overrides=args)], env=node_env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    text = proc.stdout + proc.stderr
    for piece in expected:
        assert piece in text, text


def _params_file(node_env):
    import pathlib
    return pathlib.Path(resolve_executable('payload_bringup', 'fly', node_env)).parents[2] / \
        'share' / 'payload_bringup' / 'config' / 'payload_transport.yaml'


@pytest.mark.parametrize('with_file', [False, True], ids=['no-file', 'params-file'])
@pytest.mark.parametrize('override,expected', [
    ('duration_s:=abc', ["'duration_s'", '[0, inf]', 'duration_s:=abc']),
    ('duration_s:=-3', ["'duration_s'", '[0, inf]']),
    ('payload.inertia_diag:=[1.0, -1.0, 1.0]', ["'payload.inertia_diag'", '[1e-09, inf]']),
])
def test_bad_command_line_override_stops_the_node_with_or_without_a_file(
        node_env, with_file, override, expected):
    """ROS-way parameters (issue 13, item 6): rcl merges ``-p`` into the file's value and
    drops an override of another type; the node checks the command line itself."""
    files = ['--params-file', str(_params_file(node_env))] if with_file else []
    proc = subprocess.run([str(resolve_executable('payload_sim', 'payload_sim_node', node_env)),
                           '--ros-args', *files, '-p', override], env=node_env,
                          capture_output=True, text=True, timeout=60)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 2, text
    for piece in expected:
        assert piece in text, text


@pytest.mark.parametrize('with_file', [False, True], ids=['no-file', 'params-file'])
def test_integer_for_a_float_parameter_starts_the_node(node_env, processes, with_file):
    """``-p duration_s:=20`` (an integer, as ROS users type it) is accepted: the simulator
    comes up and waits at its start gate (it would exit 2 within a second otherwise)."""
    files = [_params_file(node_env)] if with_file else []
    proc = processes.start_node('payload_sim', 'payload_sim', 'payload_sim_node',
                                ['--ros-args', *[a for f in files for a in
                                                 ('--params-file', str(f))],
                                 '-p', 'duration_s:=20', '-p', 'payload.inertia_diag:=[1, 1, 1]'])
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and 'start gate closed' not in proc.log_text():
        assert proc.popen.poll() is None, proc.log_text()
        time.sleep(0.2)
    assert 'start gate closed' in proc.log_text(), proc.log_text()


@pytest.mark.parametrize('value', ['fifo', 'fifo:0', 'fifo:100', 'rr:10', 'fifo:x'])
def test_invalid_scheduling_policy_stops_the_node(node_env, value):
    env = {**node_env, 'PAYLOAD_SCHED_POLICY': value}
    proc = subprocess.run([str(resolve_executable('drone_agent', 'drone_agent_node', env))],
                          env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert 'PAYLOAD_SCHED_POLICY' in proc.stdout + proc.stderr


def _fifo_permitted() -> bool:
    import os
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except (AttributeError, PermissionError):
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


@pytest.mark.parametrize('value,policy', [('batch', 'SCHED_BATCH'), ('other', 'SCHED_OTHER'),
                                          ('', 'SCHED_OTHER'), ('fifo:7', 'SCHED_FIFO')])
def test_scheduling_policy_reaches_the_threads_rclpy_starts(node_env, value, policy):
    """ros.node_runtime applies PAYLOAD_SCHED_POLICY before rclpy.init, so the DDS threads
    inherit it (every thread of the process is checked; ``fifo:N`` also the priority)."""
    import os
    import sys
    if policy == 'SCHED_FIFO' and not _fifo_permitted():
        pytest.skip('SCHED_FIFO is not permitted to this user')
    code = ('import os, rclpy\n'
            'from payload_common.ros.node_runtime import apply_sched_policy, SCHED_POLICY_ENV\n'
            'apply_sched_policy(os.environ.get(SCHED_POLICY_ENV))\n'
            'rclpy.init(); node = rclpy.create_node("policy_probe")\n'
            'tids = [int(t) for t in os.listdir("/proc/self/task")]\n'
            'print(len(tids), sorted({os.sched_getscheduler(t) for t in tids}),\n'
            '      sorted({os.sched_getparam(t).sched_priority for t in tids}))\n'
            'node.destroy_node(); rclpy.shutdown()\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          env={**node_env, 'PAYLOAD_SCHED_POLICY': value}, timeout=60)
    assert proc.returncode == 0, proc.stderr
    n_threads, rest = proc.stdout.split(maxsplit=1)
    assert int(n_threads) > 3  # rclpy and Fast DDS threads exist
    prio = value.partition(':')[2] or '0'
    assert rest.strip() == f'{[getattr(os, policy)]} {[int(prio)]}', proc.stdout


class _Probe:
    """A test node: raw publishers and a subscription that collects raw messages."""

    def __init__(self, context):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        self.node = rclpy.create_node('probe', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.got = {}

    def pub(self, cls, topic):
        from payload_common.ros.topics import qos_profile
        from payload_common.topics import LOCKSTEP
        return self.node.create_publisher(cls, topic, qos_profile(LOCKSTEP))

    def sub(self, cls, topic, raw=True):
        from payload_common.ros.topics import qos_profile
        from payload_common.topics import LOCKSTEP
        self.got[topic] = []
        self.node.create_subscription(cls, topic, self.got[topic].append,
                                      qos_profile(LOCKSTEP), raw=raw)

    def spin(self, seconds, until=None):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            if until is not None and until():
                return True
        return False

    def wait_matched(self, pubs, timeout=20.0):
        return self.spin(timeout, lambda: all(p.get_subscription_count() > 0 for p in pubs))


def _stamp(k):
    return wire.stamp_fields(k * 5_000_000)


def _agent_inputs(k, nan_field=None):
    """Valid inputs of drone 1 at step k (hover geometry); optionally one NaN field."""
    h = 0.25
    c = math.sqrt(1 - h * h)
    s = _stamp(k)
    state = {**s, 'frame_id': 'world_ned', 'step': k, 'position': (0.0, 4.2, -0.5),
             'orientation': (0.0, 0.0, 0.0, 1.0)}
    rel = {**s, 'frame_id': 'world_ned', 'step': k, 'drone_index': 1,
           'relative_position_world': (1.0 + 2 * h, 0.0, -2 * c)}
    imu = {**s, 'frame_id': 'drone_1/base_link_frd', 'orientation': (0.0, 0.0, 0.0, 1.0)}
    radio = {**state, 'seq': k, 'drone_index': 1, 'q_des_world': (-h, 0.0, c),
             'force_des': 12.0}
    if nan_field == 'relative':
        rel['relative_acceleration_world'] = (math.nan, 0.0, 0.0)
    if nan_field == 'setpoint':
        radio['force_des'] = math.inf
    if nan_field == 'negative_force':
        radio['force_des'] = -3.0
    return rel, imu, radio


def test_agent_rejects_bad_inputs_and_keeps_flying(processes, rclpy_context):
    from payload_msgs.msg import DroneCommand, PayloadRadio, RejectCount
    from payload_msgs.msg import RelativeMeasurement
    from sensor_msgs.msg import Imu
    processes.start_node('drone_1', 'drone_agent', 'drone_agent_node', ros_args(
        overrides={'drone_index': 1}, namespace='/drone_1'))
    probe = _Probe(rclpy_context)
    pubs = [probe.pub(RelativeMeasurement, '/drone_1/relative_measurement'),
            probe.pub(Imu, '/drone_1/imu'), probe.pub(PayloadRadio, '/drone_1/radio')]
    codecs = [wire.RELATIVE_MEASUREMENT, wire.IMU, wire.PAYLOAD_RADIO]
    probe.sub(DroneCommand, '/drone_1/cmd')
    probe.sub(RejectCount, '/drone_1/drone_agent/rejected', raw=False)
    assert probe.wait_matched(pubs), processes.procs[0].log_text()
    probe.spin(1.0)
    for k, bad in enumerate(['relative', 'setpoint', 'negative_force', None]):
        for pub, codec, values in zip(pubs, codecs, _agent_inputs(k, bad)):
            pub.publish(codec.encode(values))
        probe.spin(3.0, lambda: len(probe.got['/drone_1/drone_agent/rejected'])
                   + len(probe.got['/drone_1/cmd']) > k)
    rejected = probe.got['/drone_1/drone_agent/rejected']
    assert [r.rejected_messages for r in rejected] == [1, 2, 3]
    assert 'must be finite' in rejected[0].last_reason
    assert 'force_des' in rejected[2].last_reason
    cmds = [wire.DRONE_COMMAND.decode(c) for c in probe.got['/drone_1/cmd']]
    assert [c['step'] for c in cmds] == [3]  # only the valid step produced a command
    assert math.isfinite(cmds[0]['thrust']) and all(map(math.isfinite, cmds[0]['torque_body']))


def test_controller_rejects_non_finite_state(processes, rclpy_context):
    from payload_msgs.msg import PayloadRadio, PayloadState, RejectCount
    processes.start_node('ctrl', 'payload_controller', 'payload_controller_node', ros_args())
    probe = _Probe(rclpy_context)
    pub = probe.pub(PayloadState, '/payload/state')
    probe.sub(PayloadRadio, '/drone_2/radio')
    probe.sub(RejectCount, '/payload_controller/rejected', raw=False)
    assert probe.wait_matched([pub]), processes.procs[0].log_text()
    probe.spin(1.0)
    good = {**_stamp(1), 'frame_id': 'world_ned', 'step': 1, 'position': (0.0, 4.2, -0.5),
            'orientation': (0.0, 0.0, 0.0, 1.0)}
    bad = {**good, **_stamp(0), 'step': 0, 'velocity_world': (0.0, math.nan, 0.0)}
    unnormalised = {**good, **_stamp(2), 'step': 2, 'orientation': (0.0, 0.0, 0.0, 2.0)}
    for values in (bad, good, unnormalised):
        pub.publish(wire.PAYLOAD_STATE.encode(values))
    probe.spin(5.0, lambda: len(probe.got['/payload_controller/rejected']) >= 2
               and probe.got['/drone_2/radio'])
    rejected = probe.got['/payload_controller/rejected']
    assert [r.rejected_messages for r in rejected] == [1, 2]
    assert 'unit quaternion' in rejected[1].last_reason
    radios = [wire.PAYLOAD_RADIO.decode(m) for m in probe.got['/drone_2/radio']]
    assert [r['step'] for r in radios] == [1]
    assert [r['seq'] for r in radios] == [0] and radios[0]['position'] == good['position']


def test_simulator_never_integrates_a_non_finite_command(processes, rclpy_context):
    from payload_msgs.msg import DroneCommand, RejectCount
    processes.start_node('sim', 'payload_sim', 'payload_sim_node', ros_args())
    probe = _Probe(rclpy_context)
    pub = probe.pub(DroneCommand, '/drone_1/cmd')
    probe.sub(RejectCount, '/payload_sim/rejected', raw=False)
    assert probe.wait_matched([pub]), processes.procs[0].log_text()
    probe.spin(1.0)
    cmd = {**_stamp(0), 'frame_id': 'drone_1/base_link_frd', 'drone_index': 1,
           'thrust': math.nan, 'torque_body': (0.0, 0.0, 0.0)}
    pub.publish(wire.DRONE_COMMAND.encode(cmd))
    pub.publish(wire.DRONE_COMMAND.encode({**cmd, 'thrust': 20.0, 'drone_index': 2}))
    probe.spin(5.0, lambda: len(probe.got['/payload_sim/rejected']) >= 2)
    rejected = probe.got['/payload_sim/rejected']
    assert [r.rejected_messages for r in rejected] == [1, 2]
    assert 'thrust must be a finite float' in rejected[0].last_reason
    assert 'drone_index 2' in rejected[1].last_reason


def test_fifo_not_permitted_falls_back_to_the_default_policy(monkeypatch):
    """Without the privilege (EPERM) ``fifo:N`` leaves every thread at SCHED_OTHER and says
    so by its return value (the node logs a warning and flies on)."""
    import os
    from payload_common.ros import node_runtime
    calls = []

    def fake(tid, policy, param):
        if policy == os.SCHED_FIFO:
            raise PermissionError(1, 'Operation not permitted')
        calls.append((tid, policy, param.sched_priority))
    monkeypatch.setattr(os, 'sched_setscheduler', fake)
    assert node_runtime.apply_sched_policy('fifo:20') == 'other'
    assert calls and {(p, prio) for _t, p, prio in calls} == {(os.SCHED_OTHER, 0)}
    monkeypatch.undo()
    assert node_runtime.parse_sched_policy(' FIFO:99 ') == ('fifo', 99)
    assert node_runtime.parse_sched_policy(None) == ('other', 0)


def test_main_thread_policy_leaves_the_dds_threads_theirs(node_env):
    """PAYLOAD_SCHED_MAIN_THREAD (the recorder in real time): the main thread alone changes
    once the node exists; the DDS threads keep PAYLOAD_SCHED_POLICY."""
    import sys
    if not _fifo_permitted():
        pytest.skip('SCHED_FIFO is not permitted to this user')
    code = ('import os, threading, rclpy\n'
            'from payload_common.ros import node_runtime as nr\n'
            'nr.apply_sched_policy("fifo:25")\n'
            'rclpy.init(); node = rclpy.create_node("policy_probe")\n'
            'print(nr.apply_main_thread_policy("fifo:10"))\n'
            'main = threading.get_native_id()\n'
            'tids = [int(t) for t in os.listdir("/proc/self/task")]\n'
            'print(os.sched_getparam(main).sched_priority,\n'
            '      sorted({os.sched_getparam(t).sched_priority for t in tids if t != main}))\n'
            'node.destroy_node(); rclpy.shutdown()\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          env=node_env, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split('\n')[:2] == ['fifo:10', '10 [25]'], proc.stdout
