"""Tests of the real-time simulator core (payload_sim.realtime)."""
import numpy as np
from payload_common import params as schema
from payload_sim import dynamics as dyn
from payload_sim import flight_controller as fc
from payload_sim import realtime
from payload_sim import simulator
import pytest


def _setup():
    flat = schema.defaults(schema.SIM)
    cfg = simulator.build(flat)
    return cfg, fc.build(flat)


def _commands(cfg, run, rng):
    hover = dyn.hover_inputs(cfg.system, simulator.start(cfg).state)
    return (hover.thrust * (1.0 + 0.01 * rng.normal(size=4)),
            0.01 * rng.normal(size=(4, 3)))


def test_commands_in_time_give_the_lockstep_dynamics_exactly():
    cfg, fcc = _setup()
    rt = realtime.RealtimeSim(cfg, fcc)
    ref = simulator.start(cfg)
    rng = np.random.default_rng(1)
    for _ in range(40):
        thrust, torque = _commands(cfg, ref, rng)
        for i in range(4):
            assert rt.command(i + 1, ref.t_ns(cfg), thrust[i], torque[i])
        rt.advance()
        ref = simulator.advance(cfg, ref, thrust, torque)
        assert rt.modes == (fc.OFFBOARD,) * 4 and rt.ages_s == (0.0,) * 4
        np.testing.assert_array_equal(rt.run.state._packed, ref.state._packed)
    assert rt.counts == fc.Counts()


def test_before_the_first_command_the_start_hover_is_held():
    cfg, fcc = _setup()
    rt = realtime.RealtimeSim(cfg, fcc)
    ref = simulator.start(cfg)
    hover = dyn.hover_inputs(cfg.system, ref.state)
    for _ in range(5):
        rt.advance()
        ref = simulator.advance(cfg, ref, hover.thrust, hover.torque_body)
    np.testing.assert_allclose(rt.run.state._packed, ref.state._packed, atol=1e-12)


def test_late_and_missing_commands_age_hold_and_level():
    cfg, fcc = _setup()
    rt = realtime.RealtimeSim(cfg, fcc)
    hover = dyn.hover_inputs(cfg.system, rt.run.state)
    dt_ns = cfg.dt_ns
    n_hold = int(round(fcc.command_hold_s / cfg.dt))
    n_level = int(round(fcc.failsafe_level_s / cfg.dt))
    seen = []
    for k in range(n_level + 20):
        # drones 1-3 answer one sample late; drone 4 never after step 0
        for i in range(3):
            if k >= 1:
                rt.command(i + 1, (k - 1) * dt_ns, hover.thrust[i], np.zeros(3))
        if k == 0:
            rt.command(4, 0, hover.thrust[3], np.zeros(3))
        rt.advance()
        seen.append((rt.modes, rt.ages_s))
    for modes, ages in seen[1:]:
        assert modes[:3] == (fc.OFFBOARD,) * 3
        assert ages[:3] == pytest.approx((cfg.dt,) * 3)
    modes4 = [m[3] for m, _ in seen]
    assert modes4[n_hold] == fc.OFFBOARD and modes4[n_hold + 1] == fc.HOLD
    assert modes4[n_level] == fc.HOLD and modes4[n_level + 1] == fc.LEVEL
    assert rt.counts.hold_events == (0, 0, 0, 1) and rt.counts.level_events == (0, 0, 0, 1)
    assert rt.counts.level_ticks[3] == len(seen) - n_level - 1


def test_older_commands_are_ignored():
    cfg, fcc = _setup()
    rt = realtime.RealtimeSim(cfg, fcc)
    assert rt.command(2, 10 * cfg.dt_ns, 20.0, np.zeros(3))
    assert not rt.command(2, 9 * cfg.dt_ns, 1.0, np.ones(3))
    assert not rt.command(2, 10 * cfg.dt_ns, 1.0, np.ones(3))
    assert rt.held[1].thrust == 20.0


def _server(n_steps=None, **over):
    from payload_sim import lockstep_server as ls
    flat = {**schema.defaults(schema.SIM), **over}
    cfg = simulator.build(flat)
    policy = ls.Policy.from_params(flat)
    return realtime.RealtimeServer(cfg, fc.build(flat), policy, 10, n_steps=n_steps), policy


def test_server_start_gate_settles_like_lockstep():
    from payload_sim import lockstep_server as ls
    server, policy = _server()
    assert server.on_tick(0.0, False) == []
    assert server.on_tick(1.0, True) == []             # first seen ready
    assert server.on_tick(1.0 + 0.5 * policy.settle_s, True) == []
    assert server.on_tick(1.0 + 0.6 * policy.settle_s, False) == []   # not ready: restart
    assert server.on_tick(2.0, True) == []
    assert server.on_tick(2.0 + policy.settle_s, True) == [ls.Start()]
    assert server.started and server.on_tick(9.0, True) == []   # nothing after the start


def test_server_ticks_never_wait_and_finish_at_the_duration():
    """Each tick integrates one period with the held commands (no command ever arrives
    here: the start hover, then hold and level), publishes, reports every status_every
    ticks and /sim/command_status every clock period; it finishes at n_steps."""
    from payload_sim import lockstep_server as ls
    server, policy = _server(n_steps=150)
    acts = server.tick(0, 0.0)
    assert acts[0] == ls.Publish(0) and realtime.CommandStatus(0) in acts
    changes = []
    for k in range(1, 151):
        acts = server.tick(k, 0.005 * k)
        assert ls.Publish(k) in acts
        assert (realtime.CommandStatus(k) in acts) == (k % 10 == 0 or k == 150)
        assert any(type(a) is ls.Status for a in acts) == (k % policy.status_every == 0)
        changes += [a for a in acts if isinstance(a, realtime.ModeChange)]
    assert server.run.k == 150
    assert isinstance(acts[-1], ls.Finish) and acts[-1].exit_code == 0
    assert acts[-1].reason == ls.DURATION_REACHED and acts[-1].missing == (1, 2, 3, 4)
    assert server.tick(151, 1.0) == []
    # the start hover (stamped 0) ages like any command: tick k integrates from t_(k-1),
    # so hold from the tick whose age (k - 1) dt first exceeds command_hold_s (0.05 s: 12),
    # level once it exceeds failsafe_level_s (0.5 s: 102)
    assert [(c.step, c.drone, c.mode) for c in changes] == (
        [(12, i, fc.HOLD) for i in range(1, 5)] + [(102, i, fc.LEVEL) for i in range(1, 5)])
    assert server.sim.counts.level_ticks == (49,) * 4


def test_server_commands_are_held_and_the_newest_wins():
    server, _ = _server(n_steps=20)
    server.tick(0, 0.0)
    hover = dyn.hover_inputs(server.cfg.system, server.run.state)
    for i in range(1, 5):
        assert server.on_command(i, 0, hover.thrust[i - 1], np.zeros(3)) == []
    server.tick(1, 0.005)
    assert server.sim.modes == (fc.OFFBOARD,) * 4 and server.sim.ages_s == (0.0,) * 4
    server.on_command(2, 0, 99.0, np.zeros(3))      # not newer than the one held: ignored
    assert server.sim.held[1].thrust == hover.thrust[1]


def test_server_reports_a_failed_integration():
    from payload_sim import lockstep_server as ls
    server, _ = _server(n_steps=20)
    server.tick(0, 0.0)
    server.on_command(1, 0, float('nan'), np.zeros(3))
    acts = server.tick(1, 0.005)
    assert isinstance(acts[-1], ls.Finish) and acts[-1].exit_code == 1
    assert server.finished is acts[-1]


def test_realtime_loop_records_ages_counters_and_status():
    """The tick thread's bookkeeping (payload_sim.realtime_loop) on a short paced run."""
    from payload_sim import lockstep_server as ls
    from payload_sim import realtime_loop as rtl
    server, _ = _server(n_steps=30)
    done, status, logs = [], [], []
    stats = rtl.stats_for('realtime')
    loop = rtl.RealtimeLoop(server, stats, done.extend, status.append, logs.append)
    with loop.lock:
        for i in (1, 2, 3):
            server.on_command(i, 0, 20.0, np.zeros(3))
    loop.start()
    loop._thread.join(timeout=10.0)
    assert server.finished is not None and server.finished.exit_code == 0
    assert [a.step for a in done if type(a) is ls.Publish] == list(range(31))
    assert [s['step'] for s in status] == [0, 10, 20, 30]
    assert status[-1]['command_age'][3] == -1.0       # drone 4 never commanded
    assert status[-1]['mode'] == [fc.HOLD] * 4   # drone 4: its start hover, as old
    s = stats.summary()
    assert s['samples'] == 31 and set(s['ages_ms']) == set(rtl.INPUTS)
    assert not stats.ages_s['cmd_4'] and len(stats.ages_s['cmd_1']) == 31  # ages once seen
    assert s['ages_ms']['cmd_1'][2] == pytest.approx(145.0)   # the last tick's age [ms]
    assert s['counters']['hold_events_1'] == 1 and s['counters']['level_events_1'] == 0
    assert any('flight controller -> hold' in t for t in logs)
    loop.close()


def test_realtime_loop_is_idle_in_lockstep():
    from payload_sim import realtime_loop as rtl
    from payload_sim import lockstep_server as ls
    flat = schema.defaults(schema.SIM)
    server = rtl.server(simulator.build(flat), flat)
    assert isinstance(server, ls.LockstepServer)
    loop = rtl.RealtimeLoop(server, rtl.stats_for('lockstep'), None, None, None, enabled=False)
    loop.start()
    assert not loop._thread.is_alive()
    loop.close()
    assert rtl.stats_for('lockstep').summary()['counters'] == {}
