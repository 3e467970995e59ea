"""payload_sim.lockstep_server without DDS: start gate, timeouts, re-requests, give-up,
divergence, latency statistics, commands for a wrong step."""
import dataclasses
import types

import numpy as np
import pytest
from payload_common import params as schema
from payload_sim import dynamics as dyn
from payload_sim import lockstep_server as ls
from payload_sim import simulator

POLICY = ls.Policy(timeout_s=2.0, max_timeouts=3, settle_s=1.0)


def _server(n_steps=None, policy=POLICY, **over):
    flat = {**schema.defaults(schema.SIM), **over}
    server = ls.LockstepServer(simulator.build(flat), policy, n_steps=n_steps)
    server.hover = dyn.hover_inputs(server.cfg.system, server.run.state)  # at step 0
    return server


def _hover(server):
    return server.hover


def _command_all(server, now, ns=None, order=(1, 2, 3, 4)):
    """Send the four hover commands of the current step (or of stamp ``ns``)."""
    hover = _hover(server)
    ns = server.run.t_ns(server.cfg) if ns is None else ns
    out = []
    for i in order:
        out.append(server.on_command(i, ns, float(hover.thrust[i - 1]),
                                     np.asarray(hover.torque_body[i - 1]), now))
    return out


def _kinds(actions):
    return [type(a).__name__ for a in actions]


def test_start_gate_waits_for_a_settled_graph():
    s = _server()
    assert s.on_tick(0.0, graph_ready=False) == []
    assert s.on_tick(0.1, graph_ready=True) == []          # ready since 0.1
    assert s.on_tick(0.6, graph_ready=False) == []         # lost: the settle time restarts
    assert s.on_tick(0.7, graph_ready=True) == []
    assert s.on_tick(1.6, graph_ready=True) == []          # 0.9 s < settle_s
    acts = s.on_tick(1.7, graph_ready=True)
    assert _kinds(acts) == ['Start', 'Publish', 'Status'] and acts[1].step == 0
    assert s.started and s.on_tick(1.8) == []


def test_commands_before_the_start_are_ignored():
    s = _server()
    assert _command_all(s, 0.0) == [[]] * 4
    assert s.run.k == 0


def test_four_commands_step_once_and_report_latency():
    s = _server()
    s.start(10.0)
    s.sent(10.0)
    acts = _command_all(s, 10.004)
    assert acts[:3] == [[], [], []]
    assert _kinds(acts[3]) == ['Publish'] and acts[3][0].step == 1 and s.run.k == 1
    s.sent(10.010)
    _command_all(s, 10.016)
    assert s.latency_s == pytest.approx([0.004, 0.006])
    med, p99 = s.latency_ms()
    assert med == pytest.approx(6.0) and p99 == pytest.approx(6.0)


def test_latency_statistics_median_and_p99():
    s = _server()
    s.latency_s = [i * 1e-3 for i in range(1, 101)]   # 1..100 ms
    med, p99 = s.latency_ms()
    assert med == pytest.approx(51.0) and p99 == pytest.approx(100.0)
    assert _server().latency_ms() is None


def test_periodic_status_carries_latency_every_latency_every_steps():
    policy = dataclasses.replace(POLICY, status_every=2, latency_every=4)
    s = _server(policy=policy)
    s.start(0.0)
    seen = {}
    for k in range(1, 9):
        acts = _command_all(s, 0.001 * k)[-1]
        statuses = [a for a in acts if type(a) is ls.Status]
        seen[k] = statuses[0].latency_ms if statuses else 'none'
    assert seen[1] == seen[3] == seen[5] == seen[7] == 'none'
    assert seen[2] is None and seen[6] is None
    assert seen[4] is not None and seen[8] is not None


def test_commands_for_a_wrong_step_do_not_step():
    s = _server()
    s.start(0.0)
    dt_ns = s.run.t_ns(s.cfg) + int(round(s.cfg.dt * 1e9))
    assert _command_all(s, 0.0, ns=dt_ns) == [[]] * 4   # complete set for step 1: ignored
    assert s.run.k == 0 and s.missing() == [1, 2, 3, 4]
    _command_all(s, 0.0, order=(3, 1))
    assert s.missing() == [2, 4]
    _command_all(s, 0.0, order=(2, 4))
    assert s.run.k == 1
    assert _command_all(s, 0.0, ns=0) == [[]] * 4       # the step already done: duplicate
    assert s.run.k == 1
    assert s.missing() == [1, 2, 3, 4]


def test_timeout_rerequests_then_gives_up():
    s = _server()
    s.start(0.0)
    s.sent(0.0)
    hover = _hover(s)
    s.on_command(2, 0, float(hover.thrust[1]), hover.torque_body[1], 0.1)
    assert s.on_tick(1.9) == []
    acts = s.on_tick(2.0)
    assert _kinds(acts) == ['Status', 'Resend'] and acts[1].step == 0
    assert acts[0].missing == (1, 3, 4) and 'timeout 1/3' in acts[0].reason
    assert s.on_tick(3.9) == []                           # the timeout restarts at the resend
    s.sent(2.0)
    assert _kinds(s.on_tick(4.0)) == ['Status', 'Resend']
    acts = s.on_tick(6.0)
    assert _kinds(acts) == ['Status', 'Finish']
    fin = acts[1]
    assert fin.exit_code == 1 and fin.reason.startswith('gave up: no command from drone(s) '
                                                        '[1, 3, 4] for step 0')
    assert fin.missing == (1, 3, 4) and fin.timeouts == 3 and s.exit_code == 1
    assert s.on_tick(100.0) == [] and _command_all(s, 100.0) == [[]] * 4


def test_a_completed_step_resets_the_consecutive_timeouts():
    s = _server()
    s.start(0.0)
    assert _kinds(s.on_tick(2.0)) == ['Status', 'Resend']
    assert _kinds(s.on_tick(4.0)) == ['Status', 'Resend']
    _command_all(s, 4.1)
    assert s.consecutive == 0 and s.timeouts == 2
    s.sent(4.1)
    assert _kinds(s.on_tick(6.1)) == ['Status', 'Resend']   # 1/3 again, not a give-up


def test_duration_reached_finishes_with_code_0():
    s = _server(n_steps=3)
    s.start(0.0)
    for _ in range(2):
        _command_all(s, 0.0)
    acts = _command_all(s, 0.0)[-1]
    assert _kinds(acts) == ['Publish', 'Finish'] and acts[0].step == 3
    assert acts[1].reason == ls.DURATION_REACHED and acts[1].exit_code == 0


def test_divergence_finishes_with_code_1():
    s = _server(**{'actuators.enabled': False})   # ideal actuators deliver the absurd torque
    s.start(0.0)
    hover = _hover(s)
    torque = np.array(hover.torque_body, dtype=float)
    torque[0] += [500.0, 0.0, 0.0]                         # an absurd roll torque on drone 1
    for _ in range(100):     # +31 rad/s per step on drone 1
        for i in range(1, 5):
            acts = s.on_command(i, s.run.t_ns(s.cfg), float(hover.thrust[i - 1]),
                                torque[i - 1], 0.0)
        if s.finished is not None:
            break
    assert 30 <= s.run.k <= 40
    assert _kinds(acts) == ['Finish'] and acts[0].exit_code == 1
    assert acts[0].reason.startswith(f'diverged at step {s.run.k}: ')
    assert 'rad/s (bound 1000)' in acts[0].reason


def _fake_run(vel_world, omega_drone, k=7):
    return types.SimpleNamespace(k=k, state=types.SimpleNamespace(
        vel_world=np.asarray(vel_world, dtype=float),
        omega_drone=np.asarray(omega_drone, dtype=float)))


def test_divergence_bounds_and_nan():
    run = simulator.start(simulator.build(schema.defaults(schema.SIM)))
    assert ls.divergence(run) == ''
    calm = np.zeros((4, 3))
    assert ls.divergence(_fake_run([0.0, 99.9, 0.0], calm + 999.0)) == ''
    assert ls.divergence(_fake_run([0.0, 100.0, 0.0], calm)).startswith(
        'diverged at step 7: payload speed 100 m/s')
    spin = calm.copy()
    spin[2, 1] = -1e3
    assert 'drone body rate 1e+03 rad/s' in ls.divergence(_fake_run([0.0, 0.0, 0.0], spin))
    spin[2, 1] = np.nan
    assert ls.divergence(_fake_run([0.0, 0.0, 0.0], spin)).startswith('diverged')
    assert ls.divergence(_fake_run([np.nan, 0.0, 0.0], calm)).startswith('diverged')


def test_simulator_error_finishes_with_code_1(monkeypatch):
    s = _server()
    s.start(0.0)

    def fail(*_args):
        raise ValueError('state out of its domain')
    monkeypatch.setattr(ls.simulator, 'advance', fail)
    for i in range(1, 4):
        assert s.on_command(i, 0, 10.0, np.zeros(3), 0.0) == []
    acts = s.on_command(4, 0, 10.0, np.zeros(3), 0.0)
    assert _kinds(acts) == ['Finish'] and acts[0].exit_code == 1
    assert acts[0].reason == 'simulation failed at step 0: state out of its domain'


def test_policy_checks_and_comes_from_the_schema():
    flat = schema.defaults(schema.SIM)
    p = ls.Policy.from_params(flat)
    assert (p.timeout_s, p.max_timeouts) == (flat['sim.command_timeout_s'],
                                             flat['sim.max_timeouts'])
    with pytest.raises(ValueError, match='timeout_s'):
        ls.Policy(timeout_s=0.0, max_timeouts=3)
    with pytest.raises(ValueError, match='max_timeouts'):
        ls.Policy(timeout_s=1.0, max_timeouts=0)


def test_rotor_model_saturates_the_absurd_torque():
    """The same 500 N m command with the rotor model (default on): the rotors deliver what
    they can, drone 1 does not spin up to the divergence bound within 100 steps."""
    s = _server()
    assert s.cfg.actuators is not None
    s.start(0.0)
    hover = _hover(s)
    torque = np.array(hover.torque_body, dtype=float)
    torque[0] += [500.0, 0.0, 0.0]
    for _ in range(100):
        for i in range(1, 5):
            s.on_command(i, s.run.t_ns(s.cfg), float(hover.thrust[i - 1]), torque[i - 1], 0.0)
    assert s.finished is None and s.run.k == 100


def _same_run(a, b):
    assert a.run.k == b.run.k
    np.testing.assert_array_equal(a.run.state._packed, b.run.state._packed)
    assert a.latency_s == b.latency_s and a.consecutive == b.consecutive
    assert a._sync.last_completed_ns == b._sync.last_completed_ns
    assert a.missing() == b.missing()


def test_on_commands_is_on_command_for_each_drone_in_turn():
    """Two servers, one driven drone by drone and one with the step's commands at once,
    through: not started, steps with varying commands, a step one drone had already sent,
    a repeat of a completed step, a stale stamp, a non-finite command (the simulator's
    failure) and the end of the flight."""
    one, batch = _server(n_steps=6), _server(n_steps=6)
    hover = one.hover
    rng = np.random.default_rng(2)

    def both(ns, thrust, torque, now):
        acts = []
        for i in range(4):
            acts = one.on_command(i + 1, ns, float(thrust[i]), torque[i], now)
        return acts, batch.on_commands(ns, np.asarray(thrust), np.asarray(torque), now)

    t = 0.0
    a, b = both(0, hover.thrust, hover.torque_body, t)     # not started: ignored
    assert a == b == []
    assert _kinds(one.start(t)) == _kinds(batch.start(t))
    for k in range(4):
        t += 0.01
        thrust = hover.thrust + 0.1 * rng.standard_normal(4)
        torque = hover.torque_body + 0.01 * rng.standard_normal((4, 3))
        if k == 2:   # drone 3's command of this step came alone first (both servers)
            ns = one.run.t_ns(one.cfg)
            assert one.on_command(3, ns, float(thrust[2]), torque[2], t) == []
            assert batch.on_command(3, ns, float(thrust[2]), torque[2], t) == []
        a, b = both(one.run.t_ns(one.cfg), thrust, torque, t)
        assert _kinds(a) == _kinds(b) and _kinds(a)[0] == 'Publish'
        _same_run(one, batch)
    done = one.run.t_ns(one.cfg) - one.cfg.dt_ns
    for ns in (done, done - one.cfg.dt_ns):                 # a repeat; a stale stamp
        a, b = both(ns, hover.thrust, hover.torque_body, t)
        assert a == b == []
        _same_run(one, batch)
    bad = hover.thrust.copy()
    bad[1] = np.nan
    a, b = both(one.run.t_ns(one.cfg), bad, hover.torque_body, t)
    assert _kinds(a) == _kinds(b) == ['Finish']
    assert a[0].reason == b[0].reason and 'simulation failed' in a[0].reason
    _same_run(one, batch)
    a, b = both(one.run.t_ns(one.cfg), hover.thrust, hover.torque_body, t)   # finished
    assert a == b == []


def test_on_commands_reaches_the_end_of_the_flight_as_on_command():
    one, batch = _server(n_steps=3), _server(n_steps=3)
    one.start(0.0)
    batch.start(0.0)
    for _ in range(3):
        a = _command_all(one, 0.0)[-1]
        b = batch.on_commands(batch.run.t_ns(batch.cfg), batch.hover.thrust,
                              batch.hover.torque_body, 0.0)
        assert _kinds(a) == _kinds(b)
    assert one.finished is not None and batch.finished is not None
    assert one.finished.reason == batch.finished.reason and one.finished.exit_code == 0
    _same_run(one, batch)
