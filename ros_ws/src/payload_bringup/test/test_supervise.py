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
