"""Tests of ./fly's respawn and --kill decisions (payload_bringup.supervise)."""
from payload_bringup import supervise as sv
import pytest


def test_parse_kill():
    assert sv.parse_kill('3@20') == (3, 20.0)
    assert sv.parse_kill('1@0.5') == (1, 0.5)
    for bad in ('3', '5@1', '0@1', '2@-1', 'x@1', '2@nan', '2@inf', '@3'):
        with pytest.raises(ValueError, match='--kill'):
            sv.parse_kill(bad)


def test_kills_are_handed_out_once_in_time_order():
    s = sv.Supervisor(respawn=True, kills=[(3, 20.0), (1, 5.0)])
    assert s.due_kills(4.9) == []
    assert s.due_kills(5.0) == ['drone_1']
    assert s.due_kills(19.0) == []
    assert s.due_kills(30.0) == ['drone_3']
    assert s.due_kills(40.0) == []


def test_respawn_is_bounded_and_never_for_the_simulator_or_recorder():
    s = sv.Supervisor(respawn=True, max_respawns=2, kills=[(3, 1.0)])
    s.due_kills(1.0)
    ok, msg = s.on_death('drone_3', -9)
    assert ok and '(--kill)' in msg and '1/2' in msg
    assert s.on_death('payload_controller', 1)[0]
    ok, msg = s.on_death('drone_2', 1)
    assert not ok and 'respawn limit (2)' in msg
    s2 = sv.Supervisor(respawn=True)
    assert not s2.on_death('payload_sim', 1)[0]
    assert not s2.on_death('recorder', 1)[0]


def test_lockstep_never_respawns():
    s = sv.Supervisor(respawn=False)
    ok, msg = s.on_death('drone_1', 1)
    assert not ok and msg == 'drone_1 exited with code 1'
    with pytest.raises(ValueError):
        sv.Supervisor(respawn=True, max_respawns=-1)


def test_process_group_respawns_a_dead_process_under_its_name(tmp_path):
    """ProcessGroup.respawn: the same argv again, a new log <name>.<n>.log, the same slot."""
    import os
    import sys
    from payload_bringup.processes import ProcessGroup
    group = ProcessGroup(env=dict(os.environ), log_dir=tmp_path)
    code = 'import sys; print("run"); sys.exit(3)'
    first = group.start('drone_3', [sys.executable, '-c', code])
    assert first.popen.wait(30) == 3
    second = group.respawn(first)
    assert group.get('drone_3') is second and group.procs == [second]
    assert second.popen.wait(30) == 3 and second.log_path.name == 'drone_3.1.log'
    third = group.respawn(second)
    assert third.popen.wait(30) == 3 and third.log_path.name == 'drone_3.2.log'
    assert third.log_path.read_text().strip() == 'run'
    live = group.start('sleeper', [sys.executable, '-c', 'import time; time.sleep(30)'])
    with pytest.raises(RuntimeError, match='still running'):
        group.respawn(live)
    live.popen.kill()
    live.popen.wait(30)
    with pytest.raises(KeyError, match='nobody'):
        group.get('nobody')


def test_fly_rejects_kill_and_realtime_where_they_do_not_apply(capsys):
    from payload_bringup import fly
    for argv in (['--mode', 'inprocess', '--timing', 'realtime'],
                 ['--mode', 'inprocess', '--kill', '3@2'], ['--kill', '5@2'],
                 ['--respawn', '-1']):
        assert fly.main(argv) == fly.EXIT_USAGE, argv
    err = capsys.readouterr().err
    assert 'lockstep only' in err and '--kill' in err and '--respawn must be >= 0' in err


def _agent_script():
    from payload_bringup.processes import resolve_executable
    import os
    return resolve_executable('drone_agent', 'drone_agent_node', dict(os.environ))


def test_standby_finds_the_entry_point_of_a_console_script(tmp_path):
    from payload_common.ros import standby
    exe = _agent_script()
    assert standby.entry_point_of(exe) == ('drone-agent', 'console_scripts',
                                           'drone_agent_node')
    from drone_agent import drone_agent_node
    assert standby.load(exe) is drone_agent_node.main
    plain = tmp_path / 'plain'
    plain.write_text('#!/bin/sh\necho hi\n')
    with pytest.raises(ValueError, match='not a console script'):
        standby.entry_point_of(plain)
    with pytest.raises(ValueError, match='cannot read'):
        standby.entry_point_of(tmp_path / 'missing')


def _wait_for_standby(standby):
    import time
    deadline = time.monotonic() + 60
    while 'waiting' not in standby.log_text() and time.monotonic() < deadline:
        assert standby.popen.poll() is None, standby.log_text()
        time.sleep(0.1)
    assert 'drone_agent_node imported, participant up, waiting' in standby.log_text()


def test_a_standby_becomes_the_respawned_node_and_runs_its_arguments(processes):
    """ProcessGroup.start_standby/respawn: the standby imports the agent and waits (no node,
    no DDS); on respawn it is told go and runs the agent's entry point with the dead
    process's own arguments (here an invalid drone_index: the node's own check, exit 2)."""
    import sys
    exe = _agent_script()
    dead = processes.start('drone_3', [sys.executable, '-c', 'raise SystemExit(9)'])
    assert dead.popen.wait(30) == 9
    dead.argv = [str(exe), '--ros-args', '-p', 'drone_index:=9']
    standby = processes.start_standby(dead)
    assert processes.start_standby(dead) is standby           # one per name
    _wait_for_standby(standby)
    new = processes.respawn(dead)
    assert new is standby and processes.get('drone_3') is standby
    assert processes.standbys == {}
    assert new.popen.wait(60) == 2, new.log_text()
    text = new.log_text()
    assert 'standby: go: starting drone_agent_node' in text, text
    assert 'drone_index' in text


def test_an_unused_standby_ends_quietly_with_the_group(processes):
    import sys
    dead = processes.start('drone_2', [sys.executable, '-c', 'pass'])
    dead.popen.wait(30)
    dead.argv = [str(_agent_script())]
    standby = processes.start_standby(dead)
    _wait_for_standby(standby)
    codes = processes.stop_all()
    assert standby.popen.returncode == 0 and processes.standbys == {}
    assert 'waiting' in standby.log_text() and 'starting' not in standby.log_text()
    assert codes == {'drone_2': 0}


def test_respawn_without_a_live_standby_starts_a_new_process(processes):
    import sys
    first = processes.start('drone_1', [sys.executable, '-c', 'raise SystemExit(4)'])
    first.popen.wait(30)
    standby = processes.start_standby(first)   # its argv is not a console script: exits 2
    assert standby.popen.wait(60) == 2
    second = processes.respawn(first)
    assert second is not standby and second.popen.wait(30) == 4
