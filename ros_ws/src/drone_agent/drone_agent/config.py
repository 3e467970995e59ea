"""Parameters (payload_common.params, role ``agent``) -> the agent core's configuration.

Pure: the node and the in-process runner both call :func:`build`, so a drone agent is
configured the same way in every mode.
"""
from drone_agent import agent_control as core
from drone_agent import baseline_agent
from drone_agent import link_kf
import numpy as np
from payload_common import amfc, geometry
from payload_common import params as schema
from payload_common import rotors
from payload_common.lockstep import dt_ns_from_rate


def joint_offset(flat: dict, index: int) -> np.ndarray:
    """rho_i of drone ``index`` (1..4) in payload_frd [m] (Assumption-1, geometry)."""
    return geometry.joint_offset(flat['payload.joint_offset_x'], flat['payload.joint_offset_y'],
                                 index)


def amfc_config(gains: dict, name: str, n: int) -> amfc.AmfcConfig:
    return amfc.AmfcConfig(n=n, q=gains[f'{name}.q'], r=gains[f'{name}.r'],
                           gamma1=gains[f'{name}.gamma1'], gamma2=gains[f'{name}.gamma2'],
                           beta1=gains[f'{name}.beta1'], beta2=gains[f'{name}.beta2'])


def _ff(gains: dict, name: str) -> core.FeedForwardConfig:
    return core.FeedForwardConfig(mode=gains[f'{name}.mode'], k1=gains[f'{name}.k1'],
                                  k2=gains[f'{name}.k2'], eps=gains[f'{name}.eps'],
                                  tau=gains[f'{name}.tau'])


def rotor_geometry(flat: dict, index: int):
    """Drone ``index``'s (1..4) rotors as its flight controller knows them (``actuators.*``),
    or None when ``actuators.enabled`` is false (ideal actuators)."""
    if not flat['actuators.enabled']:
        return None
    return rotors.RotorGeometry(layout=flat['actuators.layout'],
                                arm_length=flat['actuators.arm_length'],
                                yaw_coefficient=flat['actuators.yaw_torque_coefficient'],
                                thrust_max=flat['actuators.rotor_thrust_max'][index - 1])


def weight_config(flat: dict, gains: dict):
    """The own-weight feed-forward (``gains.<c>.weight_ff``), or None when off."""
    if not gains['weight_ff']:
        return None
    tm = flat['actuators.motor_time_constant'] if flat['actuators.enabled'] else 0.0
    return core.WeightConfig(tau=gains['weight_ff_tau'], motor_time_constant=tm,
                             gravity=flat['gravity'], inertia=gains['weight_ff_accel'],
                             mass_norm=gains['amfc3_norm_kg'],
                             turn=gains['weight_ff_turn'])


def law(cfg):
    """The core module of a configuration: ``agent_control`` (``paper``, ``tracking``;
    ``agent_compiled`` when ``cfg.backend`` is ``'compiled'``, the same law on a numba
    kernel) or ``baseline_agent`` (``baseline``); all have ``initial_state(cfg)`` and
    ``step(cfg, state, inputs, dt)`` with the same inputs and outputs."""
    if isinstance(cfg, baseline_agent.BaselineAgentConfig):
        return baseline_agent
    if isinstance(cfg, core.AgentConfig):
        if cfg.backend == 'compiled':
            from drone_agent import agent_compiled    # the kernel only where it is used
            return agent_compiled
        return core
    raise ValueError(f'not a drone agent configuration: {cfg!r}')


def build(flat: dict, index: int) -> tuple:
    """Return ``(config, dt [s])`` for drone ``index`` from resolved parameters: an
    ``AgentConfig``, or a ``BaselineAgentConfig`` for ``controller: baseline`` (the only
    configuration that reads an assumed drone mass and inertia; run it with :func:`law`)."""
    flat = schema.resolve(flat, schema.AGENT, strict=False)
    gains = schema.gains_view(flat)
    dt = dt_ns_from_rate(flat['rate_hz']) * 1e-9
    kf = link_kf.LinkKfConfig(link_length=flat['link.length'],
                              rho_payload=joint_offset(flat, index),
                              sigma_pos=max(flat['noise.rel_position_std'], 1e-6),
                              sigma_acc=max(flat['noise.rel_acceleration_std'], 1e-6),
                              sigma_acc_model=gains['kf.sigma_acc_model'],
                              sigma_rate_init=gains['kf.sigma_rate_init'])
    if flat['controller'] == 'baseline':
        return baseline_agent.BaselineAgentConfig(
            kf=kf, k_q=gains['k_q'], k_w=gains['k_w'], k_r=gains['k_r'],
            k_omega=gains['k_omega'], mass=gains['assumed_drone_mass'][index - 1],
            inertia=gains['assumed_drone_inertia_diag'], gravity=flat['gravity'],
            rotors=rotor_geometry(flat, index)), dt
    cfg = core.AgentConfig(kf=kf, k_q=gains['k_q'], amfc3=amfc_config(gains, 'amfc3', 3),
                           amfc4=amfc_config(gains, 'amfc4', 6), ff3=_ff(gains, 'ff3'),
                           ff4_angle=_ff(gains, 'ff4_angle'), ff4_rate=_ff(gains, 'ff4_rate'),
                           u_par_mode=gains['u_par_mode'], rotors=rotor_geometry(flat, index),
                           weight=weight_config(flat, gains), backend=flat['control.backend'])
    return cfg, dt
