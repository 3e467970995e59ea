"""payload_sim.sim_messages: StepMessages sends the bytes of lockstep_messages and
truth_messages (the readable forms), with the same noise draws, in every configuration."""
import copy

import numpy as np
import pytest
from payload_common import params as schema
from payload_common import wire
from payload_sim import dynamics as dyn
from payload_sim import simulator
from payload_sim.sim_messages import lockstep_messages, StepMessages, truth_messages


def _flight(overrides: dict, steps: int):
    """``(cfg, runs)``: a run at each of ``steps`` steps of a perturbed hover."""
    cfg = simulator.build({**schema.defaults(schema.SIM), **overrides})
    run = simulator.start(cfg)
    rng = np.random.default_rng(3)
    hover = dyn.hover_inputs(cfg.system, run.state)
    runs = []
    for _ in range(steps):
        runs.append(run)
        simulator.measure(cfg, run)   # the noise of the step, as the server's driver draws it
        thrust = hover.thrust * (1.0 + 0.05 * rng.normal(size=4))
        run = simulator.advance(cfg, run, thrust, 0.05 * rng.normal(size=(4, 3)))
    return cfg, runs


@pytest.mark.parametrize('overrides', [
    {}, {'sim.backend': 'reference'}, {'actuators.enabled': False},
    {'sim.backend': 'reference', 'actuators.enabled': False}, {'rate_hz': 333.0}],
    ids=['compiled', 'reference', 'ideal-actuators', 'reference-ideal', 'odd-stamps'])
def test_step_messages_are_the_readable_forms_bytes(overrides):
    cfg, runs = _flight({**overrides, 'seed': 11}, 30)
    fast = StepMessages(cfg)
    for run in runs:
        mine, theirs = copy.deepcopy(run), copy.deepcopy(run)  # the same generator state
        assert fast.lockstep(mine) == lockstep_messages(cfg, theirs), run.k
        assert mine.rng.standard_normal() == theirs.rng.standard_normal()  # same draws
        assert fast.truth(run) == truth_messages(cfg, run), run.k
    assert runs[0].k == 0 and fast.truth(runs[0])[5:] == [None] * 4
    applied = fast.truth(runs[-1])[5:]
    assert (runs[-1].applied is None) == (applied[0] is None)


def test_step_messages_decode_to_the_run():
    cfg, runs = _flight({'seed': 2}, 5)
    run = runs[-1]
    clock, state, rels, imus = StepMessages(cfg).lockstep(copy.deepcopy(run))
    t_ns = run.k * cfg.dt_ns
    assert wire.stamp_ns(wire.CLOCK.decode(clock)) == t_ns
    msg = wire.PAYLOAD_STATE.decode(state)
    assert (msg['step'], wire.stamp_ns(msg)) == (run.k, t_ns)
    assert [wire.RELATIVE_MEASUREMENT.decode(r)['drone_index'] for r in rels] == [1, 2, 3, 4]
    imu = wire.IMU.decode(imus[2])
    assert imu['frame_id'] == 'drone_3/base_link_frd'
    assert imu['linear_acceleration_covariance'][0] == -1.0
    odom = wire.ODOMETRY.decode(StepMessages(cfg).truth(run)[0])
    assert odom['position'] == tuple(run.state.pos_world.tolist())


def _command(index=2, frame='drone_2/base_link_frd', thrust=15.5, torque=(0.1, -0.2, 0.3)):
    return wire.DRONE_COMMAND.encode({
        'sec': 7, 'nanosec': 125_000_000, 'frame_id': frame, 'step': 1425,
        'drone_index': index, 'thrust': thrust, 'torque_body': list(torque),
        'force_des_world': [1.0, 2.0, 3.0], 'q_hat_world': [0.0, 0.0, 1.0]})


@pytest.mark.parametrize('data', [
    _command(), _command(thrust=0.0, torque=(-0.0, 0.0, 1e300)), _command(index=3),
    _command(thrust=float('nan')), _command(torque=(0.0, float('inf'), 0.0)),
    _command(frame='another_frame'), _command(frame='drone_2/base_link_frd' * 3, index=4),
    _command()[:-3], b'\x01\x00\x00\x00' + _command()[4:]],
    ids=['good', 'zeros', 'other-drone', 'nan-thrust', 'inf-torque', 'other-frame',
         'long-frame-other-drone', 'truncated', 'big-endian'])
def test_decode_command_fast_path_is_the_decoder(data, monkeypatch):
    """decode_command on its one-struct path (the agents' layout) gives what wire's decoder
    gives, the same errors included (another layout takes the decoder)."""
    from payload_sim import sim_messages as sm

    def outcome():
        try:
            ns, thrust, torque = sm.decode_command(data, 2)
        except Exception as exc:   # noqa: BLE001 - the error is the outcome compared
            return type(exc), str(exc)
        assert type(torque) is np.ndarray and torque.shape == (3,)
        return ns, thrust, torque.tolist()

    fast = outcome()
    monkeypatch.setattr(sm, '_UNPACK_COMMAND', {})
    assert fast == outcome()
    if fast[0] == 7_125_000_000:
        assert fast[1] in (15.5, 0.0)
