"""drone_agent.agent_compiled.AgentBatch: four agents in one kernel call (agents_step).

The batch must give, bit for bit, what each agent's own compiled step gives for the same
onboard data (the same kernel runs per agent; the drone's attitude comes as its IMU
quaternion, converted in the kernel with the operations of ``so3.quat_to_rot``), and must
refuse every input that :class:`drone_agent.agent_control.AgentInputs` refuses, without
advancing any agent. Whole flights: tests/test_inprocess_batch.py.
"""
import dataclasses

from drone_agent import agent_compiled as cc
from drone_agent import agent_control as ac
from drone_agent import agent_kernel_abi as abi
from drone_agent import config as agent_config
import numpy as np
from payload_common import params as schema
from payload_common import rotors, so3
from payload_common.so3 import exp_so3
import pytest

DT = 0.005
N = 4


def _cfgs():
    """Four different agents: both gain sets, rotors that saturate, the turn term."""
    base = {**schema.defaults(), 'actuators.enabled': True}
    paper = agent_config.build({**base, 'controller': 'paper'}, 1)[0]
    tracking = [agent_config.build({**base, 'controller': 'tracking'}, i)[0]
                for i in (2, 3, 4)]
    weak = rotors.RotorGeometry(layout='x', arm_length=0.2, yaw_coefficient=0.02,
                                thrust_max=4.5)
    w = tracking[2].weight
    return [dataclasses.replace(paper, backend='compiled'),
            dataclasses.replace(tracking[0], backend='compiled'),
            dataclasses.replace(tracking[1], rotors=weak, backend='compiled'),
            dataclasses.replace(tracking[2], backend='compiled',
                                weight=dataclasses.replace(w, turn=True))]


def _data(rng, quats, omegas, t):
    """Onboard data near hover for the four drones at time ``t`` (stacked), the drones'
    IMU quaternions and rates given."""
    s = 0.1 * np.sin(3.0 * t + np.arange(8 * 3).reshape(8, 3)) + 0.01 * rng.standard_normal(
        (8, 3))
    q = np.array([[0.3, 0.3, 1.0], [-0.3, 0.3, 1.0], [0.3, -0.3, 1.0], [-0.3, -0.3, 1.0]])
    q = q + s[0]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    r_o = exp_so3(s[1])
    return dict(rel_pos_world=-2.0 * q + 0.005 * rng.standard_normal((N, 3)),
                rel_acc_world=s[2] + 0.01 * rng.standard_normal((N, 3)),
                quat_world_drone=quats, omega_drone_frd=omegas, R_world_payload=r_o,
                omega_payload_frd=s[3], domega_payload_frd=s[4],
                q_des_world=q + s[5], dq_des_world=np.tile(s[6], (N, 1)),
                force_des=12.0 + 3.0 * s[7][0] + np.arange(N, dtype=float),
                acc_payload_world=s[7])


def _inputs(d, i):
    """Drone ``i``'s AgentInputs from the stacked data, as the in-process flight builds
    them (the quaternion turned into a matrix by so3.quat_to_rot)."""
    return ac.AgentInputs(
        rel_pos_world=d['rel_pos_world'][i], rel_acc_world=d['rel_acc_world'][i],
        R_world_payload=d['R_world_payload'], omega_payload_frd=d['omega_payload_frd'],
        domega_payload_frd=d['domega_payload_frd'],
        R_world_drone=so3.quat_to_rot(d['quat_world_drone'][i]),
        omega_drone_frd=d['omega_drone_frd'][i], q_des_world=d['q_des_world'][i],
        dq_des_world=d['dq_des_world'][i], force_des=float(d['force_des'][i]),
        acc_payload_world=d['acc_payload_world'])


def _step(batch, d, dt=DT):
    return batch.step(*(d[k] for k in ('rel_pos_world', 'rel_acc_world', 'quat_world_drone',
                                       'omega_drone_frd', 'R_world_payload',
                                       'omega_payload_frd', 'domega_payload_frd',
                                       'q_des_world', 'dq_des_world', 'force_des',
                                       'acc_payload_world')), dt)


def _assert_outputs_equal(row, out, what):
    assert row[abi.O_THRUST] == out.thrust, what
    for name, off in (('torque_body', abi.O_TORQUE), ('q_hat', abi.O_Q), ('dq_hat', abi.O_DQ),
                      ('u_world', abi.O_U), ('Phi_d', abi.O_PHI_D)):
        np.testing.assert_array_equal(row[off:off + 3], getattr(out, name), err_msg=what)
    assert tuple(row[abi.O_SAT:abi.O_SAT + 4] != 0.0) == out.saturated, what
    assert row[abi.O_MASS] == out.mass_est, what


@pytest.mark.parametrize('acc', [True, False])
def test_batch_equals_each_agents_compiled_step_bit_for_bit(acc):
    """200 chained steps, each drone's attitude closed through a rigid body on its own
    torque; the batch and the four single steps each keep their own states."""
    cfgs = _cfgs()
    rng = np.random.default_rng(4)
    states = [cc.initial_state(c) for c in cfgs]
    batch = cc.AgentBatch(cfgs, states)
    rots = [exp_so3(0.2 * rng.standard_normal(3)) for _ in range(N)]
    omegas = np.zeros((N, 3))
    saturated = 0
    for k in range(200):
        quats = np.array([so3.rot_to_quat(r) for r in rots])
        d = _data(rng, quats, omegas.copy(), k * DT)
        if not acc:
            d['acc_payload_world'] = None
        out = _step(batch, d)
        assert out is not None and out.shape == (N, abi.N_OUT)
        for i in range(N):
            states[i], o = cc.step(cfgs[i], states[i], _inputs(d, i), DT)
            _assert_outputs_equal(out[i], o, f'step {k} drone {i + 1}')
            np.testing.assert_array_equal(batch.state[i], states[i].buf)
            saturated += any(o.saturated)
            omegas[i] = omegas[i] + DT * o.torque_body / 0.02
            rots[i] = rots[i] @ exp_so3(DT * omegas[i])
    assert saturated > 20      # the anti-windup holds ran in some drone (drone 3's rotors)
    for s, b in zip(states, batch.states()):
        assert isinstance(b, cc.CompiledAgentState)
        np.testing.assert_array_equal(b.buf, s.buf)


def _good():
    rng = np.random.default_rng(9)
    quats = np.array([so3.rot_to_quat(exp_so3(0.1 * rng.standard_normal(3)))
                      for _ in range(N)])
    return _data(rng, quats, 0.1 * rng.standard_normal((N, 3)), 0.3)


BAD_VALUES = (np.nan, np.inf, -np.inf)
STACKED = ('rel_pos_world', 'rel_acc_world', 'omega_drone_frd', 'q_des_world',
           'dq_des_world', 'quat_world_drone')
SHARED = ('R_world_payload', 'omega_payload_frd', 'domega_payload_frd', 'acc_payload_world')


def _cases():
    """(name, data) of inputs that AgentInputs refuses, each for one drone or shared."""
    out = []
    for field in STACKED:
        for i in (0, 3):
            for bad in BAD_VALUES:
                d = _good()
                d[field] = d[field].copy()
                d[field][i, -1] = bad
                out.append((f'{field}[{i}]={bad}', d))
    for field in SHARED:
        d = _good()
        d[field] = d[field].copy()
        d[field].reshape(-1)[0] = np.nan
        out.append((f'{field}=nan', d))
    for i, value in ((1, -0.5), (2, np.nan), (3, np.inf)):
        d = _good()
        d['force_des'] = d['force_des'].copy()
        d['force_des'][i] = value
        out.append((f'force_des[{i}]={value}', d))
    d = _good()
    d['q_des_world'] = d['q_des_world'].copy()
    d['q_des_world'][2] = 0.0
    out.append(('q_des_world[2]=0', d))
    d = _good()
    d['quat_world_drone'] = d['quat_world_drone'].copy()
    d['quat_world_drone'][1] = 0.0      # so3.quat_to_rot: a NaN matrix
    out.append(('quat_world_drone[1]=0', d))
    return out


CASES = _cases()


@pytest.mark.parametrize('name,data', CASES, ids=[n for n, _ in CASES])
def test_batch_refuses_what_agent_inputs_refuses_and_advances_nothing(name, data):
    cfgs = _cfgs()
    batch = cc.AgentBatch(cfgs, [cc.initial_state(c) for c in cfgs])
    assert _step(batch, _good()) is not None
    before = batch.state.copy()
    assert _step(batch, data) is None, name
    np.testing.assert_array_equal(batch.state, before)
    with pytest.raises(ValueError), np.errstate(invalid='ignore'):
        for i in range(N):          # the reference inputs of some drone refuse it too
            _inputs(data, i)


def test_good_data_passes_both_checks():
    """The refusal cases above differ from accepted data only in the bad value."""
    d = _good()
    for i in range(N):
        _inputs(d, i)
    cfgs = _cfgs()
    assert _step(cc.AgentBatch(cfgs, [cc.initial_state(c) for c in cfgs]), d) is not None


def test_other_layouts_give_the_same_steps_and_wrong_shapes_are_refused():
    cfgs = _cfgs()
    d = _good()
    plain = cc.AgentBatch(cfgs, [cc.initial_state(c) for c in cfgs])
    other = cc.AgentBatch(cfgs, [ac.initial_state(c) for c in cfgs])  # reference states
    out = _step(plain, d)
    strided = {k: (np.asfortranarray(v) if isinstance(v, np.ndarray) and v.ndim == 2
                   else v) for k, v in d.items()}
    strided['force_des'] = d['force_des'].tolist()
    np.testing.assert_array_equal(_step(other, strided), out)
    np.testing.assert_array_equal(other.state, plain.state)
    short = dict(d, rel_pos_world=d['rel_pos_world'][:3])
    assert _step(other, short) is None
    with pytest.raises(ValueError, match='dt'):
        _step(plain, d, -DT)
    with pytest.raises(ValueError, match='one state per config'):
        cc.AgentBatch(cfgs, [])
