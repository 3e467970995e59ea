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
