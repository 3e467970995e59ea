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
