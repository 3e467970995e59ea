"""The distributed graph: separate node processes over loopback DDS, lockstep sim time.

Each test runs on its own ROS_DOMAIN_ID (conftest) and ends every process it starts.
"""
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from payload_bringup import analyze, fly, graph, inprocess, metrics
from payload_common import params

pytestmark = [pytest.mark.ros, pytest.mark.graph]
ROOT = pathlib.Path(__file__).resolve().parents[1]


def _flat(**over):
    return params.load_files([fly.default_params_file()], over)


def test_lockstep_flight_matches_inprocess_and_meets_metrics(ros_domain_id, tmp_path):
    """13 s of the paper scenario (tracking) through the graph: the recorded ground truth
    equals the in-process run with the same seed and parameters to 1e-9, and satisfies the
    flight-core bounds for its length (t >= 10 s, as tests/test_closed_loop.py)."""
    flat = _flat(duration_s=13.0, controller='tracking', seed=3)
    bag = tmp_path / 'bag'
    assert graph.fly(flat, [], {}, bag, progress=False) == 0
    series, info = analyze.load_series(bag)
    log = inprocess.run(flat)
    assert log.failure == ''
    assert info['n_steps'] == log.steps == 2601
    np.testing.assert_allclose(series.t, log.t, rtol=0, atol=1e-12)
    for name, ref in (('pos_world', log.pos), ('att_payload', log.quat),
                      ('pos_drone_world', log.drone_pos), ('pos_ref_world', log.ref_pos),
                      ('thrust', log.thrust), ('torque_body', log.torque_body),
                      ('q1_est_world', log.q_hat[:, 0])):
        got = getattr(series, name)
        err = float(np.max(np.abs(got - ref)))
        assert err <= 1e-9, f'{name}: graph and in-process differ by {err:.3g}'
    m = metrics.compute_metrics(series, r_x=flat['formation.r_x'], r_y=flat['formation.r_y'],
                                t_from=10.0)
    assert m.pos_err_max <= 0.06
    assert max(m.euler_max_abs) <= 0.02
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.05
    assert m.q1_err_rms <= 1e-3
    # A healthy flight re-requests no step (a lost step 0 was the flake of
    # docs/test_flakes.md, cause 1: the start gate must wait for the partners' handshake).
    assert info['status']['command_timeouts'] == 0, info['status']
    # /clock every sim.clock_period_steps steps and at the last step.
    period, n = flat['sim.clock_period_steps'], info['n_steps'] - 1
    assert period > 1 and info['topics']['/clock'] == n // period + 1 + (n % period != 0)
    # /tf and /viz/scene every viz.period_steps, equal to the ground truth to 1e-9
    from test_scene_bags import check_scene_bag
    check_scene_bag(bag, log, flat)
    # Every contract topic is in the bag, /tf_static and /sim/params once.
    for topic in ('/sim/payload/odom', '/payload/reference', '/clock', '/tf_static',
                  '/sim/params', '/sim/status', *(f'/sim/drone_{i}/odom' for i in range(1, 5))):
        assert info['topics'].get(topic, 0) >= 1, topic


def test_diverged_flight_stops_both_modes_alike(ros_domain_id, tmp_path, capfd):
    """The literal eq. (2) projection diverges within 4 s (tests/test_closed_loop.py): the
    lockstep server stops the in-process run and the graph at the same step, with the same
    reason and exit code 1, and the graph's bag holds the same flight up to there. Ideal
    actuators, as the paper regression flights there (with the rotor model the controller's
    force blows up first, a different failure path)."""
    flat = _flat(duration_s=4.0, controller='paper', seed=3,
                 **{'gains.paper.u_par_mode': 'projected', 'actuators.enabled': False})
    log = inprocess.run(flat)
    assert log.failure.startswith('diverged at step '), log.failure
    assert 100 < log.steps < 800
    assert inprocess.fly(flat, tmp_path / 'inprocess_bag', progress=False) == 1
    capfd.readouterr()
    bag = tmp_path / 'bag'
    assert graph.fly(flat, [], {}, bag, progress=False) == 1
    err = capfd.readouterr().err
    assert f'simulator: {log.failure}' in err, err
    series, info = analyze.load_series(bag)
    assert info['n_steps'] == log.steps
    err = float(np.max(np.abs(series.pos_world - log.pos)))
    assert err <= 1e-9, f'graph and in-process differ by {err:.3g}'


def _equal_to_inprocess(bag, flat: dict, steps: int, what: str) -> None:
    """The bag's ground truth and commands equal the in-process flight of ``flat`` to 1e-9,
    ``steps`` steps, no command timeout."""
    series, info = analyze.load_series(bag)
    log = inprocess.run(flat)
    assert log.failure == ''
    assert info['n_steps'] == log.steps == steps
    for name, ref in (('pos_world', log.pos), ('pos_drone_world', log.drone_pos),
                      ('thrust', log.thrust), ('torque_body', log.torque_body),
                      ('q1_est_world', log.q_hat[:, 0])):
        err = float(np.max(np.abs(getattr(series, name) - ref)))
        assert err <= 1e-9, f'{name}: {what} and in-process differ by {err:.3g}'
    assert info['status']['command_timeouts'] == 0, info['status']


def test_fly_command_forks_its_nodes_and_matches_inprocess(ros_domain_id, tmp_path):
    """The ./fly command starts the nodes as forks of itself (processes.FORKABLE: one import
    for seven processes); the graph flies as with executables: the recorded ground truth
    equals the in-process run to 1e-9."""
    flat = _flat(duration_s=3.0, controller='tracking', seed=3)
    bag = tmp_path / 'bag'
    proc = subprocess.run([sys.executable, '-m', 'payload_bringup.fly', '--duration', '3',
                           '--controller', 'tracking', '--seed', '3', '--bag', str(bag),
                           '--no-figures', '--quiet'], env=dict(os.environ),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert 'nodes forked' in proc.stderr
    _equal_to_inprocess(bag, flat, 601, 'forked graph')


# ./fly started with SIGINT ignored, as a background job of a non-interactive shell starts
# it (the disposition survives exec): Ctrl-C must still stop it.
_SIGINT_IGNORED = ('import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); '
                   'os.execv(sys.executable, [sys.executable, *sys.argv[1:]])')


def _fly_cli(tmp_path, *args, sigint_ignored=False) -> subprocess.Popen:
    env = dict(os.environ)
    wrap = [sys.executable, '-c', _SIGINT_IGNORED] if sigint_ignored else [sys.executable]
    return subprocess.Popen([*wrap, '-m', 'payload_bringup.fly', *args,
                             '--bag', str(tmp_path / 'bag'), '--no-figures', '--quiet'],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)


def _wait_for(path: pathlib.Path, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not path.exists():
        assert time.monotonic() < deadline, f'{path} did not appear'
        time.sleep(0.2)


def _wait_for_flight(bag: pathlib.Path, timeout_s: float, min_bytes: int = 1_000_000) -> None:
    """Until the recorder has flushed about 1 s of flight (~1 MB) to the bag."""
    deadline = time.monotonic() + timeout_s
    while sum(p.stat().st_size for p in bag.glob('*.mcap')) < min_bytes:
        assert time.monotonic() < deadline, f'{bag} did not grow'
        time.sleep(0.2)


def _interrupt_flight(tmp_path, pick, sig, fly_args=(), sigint_ignored=False):
    """Start ./fly (60 s), wait for about 1 s of recorded flight, send ``sig`` to the PID
    that ``pick(pids, fly_pid)`` returns; return (exit code, output, PIDs of the graph)."""
    proc = _fly_cli(tmp_path, '--duration', '60', *fly_args, sigint_ignored=sigint_ignored)
    pids = {}
    try:
        pids_file = tmp_path / 'bag_run' / 'pids.yaml'
        _wait_for(pids_file, 60)
        pids = yaml.safe_load(pids_file.read_text())
        _wait_for(tmp_path / 'bag', 60)
        _wait_for_flight(tmp_path / 'bag', 60)
        os.kill(pick(pids, proc.pid), sig)
        out, _ = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            # The graph's nodes run in sessions of their own: end them too, or a failed
            # test leaves a graph flying (and loading the machine) forever. Only PIDs whose
            # command line still names this test's folder (a PID can be reused).
            for pid in pids.values():
                try:
                    if str(tmp_path) in pathlib.Path(f'/proc/{pid}/cmdline').read_text():
                        os.kill(pid, signal.SIGKILL)
                except (OSError, ProcessLookupError):
                    pass
    return proc.returncode, out, pids


def _assert_all_ended(pids: dict) -> None:
    for pid in pids.values():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_killed_agent_is_reported_and_bag_stays_readable(ros_domain_id, tmp_path):
    """SIGKILL drone 3 mid-run: the simulator reports its missing commands, ./fly exits
    non-zero with that reason, and the bag is closed and readable."""
    code, out, pids = _interrupt_flight(
        tmp_path, lambda pids, _fly: pids['drone_3'], signal.SIGKILL,
        ('--set', 'sim.command_timeout_s=1.0', '--set', 'sim.max_timeouts=2'))
    assert code == 1, out
    assert 'drone_3 exited with code -9' in out, out
    assert 'no command from drone(s) [3]' in out, out
    series, info = analyze.load_series(tmp_path / 'bag')
    assert info['reader'] == 'rosbag2'  # closed properly (metadata.yaml written)
    assert series.t[-1] > 0.3
    assert info['status']['finished'] and 'drone(s) [3]' in info['status']['reason']
    _assert_all_ended(pids)


def test_sigint_closes_the_bag(ros_domain_id, tmp_path):
    """Ctrl-C on ./fly: every process ends, the bag is complete and readable, exit 130;
    also when ./fly started with SIGINT ignored (a background job of a script or CI step:
    the SIGINT used to do nothing, the test timed out and the graph flew on)."""
    code, out, pids = _interrupt_flight(tmp_path, lambda _pids, fly_pid: fly_pid,
                                        signal.SIGINT, sigint_ignored=True)
    assert code == 130, out
    series, info = analyze.load_series(tmp_path / 'bag')
    assert info['reader'] == 'rosbag2'
    assert series.t[-1] > 0.3
    _assert_all_ended(pids)


def test_baseline_flies_through_the_graph_as_in_process(ros_domain_id, tmp_path):
    """``controller: baseline`` selects the model-based law in the controller and agent
    nodes (same nodes, same topics): 3 s through the graph equal the in-process run to
    1e-9 (including the payload acceleration the baseline agents read)."""
    flat = _flat(duration_s=3.0, controller='baseline', seed=3)   # rotor model on
    bag = tmp_path / 'bag'
    assert graph.fly(flat, [], {}, bag, progress=False) == 0
    _equal_to_inprocess(bag, flat, 601, 'graph')
