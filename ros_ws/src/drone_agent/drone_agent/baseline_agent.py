"""Drone side of the model-based baseline (the scheme of the paper's refs [8], [9]).

Pure (numpy only, no ROS). ``controller: baseline`` selects it (docs/comparison.md). Unlike
:mod:`drone_agent.agent_control` it uses a model of its own drone: the ASSUMED mass
``m`` and inertia ``J`` (``gains.baseline.assumed_drone_mass`` /
``assumed_drone_inertia_diag``, nominal by default; when the simulated drone differs, this
law is wrong the way a mistuned model is). Per control step (``world_ned`` unless stated):

1. Link direction and rate: the refs assume them measured. Here they come from the same
   onboard link observer as the paper's scheme (Lemma-4, :mod:`drone_agent.link_kf`, on the
   relative position / acceleration with the paper's noise): ``q``, ``dq`` (tangent). Same
   sensors for every scheme, so the comparison is of the control laws.
2. Link PD (desired link acceleration, tangent part):
   ``a_q = k_q (q_d - q) + k_w (dq_d - dq)``,
   ``ddq_d = (I - q q^T) a_q - |dq|^2 q`` (the centripetal part of a unit vector).
3. Drone acceleration that realises it, eq. (27) at the joint, with the payload's
   transmitted ``ddp_o``, ``R_o``, ``w_o``, ``dw_o``:
   ``ddp_d = ddp_o + R_o (dw_o x rho + w_o x (w_o x rho)) - l ddq_d``.
4. Drone force from its link force and its own assumed weight (drone Newton law
   ``m ddp = m G + u + f q``, the link pulls the drone with ``f q``):
   ``u = m (ddp_d - G) - f_d q_d``. With the true mass this makes the tension ``f_d q.q_d``
   and the link's tangent dynamics ``P ddq = P ddq_d + (f_d / (m l)) P q_d``.
5. Attitude: geometric PD on SO(3) (Lee, Leok, McClamroch 2010), the attitude controller
   of the refs' family, chosen over a PD on Euler angles because it needs no small-angle
   assumption and uses the same error everywhere on SO(3): ``b3_d = -u / |u|`` (body +z is
   down, thrust along -z), Z-Y-X yaw ``psi_d = 0`` as eq. (5) of the paper:
   ``b1_d = e2 x b3_d / |.|``, ``b2_d = b3_d x b1_d``,
   ``e_R = vee(R_d^T R - R^T R_d) / 2``, ``Omega_d = 0``:
   ``tau = -J (k_r e_R + k_omega Omega) + Omega x J Omega``;
   thrust ``T = -u . R e3`` (the demand projected on the actual thrust axis).
6. Actuator limits as the paper's agent (:func:`payload_common.rotors.allocate`; no
   integrator, so no anti-windup).

No formation term and no adaptation: this is the refs' scheme, not a variant of the
paper's. Needs ``AgentInputs.acc_payload_world`` (ValueError without it).
"""
from dataclasses import dataclass
import math

from drone_agent import link_kf
from drone_agent.agent_control import AgentInputs, AgentOutputs
import numpy as np
from payload_common import geometry
from payload_common import so3
from payload_common import validate
from payload_common.rotors import allocate, RotorGeometry

THRUST_EPS = 1e-9  # [N] below this |u| the thrust direction is undefined: b3_d = e3
_E1 = np.array([1.0, 0.0, 0.0])
_E2 = np.array([0.0, 1.0, 0.0])
_E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class BaselineAgentConfig:
    """Configuration of one baseline drone (no defaults: :func:`drone_agent.config.build`
    makes it from ``gains.baseline.*``).

    Attributes
    ----------
    kf : link_kf.LinkKfConfig
        Link observer (this drone's ``link_length`` and joint ``rho_payload``).
    k_q : float
        Link direction P gain [1/s^2].
    k_w : float
        Link rate D gain [1/s].
    k_r : float
        Attitude P gain [1/s^2] (on ``e_R``, scaled by ``J``).
    k_omega : float
        Body-rate D gain [1/s].
    mass : float
        Assumed drone mass ``m`` [kg].
    inertia : (3,) array
        Assumed inertia diagonal ``J``, ``drone_<i>/base_link_frd`` [kg m^2].
    gravity : float
        ``g`` [m/s^2] (``G = [0, 0, g]``, NED).
    rotors : RotorGeometry or None
        This drone's rotors; None: ideal actuators.
    """

    kf: link_kf.LinkKfConfig
    k_q: float
    k_w: float
    k_r: float
    k_omega: float
    mass: float
    inertia: np.ndarray
    gravity: float
    rotors: RotorGeometry

    def __post_init__(self):
        if not isinstance(self.kf, link_kf.LinkKfConfig):
            raise ValueError(f'kf must be a LinkKfConfig, got {type(self.kf).__name__}')
        for name in ('k_q', 'k_w', 'k_r', 'k_omega', 'mass', 'gravity'):
            object.__setattr__(self, name, validate.positive(name, getattr(self, name)))
        object.__setattr__(self, 'inertia', validate.finite_array('inertia', self.inertia,
                                                                  (3,), positive=True))
        if self.rotors is not None and not isinstance(self.rotors, RotorGeometry):
            raise ValueError(f'rotors must be a RotorGeometry or None, got {self.rotors!r}')


@dataclass(frozen=True)
class BaselineAgentState:
    """State: the link observer only (the PD laws have none)."""

    kf: link_kf.LinkKfState


def initial_state(cfg: BaselineAgentConfig, joining: bool = False) -> BaselineAgentState:
    """The observer waits for its first measurement. ``joining`` (a restart mid-flight)
    changes nothing here: the baseline is told its mass."""
    return BaselineAgentState(kf=link_kf.initial_state(cfg.kf))


def desired_link_acceleration(q: np.ndarray, dq: np.ndarray, q_des: np.ndarray,
                              dq_des: np.ndarray, k_q: float, k_w: float) -> np.ndarray:
    """Step 2: ``ddq_d = (I - q q^T) (k_q (q_d - q) + k_w (dq_d - dq)) - |dq|^2 q`` [1/s^2]."""
    a_q = k_q * (q_des - q) + k_w * (dq_des - dq)
    return a_q - float(q @ a_q) * q - float(dq @ dq) * q


def drone_force(cfg: BaselineAgentConfig, ddp_des: np.ndarray, q_des: np.ndarray,
                force_des: float) -> np.ndarray:
    """Step 4: ``u = m (ddp_d - G) - f_d q_d`` [N], world_ned."""
    return cfg.mass * (ddp_des - np.array([0.0, 0.0, cfg.gravity])) - force_des * q_des


def desired_rotation(u_world: np.ndarray) -> np.ndarray:
    """Step 5: ``R_d = [b1_d, b2_d, b3_d]`` (columns in world_ned) with ``b3_d = -u / |u|``
    and Z-Y-X yaw 0, as eq. (5): ``b1_d = e2 x b3_d / |.|`` (no world-y component),
    ``b2_d = b3_d x b1_d``. ``|u|`` below :data:`THRUST_EPS`: level (``b3_d = e3``); a
    thrust along +-e2 (roll of 90 deg, no yaw-free frame) keeps ``b1_d = e1``."""
    norm = math.sqrt(float(u_world @ u_world))
    b3 = _E3 if norm < THRUST_EPS else -u_world / norm
    b1 = so3.cross(_E2, b3)
    n1 = math.sqrt(float(b1 @ b1))
    b1 = _E1 if n1 < 1e-9 else b1 / n1
    return np.column_stack([b1, so3.cross(b3, b1), b3])


def attitude_torque(cfg: BaselineAgentConfig, r_des: np.ndarray, r: np.ndarray,
                    omega: np.ndarray) -> np.ndarray:
    """Step 5: ``tau = -J (k_r e_R + k_omega Omega) + Omega x J Omega`` [N m], body FRD."""
    e_r = so3.attitude_error(r_des, r)
    j_omega = cfg.inertia * omega
    return -cfg.inertia * (cfg.k_r * e_r + cfg.k_omega * omega) + so3.cross(omega, j_omega)


def step(cfg: BaselineAgentConfig, state: BaselineAgentState, inputs: AgentInputs,
         dt: float) -> tuple:
    """One control step (module doc, 1-6); same inputs and outputs as
    :func:`drone_agent.agent_control.step`."""
    dt = validate.check_dt(dt)
    if inputs.acc_payload_world is None:
        raise ValueError('the baseline needs the payload acceleration (acc_payload_world)')
    kf_state, est = link_kf.step(cfg.kf, state.kf, inputs.rel_pos_world, inputs.rel_acc_world,
                                 inputs.R_world_payload, inputs.omega_payload_frd,
                                 inputs.domega_payload_frd, dt)
    q, dq = est.q_unit, est.dq_tangent
    q_des = inputs.q_des_world / math.sqrt(float(inputs.q_des_world @ inputs.q_des_world))
    ddq_des = desired_link_acceleration(q, dq, q_des, inputs.dq_des_world, cfg.k_q, cfg.k_w)
    ddp_des = geometry.drone_accelerations(inputs.acc_payload_world, inputs.R_world_payload,
                                           inputs.omega_payload_frd, inputs.domega_payload_frd,
                                           cfg.kf.rho_payload, cfg.kf.link_length, ddq_des)
    u_world = drone_force(cfg, ddp_des, q_des, inputs.force_des)
    r = inputs.R_world_drone
    r_des = desired_rotation(u_world)
    thrust = -float(u_world @ r[:, 2])
    torque = attitude_torque(cfg, r_des, r, inputs.omega_drone_frd)
    saturated = (False, False, False, False)
    if cfg.rotors is not None:
        alloc = allocate(cfg.rotors, thrust, torque)
        thrust, torque, saturated = alloc.thrust, alloc.torque, alloc.saturated
    out = AgentOutputs(thrust=thrust, torque_body=torque, q_hat=q, dq_hat=dq, u_world=u_world,
                       Phi_d=so3.rot_to_euler_zyx(r_des), saturated=saturated)
    return BaselineAgentState(kf=kf_state), out
