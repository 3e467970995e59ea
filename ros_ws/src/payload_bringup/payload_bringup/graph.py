"""Start the whole graph as separate processes, fly it in lockstep sim time, record a bag.

Processes (each a console script resolved as ``ros2 run`` does, all on one loopback DDS
domain): ``recorder_node``, ``payload_controller_node``, four ``drone_agent_node`` in the
namespaces ``/drone_1`` .. ``/drone_4``, and ``payload_sim_node`` last (it starts stepping
when every lockstep topic has its publishers and subscribers). This process watches the
graph with a small rclpy node: a progress bar from ``/sim/status``, the processes' health,
and the end of the run. Every process is ended by PID at the end, on failure and on Ctrl-C.
"""
from __future__ import annotations

import functools
import os
import pathlib
import signal
import sys
import threading
import time

import yaml

from payload_bringup import processes, supervise
from payload_bringup.processes import preload_nodes, ProcessGroup, ros_args, ros_env
from payload_bringup.progress import SimProgress
from payload_common import params
from payload_common import topics

N_DRONES = topics.N_DRONES
EXIT_OK, EXIT_FLIGHT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
# Scheduling of the nodes in real time (payload_common.ros.node_runtime; measured in
# docs/realtime.md, Scheduling): SCHED_FIFO, the simulator (the world: its ticks must come
# on time) above the vehicles' computers (the controller and the agents: a control step is
# not preempted by another node's); the recorder's DDS threads between the two (each sample
# taken before the writer's KEEP_LAST 2 history drops it; at the default policy the bag
# lost 30-100 ms of every topic when the vehicles took both cores), its main thread below
# the vehicles. The harness (monitor, standbys, fault scheduler) at the default policy.
# Lockstep: SCHED_BATCH for every node. PAYLOAD_SCHED_POLICY in the caller's environment
# replaces both for every node.
REALTIME_SCHED = {'payload_sim': {'PAYLOAD_SCHED_POLICY': 'fifo:30'},
                  'recorder': {'PAYLOAD_SCHED_POLICY': 'fifo:25',
                               'PAYLOAD_SCHED_MAIN_THREAD': 'fifo:10'},
                  **{name: {'PAYLOAD_SCHED_POLICY': 'fifo:20'} for name in
                     ['payload_controller', *(f'drone_{i}' for i in range(1, N_DRONES + 1))]}}
LOCKSTEP_SCHED = 'batch'


def contract_topics() -> list:
    """``name:type`` of every recorded topic of the graph (payload_common.topics; the
    recorder subscribes to all at start)."""
    return [t.entry for t in topics.contract()]


def write_params_file(flat: dict, path: pathlib.Path) -> pathlib.Path:
    """One ROS 2 parameter file (``/**``) with every resolved value, nested by dots."""
    path.write_text(params.params_file_text(flat))
    return path


def pick_domain_id() -> int:
    """``ROS_DOMAIN_ID`` if set (an integer in [0, 101], else ValueError), else one from the
    process id."""
    env = os.environ.get('ROS_DOMAIN_ID')
    if env:
        return processes.domain_id(env)
    return os.getpid() % 90 + 10


def start_graph(group: ProcessGroup, params_file: pathlib.Path, bag: pathlib.Path | None,
                extra_args: dict | None = None, recorder: bool = True,
                observers: int = 0, timing: str = 'lockstep', fork: bool = False) -> None:
    """Start recorder (optional), controller, four agents and the simulator (``fork``: as
    forks of this process, which imports the nodes' modules first; processes.FORKABLE).

    ``observers``: recorders the caller starts itself. Every lockstep node waits before step
    0 until each of its recorded publishers has matched the recorders too
    (``sim.wait_extra_subscribers``, the partners' ``wait_extra_subscribers``).
    """
    extra_args = extra_args or {}
    if fork:
        preload_nodes()
    # (a group's start_node without the keyword when not forking: stand-ins, older callers)
    start_node = functools.partial(group.start_node, fork=True) if fork else group.start_node
    recorders = (1 if recorder and bag is not None else 0) + int(observers)
    sim_time = {'use_sim_time': True}
    partner = {**sim_time, 'wait_extra_subscribers': recorders}
    if recorder and bag is not None:
        start_node('recorder', 'payload_bringup', 'recorder_node', ros_args(
            overrides={**sim_time, 'bag_path': str(bag), 'topics': contract_topics(),
                       'timing': timing}))
    start_node('payload_controller', 'payload_controller', 'payload_controller_node',
               ros_args([params_file], partner))
    for i in range(1, N_DRONES + 1):
        start_node(f'drone_{i}', 'drone_agent', 'drone_agent_node', ros_args(
            [params_file], {**partner, 'drone_index': i}, namespace=topics.drone_namespace(i)))
    start_node('payload_sim', 'payload_sim', 'payload_sim_node', ros_args(
        [params_file], {'sim.wait_extra_subscribers': recorders,
                        **extra_args.get('sim', {})}))


def fly(flat: dict, files, overrides, bag: pathlib.Path, progress: bool = True,
        log_dir: pathlib.Path | None = None, hosts=None, kills=(),
        max_respawns: int = supervise.DEFAULT_RESPAWNS, fork_nodes: bool = False) -> int:
    """Run the graph until the simulator finishes; return an exit code (module doc).

    ``fork_nodes``: start the nodes as forks of this process (one import for all,
    payload_bringup.processes; one host only). Only for a process that has never
    initialised rclpy: ``./fly`` passes :func:`payload_bringup.processes.fork_allowed`.

    ``hosts`` (a :class:`payload_bringup.hosts.HostsRun`, or None for one host) puts every
    process and this monitor on the host of its own (network namespaces). ``kills``:
    ``[(agent index, sim time [s])]`` to SIGKILL (``--kill``); in real time a dead node is
    respawned up to ``max_respawns`` times (payload_bringup.supervise).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from payload_common.ros import node_runtime
    from payload_common.ros.topics import subscription

    run_dir = pathlib.Path(str(bag) + '_run')
    run_dir.mkdir(parents=True, exist_ok=True)
    params_file = write_params_file(flat, run_dir / 'params.yaml')
    domain = pick_domain_id()
    env = ros_env(domain, log_dir or run_dir / 'ros_log')
    # SCHED_BATCH for every node (payload_common.ros.node_runtime): fewer context switches per
    # lockstep step; PAYLOAD_SCHED_POLICY=other in the caller's environment turns it off.
    realtime = flat['timing'] == 'realtime'
    sched_by_name = {}
    if 'PAYLOAD_SCHED_POLICY' not in env:
        if realtime:
            sched_by_name = REALTIME_SCHED
        else:
            env['PAYLOAD_SCHED_POLICY'] = LOCKSTEP_SCHED
    sup = supervise.Supervisor(respawn=realtime, max_respawns=max_respawns, kills=list(kills))
    group = ProcessGroup(env=env, log_dir=run_dir / 'logs', env_by_name=sched_by_name)
    if hosts is not None:
        group.env, group.wrap = hosts.node_env(env), hosts.wrap
        hosts.enter_monitor()
    fork = fork_nodes and hosts is None
    print(f'fly: graph on ROS_DOMAIN_ID={domain} '
          f'({"separate hosts" if hosts else "loopback"}{"; nodes forked" if fork else ""}), '
          f'bag {bag}, logs {run_dir}', file=sys.stderr)
    # Ctrl-C must stop the flight (exit 130) also when this process started with SIGINT
    # ignored (a background job of a non-interactive shell: `./fly ... &` in a script, a CI
    # step). Neither Python nor rclpy then installs a handler that reaches this private
    # context, and the SIGINT did nothing (tests/test_graph.py hung, the graph flew on).
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)
    status = {'msg': None}
    context = node = None

    def monitor():   # this process's own rclpy: after the forks (processes.fork_allowed)
        nonlocal context, node
        context = rclpy.context.Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node('fly_monitor', context=context)
        subscription(node, topics.SIM_STATUS, lambda m: status.update(msg=m))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        return executor

    executor = None if fork else monitor()
    bar = SimProgress(float(flat['duration_s']), progress)
    code, reason = EXIT_OK, ''
    first = None
    try:
        # The outage scheduler follows sim time on /clock: the simulator waits for it too.
        observers = hosts.observers() if hosts is not None else 0
        start_graph(group, params_file, bag, timing=flat['timing'], extra_args={
            'sim': {'sim.wait_observers': observers}} if observers else None, fork=fork)
        executor = executor or monitor()
        if hosts is not None:
            hosts.start_extra(group, run_dir, 1.0 / flat['sim.realtime_factor'] if realtime
                              else 1.0)
        if realtime and max_respawns > 0:   # warm standbys (payload_common.ros.standby)
            for p in list(group.procs):
                if p.name not in supervise.NOT_RESPAWNED:
                    group.start_standby(p)
        (run_dir / 'pids.yaml').write_text(yaml.safe_dump(
            {**{p.name: p.pid for p in group.procs},
             **{f'{n}.standby': p.pid for n, p in group.standbys.items()}}))
        recorder = group.procs[0]
        poll_s = 0.02 if realtime else 0.1   # real time: a dead node is seen within 20 ms
        while True:
            executor.spin_once(timeout_sec=poll_s)
            msg = status['msg']
            if msg is not None:
                t_sim = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                if first is None:  # rates are measured from the first status seen
                    first = (time.monotonic(), t_sim, msg.step)
                    cpu0 = group.cpu_seconds()
                    bar.start = first[0]
                bar.update(t_sim)
                if msg.finished:
                    cpu = group.cpu_seconds()
                    per_step = {k: round((v - cpu0[k]) / max(msg.step - first[2], 1) * 1e3, 3)
                                for k, v in cpu.items() if v is not None and cpu0.get(k)}
                    wall = time.monotonic() - first[0]
                    rtt = ('each node\'s timing in the report (real time)' if realtime else
                           f'step round trip (measurements -> four commands) median '
                           f'{msg.step_latency_median_ms:.2f} ms, '
                           f'p99 {msg.step_latency_p99_ms:.2f} ms')
                    print(f'fly: graph flew {t_sim - first[1]:.2f} s of sim time in '
                          f'{wall:.2f} s wall ({(t_sim - first[1]) / max(wall, 1e-9):.2f}x '
                          f'real time, {msg.step} steps); {rtt}', file=sys.stderr)
                    summary = {'sim_s': t_sim - first[1], 'wall_s': wall, 'steps': msg.step,
                               'latency_median_ms': msg.step_latency_median_ms,
                               'latency_p99_ms': msg.step_latency_p99_ms,
                               'cpu_ms_per_step': per_step}
                    (run_dir / 'summary.yaml').write_text(yaml.safe_dump(summary))
                    if msg.reason != 'duration reached':
                        code, reason = EXIT_FLIGHT_FAILED, f'simulator: {msg.reason}'
                    break
                for name in sup.due_kills(t_sim):
                    proc = group.get(name)
                    print(f'fly: --kill: SIGKILL to {name} (pid {proc.pid}) at t = '
                          f'{t_sim:.2f} s sim', file=sys.stderr)
                    os.kill(proc.pid, signal.SIGKILL)
            dead = [p for p in group.procs if p.popen.poll() is not None]
            restart = [sup.on_death(p.name, p.popen.returncode) + (p,) for p in dead]
            for ok, text, p in restart:
                print(f'fly: {text} (log {p.log_path})', file=sys.stderr)
                if ok:
                    new = group.respawn(p)
                    print(f'fly: {p.name} restarted as pid {new.pid}', file=sys.stderr)
                    if sup.respawns < sup.max_respawns:
                        group.start_standby(new)
            dead = [p for ok, _text, p in restart if not ok]
            if dead:
                p = dead[0]
                code = EXIT_FLIGHT_FAILED
                reason = f'{p.name} exited with code {p.popen.returncode} (log {p.log_path})'
                # Let the simulator report the missing commands before stopping.
                deadline = time.monotonic() + 10.0
                while time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=0.1)
                    msg = status['msg']
                    if msg is not None and msg.finished:
                        reason += f'; simulator: {msg.reason}'
                        break
                break
        bar.close()
        # The recorder ends by itself shortly after the finish (all messages drained).
        if recorder.popen.poll() is None:
            try:
                recorder.popen.wait(15.0)
            except Exception:  # noqa: BLE001 - any failure here falls back to stop_all
                pass
    except (KeyboardInterrupt, ExternalShutdownException):
        bar.close()
        code, reason = EXIT_INTERRUPTED, 'interrupted (Ctrl-C)'
    finally:
        exit_codes = group.stop_all(timeout_s=10.0, last=('recorder',))
        if node is not None:
            node.destroy_node()
        if context is not None:
            node_runtime.shutdown(context)
        if hosts is not None:
            hosts.leave_monitor()
    bad = {k: v for k, v in exit_codes.items() if v not in (0, None)}
    # A node that had to be killed at the end (it did not stop on SIGINT within the
    # timeout: negative code) does not undo a flight that finished: warn. A node that
    # failed by itself (positive code) does.
    killed = {k: v for k, v in bad.items() if v < 0}
    if killed:
        print(f'fly: warning: did not stop on SIGINT and were killed: {killed}',
              file=sys.stderr)
    failed = {k: v for k, v in bad.items() if v > 0}
    if code == EXIT_OK and failed:
        code, reason = EXIT_FLIGHT_FAILED, f'processes exited with errors: {failed}'
    if reason:
        print(f'fly: {reason}', file=sys.stderr)
    return code
