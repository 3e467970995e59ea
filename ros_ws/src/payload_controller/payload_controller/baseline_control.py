"""Payload side of the model-based baseline (the scheme of the paper's refs [8], [9]).

Pure (numpy only, no ROS). ``controller: baseline`` selects it (docs/comparison.md). The
problem is split into tracking problems with PD controllers and a pseudo-inverse of the
payload's dynamics; no adaptive term, no formation term, no integral action. Per step:

1. Reference (payload_common.reference) at ``t``: ``p_d, v_d, a_d`` (world_ned), ``R_d``
   (``Phi_d`` Z-Y-X).
2. Position PD with acceleration feed-forward, world_ned [m/s^2]:
   ``a^d = a_d + k_p (p_d - p_o) + k_d (v_d - v_o)``.
3. Attitude PD on SO(3), payload_frd [rad/s^2] (``omega_d = 0``, constant ``R_d``):
   ``e_R = vee(R_d^T R_o - R_o^T R_d) / 2``, ``domega^d = -K_R e_R - K_w omega_o``
   (per-axis diagonal gains; :func:`payload_common.so3.attitude_error`). Global (no Euler
   singularity), and the same error the drones' attitude loop uses
   (:mod:`drone_agent.baseline_agent`).
4. Wrench -> link forces by the plain minimum-norm pseudo-inverse of Lemma-2 (eq. 12):
   ``mu = B^T (B B^T)^-1 (X^d - D)`` (:func:`payload_controller.pinv.solve_min_norm`),
   ``X^d = [a^d; domega^d]``: the payload's model (``m_o``, ``J_o``, joint offsets) only.
   ``q_i^d = -mu_i / |mu_i|``, ``f_i^d = |mu_i|`` (eq. 13). Without the formation rows of
   Lemma-3 the minimum-norm forces of a hover are vertical: the links' desired directions
   do not spread the drones, the drones' separations follow from the actual links.
5. ``dq_i^d``: the filtered backward difference of ``tracking``
   (:func:`payload_controller.payload_control.link_rate_update`, time constant
   ``link_rate_tau``), since the refs' link loop tracks a moving ``q_i^d``.

The drones' mass and inertia are not used here: each drone compensates its own (assumed)
weight and inertia onboard (:mod:`drone_agent.baseline_agent`). Outputs have the type of
the ``paper`` / ``tracking`` controller (:class:`~payload_controller.payload_control.
PayloadControlOutputs`): same node, same topics.
"""
from dataclasses import dataclass

import numpy as np
from payload_common import reference
from payload_common import so3
from payload_common import validate
from payload_common.reference import ReferenceConfig
from payload_controller import payload_control as pc
from payload_controller import pinv
from payload_controller.pinv import PinvConfig


@dataclass(frozen=True, eq=False)
class BaselineControlConfig:
    """Configuration (no defaults: :func:`payload_controller.config.build` makes it from
    ``gains.baseline.*`` of the parameter schema).

    Attributes
    ----------
    pinv : PinvConfig
        Payload model (mass, inertia, joint offsets); its formation distances are unused.
    reference : ReferenceConfig
    kp_pos : float
        Position P gain [1/s^2].
    kd_pos : float
        Velocity D gain [1/s].
    kp_att : (3,) array
        Attitude P gains on ``e_R`` (payload_frd x, y, z) [1/s^2].
    kd_att : (3,) array
        Body-rate D gains [1/s].
    link_rate_tau : float
        Low-pass time constant of ``dq_i^d`` [s].
    """

    pinv: PinvConfig
    reference: ReferenceConfig
    kp_pos: float
    kd_pos: float
    kp_att: np.ndarray
    kd_att: np.ndarray
    link_rate_tau: float

    def __post_init__(self):
        for name, cls in (('pinv', PinvConfig), ('reference', ReferenceConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f'{name} must be a {cls.__name__}')
        for name in ('kp_pos', 'kd_pos', 'link_rate_tau'):
            object.__setattr__(self, name, validate.positive(name, getattr(self, name)))
        for name in ('kp_att', 'kd_att'):
            object.__setattr__(self, name, validate.finite_array(name, getattr(self, name),
                                                                 (3,), positive=True))


@dataclass(frozen=True, eq=False)
class BaselineControlState:
    """State: only the ``dq_i^d`` filter (the PD laws have none).

    Attributes
    ----------
    q_des_prev : (4, 3) array or None
        Previous ``q_i^d`` (world_ned); None before the first step.
    dq_des : (4, 3) array
        Filtered ``dq_i^d`` [1/s].
    """

    q_des_prev: np.ndarray
    dq_des: np.ndarray


def initial_state(cfg: BaselineControlConfig) -> BaselineControlState:
    """No history yet; ``dq_i^d = 0``."""
    del cfg
    return BaselineControlState(q_des_prev=None, dq_des=np.zeros((pinv.N_LINKS, 3)))


def step(cfg: BaselineControlConfig, state: BaselineControlState,
         inputs: pc.PayloadMeasurement, t: float, dt: float) -> tuple:
    """One step (module doc, 1-5). Same signature and outputs as
    :func:`payload_controller.payload_control.step`."""
    dt = validate.check_dt(dt)
    ref = reference.sample(cfg.reference, t)
    r_o = so3.quat_to_rot(inputs.quat_world_payload)
    omega = inputs.omega_body
    acc_des = (ref.acc_world + cfg.kp_pos * (ref.pos_world - inputs.pos_world)
               + cfg.kd_pos * (ref.vel_world - inputs.vel_world))
    e_r = so3.attitude_error(so3.euler_zyx_to_rot(ref.euler_des), r_o)
    domega_des = -cfg.kp_att * e_r - cfg.kd_att * omega
    accel_des = np.concatenate([acc_des, domega_des])
    res = pinv.solve_min_norm(cfg.pinv, r_o, omega, accel_des)
    q_des = res.q_des_world
    dq = state.dq_des
    if state.q_des_prev is not None:
        dq = pc.link_rate_update(cfg.link_rate_tau, state.q_des_prev, q_des, dq, dt)
    links = tuple(pc.LinkSetpoint(q_des_world=q_des[i], dq_des_world=dq[i],
                                  force_des=float(res.force[i])) for i in range(pinv.N_LINKS))
    out = pc.PayloadControlOutputs(links=links, accel_des=accel_des, vel_des_world=ref.vel_world,
                                   omega_des_body=np.zeros(3), ref=ref, pinv=res,
                                   euler=so3.rot_to_euler_zyx(r_o))
    return BaselineControlState(q_des_prev=q_des, dq_des=dq), out
