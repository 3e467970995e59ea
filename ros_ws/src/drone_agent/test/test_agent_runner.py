"""Tests of the agent's trigger logic in both timing modes (drone_agent.agent_runner)."""
import math

from drone_agent import agent_control as ac
from drone_agent import agent_runner as ar
from drone_agent import config as agent_config
from drone_agent import radio_fallback as rf
import numpy as np
from payload_common import lockstep
from payload_common import params as schema
import pytest

DT = 0.005
DT_NS = 5_000_000
L = 2.0
RHO = np.array([1.0, 0.0, 0.0])
Q = np.array([-0.25, 0.0, math.sqrt(1 - 0.25 ** 2)])


def _cfg():
    return agent_config.build({**schema.defaults(), 'controller': 'paper'}, 1)[0]


def _runner(timing):
    return ar.AgentRunner(_cfg(), DT, rf.FallbackConfig(DT, 0.1), timing)


def _onboard(k, rng):
    rel = {'rel_pos_world': RHO - L * Q + 0.01 * rng.normal(size=3),
           'rel_acc_world': 0.01 * rng.normal(size=3)}
    imu = {'R_world_drone': np.eye(3), 'omega_drone_frd': 0.01 * rng.normal(size=3)}
    return rel, imu


def _radio(k, force=14.0):
    return rf.RadioSample(stamp_ns=k * DT_NS, R_world_payload=np.eye(3),
                          omega_payload_frd=np.zeros(3), domega_payload_frd=np.zeros(3),
                          q_des_world=Q, dq_des_world=np.zeros(3), force_des=force,
                          acc_payload_world=np.array([0.1, -0.2, 0.3]))


def test_bad_timing():
    with pytest.raises(ValueError, match='timing'):
        _runner('fast')


def test_lockstep_computes_once_all_three_inputs_are_in_and_equals_the_core():
    run = _runner(ar.LOCKSTEP)
    cfg = _cfg()
    state = ac.initial_state(cfg)
    rng = np.random.default_rng(0)
    for k in range(30):
        rel, imu = _onboard(k, rng)
        sample = _radio(k, force=14.0 + 0.1 * k)
        assert run.on_onboard('imu', k * DT_NS, imu) == (lockstep.NEW, None)
        assert run.on_radio(k, sample) == (lockstep.NEW, None)
        status, done = run.on_onboard('relative', k * DT_NS, rel)
        assert status == lockstep.NEW and done.case == rf.FRESH and done.age_s == 0.0
        state, out = ac.step(cfg, state, ac.AgentInputs(
            **rel, **imu, R_world_payload=sample.R_world_payload,
            omega_payload_frd=sample.omega_payload_frd,
            domega_payload_frd=sample.domega_payload_frd, q_des_world=sample.q_des_world,
            dq_des_world=sample.dq_des_world, force_des=sample.force_des,
            acc_payload_world=sample.acc_payload_world), DT)
        assert done.outputs.thrust == out.thrust
        np.testing.assert_array_equal(done.outputs.torque_body, out.torque_body)
    # a repeat of the last step is a duplicate (the simulator's re-request)
    assert run.on_onboard('imu', 29 * DT_NS, imu)[0] == lockstep.DUPLICATE
    assert run.counts[rf.FRESH] == 30 and run.radio_lost == 0


def test_lockstep_runs_the_baseline_law_of_its_configuration():
    """controller: baseline -> the runner steps drone_agent.baseline_agent (it needs the
    payload acceleration, which the radio carries)."""
    from drone_agent import baseline_agent
    cfg = agent_config.build({**schema.defaults(), 'controller': 'baseline'}, 1)[0]
    run = ar.AgentRunner(cfg, DT, rf.FallbackConfig(DT, 0.1), ar.LOCKSTEP)
    assert run.law is baseline_agent
    state = baseline_agent.initial_state(cfg)
    rng = np.random.default_rng(2)
    for k in range(5):
        rel, imu = _onboard(k, rng)
        sample = _radio(k)
        run.on_onboard('imu', k * DT_NS, imu)
        run.on_radio(k, sample)
        _, done = run.on_onboard('relative', k * DT_NS, rel)
        _, _, fields = rf.radio_fields(run.fallback, sample, k * DT_NS)
        state, out = baseline_agent.step(cfg, state, ac.AgentInputs(**rel, **imu, **fields), DT)
        assert done.outputs.thrust == out.thrust


def test_realtime_triggers_on_onboard_samples_with_the_newest_radio():
    run = _runner(ar.REALTIME)
    rng = np.random.default_rng(1)
    rel, imu = _onboard(0, rng)
    run.on_onboard('imu', 0, imu)
    _, done = run.on_onboard('relative', 0, rel)
    assert done.case == rf.NONE and done.outputs is None  # filter only
    assert run.state.kf.initialized
    init = ac.initial_state(_cfg()).amfc3
    for name in ('p', 'a_hat', 'g_hat', 'zeta'):
        np.testing.assert_array_equal(getattr(run.state.amfc3, name), getattr(init, name))
    assert run.on_radio(0, _radio(0)) == (lockstep.NEW, None)  # never triggers
    cases = []
    for k in range(1, 40):
        if k not in range(10, 35):  # radio outage from sample 10 to 34
            run.on_radio(k - 1, _radio(k - 1))
        rel, imu = _onboard(k, rng)
        run.on_onboard('relative', k * DT_NS, rel)
        _, done = run.on_onboard('imu', k * DT_NS, imu)
        assert done.outputs is not None and done.stamp_ns == k * DT_NS
        cases.append(done.case)
    assert run.counts == {rf.NONE: 1, rf.FRESH: 14, rf.EXTRAPOLATED: 19, rf.HOLD: 6}
    assert cases[:9] == [rf.FRESH] * 9 and cases[-1] == rf.FRESH
    assert run.radio_lost == 25


def test_older_radio_samples_do_not_replace_newer_ones():
    run = _runner(ar.REALTIME)
    run.on_radio(5, _radio(5))
    run.on_radio(4, _radio(4, force=1.0))
    assert run.radio.stamp_ns == 5 * DT_NS and run.radio_lost == 0
    run.on_radio(8, _radio(8))
    assert run.radio_lost == 2


def test_an_agent_whose_first_sample_is_after_t0_joins_and_one_from_step_0_does_not():
    """agent_runner: the first onboard sample stamped after t = 0 (a respawned agent) makes
    the state initial_state(joining=True); a start from step 0 keeps the plain one."""
    cfg = agent_config.build({**schema.defaults(), 'controller': 'tracking'}, 1)[0]
    rng = np.random.default_rng(3)
    for k0, joining in ((0, False), (1234, True)):
        run = ar.AgentRunner(cfg, DT, rf.FallbackConfig(DT, 0.1), ar.REALTIME)
        rel, imu = _onboard(k0, rng)
        run.on_onboard('relative', k0 * DT_NS, rel)
        _, done = run.on_onboard('imu', k0 * DT_NS, imu)
        assert done.case == rf.NONE and run.joined is joining
        assert run.state.weight.joining is joining           # kept through the filter steps
