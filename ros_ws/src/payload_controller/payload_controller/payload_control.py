"""Payload-level controller core (paper Fig. 2, Prop.-4): P loops, AMFC-1/2, extended PINV.

Pure (numpy only, no ROS). One call of :func:`step` per control period:

1. Reference (payload_common.reference) at time ``t``: ``p_d, v_d, a_d`` (world_ned) and the
   constant attitude ``Phi_d``.
2. P loops (Prop.-4): ``v^d = k_p (p_d - p_o) + c_v v_d`` [m/s] (world_ned) and
   ``omega^d = k_a wrap(Phi_d - Phi_o)`` [rad/s] (payload_frd; the paper's small-angle
   P law on the Z-Y-X Euler error).
3. AMFC-1 (Lemma-1, n = 3): ``x = v_o``, ``x_d = v^d`` -> ``u_1`` [m/s^2];
   AMFC-2 (n = 3): ``x = omega_o``, ``x_d = omega^d`` -> ``u_2`` [rad/s^2].
4. ``X^d = [u_1 + c_a a_d; u_2]`` (errata 14: optional reference-acceleration feed-forward).
5. Extended PINV (Lemma-3) -> per link ``q_i^d`` (world_ned), ``f_i^d`` [N] and,
   optionally, ``dq_i^d``.

``c_v`` (``vel_ff_gain``) and ``c_a`` (``acc_ff_gain``) are 0 in the paper's design
(errata 12: a first-order lag behind the reference) and 1 in the ``tracking`` configuration.

``dx_d/dt`` for the AMFCs (errata 9). Default ``dxd_source='analytic'``: ``x_d`` is an
explicit function of the analytic reference and of measured states whose derivatives are
measured too, so the chain rule is exact with no lag and no extra state:
``d v^d/dt = k_p (v_d - v_o) + c_v a_d`` (``dp_o/dt = v_o``) and
``d omega^d/dt = k_a (dPhi_d - W(Phi_o) omega_o)`` with ``dPhi_d = 0``. It carries the
measurement noise of ``v_o`` / ``omega_o`` scaled by ``k_p`` / ``k_a`` (= 1), no more than
``x`` itself. ``dxd_source='levant'`` instead differentiates ``x_d`` numerically with the
authors' super-twisting (Levant) differentiator (:mod:`payload_common.levant`: ``k1 = 10``,
``k2 = 1``, boundary layer ``sat(s / 0.01)``), explicit Euler at ``dt``; it lags, and its
``k2 = 1`` bounds the rate of the estimate.

Only the payload's own sensor data enters (:class:`PayloadMeasurement`), plus time; the
payload's mass, inertia, joint offsets, link length and formation distances are in
:class:`~payload_controller.pinv.PinvConfig`. No drone mass, inertia or position is used.

``dq_i^d`` (optional, ``link_rate_ff=True``): a backward difference of ``q_i^d`` over ``dt``
low-passed with time constant ``link_rate_tau``, projected on the tangent plane of
``q_i^d``; zeros otherwise (and on the first step).
"""
from dataclasses import dataclass
import math

import numpy as np
from payload_common import amfc
from payload_common import levant as levant_diff
from payload_common.levant import LevantConfig, LevantState
from payload_common import reference
from payload_common import so3
from payload_common import validate
from payload_common.params import BACKENDS
from payload_common.reference import ReferenceConfig, ReferenceSample
from payload_controller import pinv
from payload_controller.pinv import PinvConfig, PinvResult


@dataclass(frozen=True, eq=False)
class PayloadControlConfig:
    """Payload controller configuration (no defaults: :func:`payload_controller.config.build`
    makes it from the parameter schema, the one home of every default).

    Attributes
    ----------
    pinv : PinvConfig
        Payload parameters and formation distances (Sec. IV).
    reference : ReferenceConfig
        Payload reference trajectory (world_ned) and attitude.
    k_p : float
        Position P gain [1/s] (Table I: 1).
    k_a : float
        Attitude P gain [1/s] (Table I: 1).
    k_a_yaw : float or None
        Attitude P gain of the yaw axis [1/s]; None: ``k_a`` on all three axes.
    amfc1 : AmfcConfig
        AMFC-1 (velocity, n = 3). Table I with errata 7: beta1 = 1, beta2 = 1.
    amfc2 : AmfcConfig
        AMFC-2 (angular rate, n = 3). Table I with errata 7: beta1 = 1, beta2 = 1e-3.
    vel_ff_gain : float
        ``c_v``, reference-velocity feed-forward in ``x_d`` of AMFC-1 (paper: 0).
    acc_ff_gain : float
        ``c_a``, reference-acceleration feed-forward added to ``X^d(1:3)`` (paper: 0).
    dxd_source : str
        ``'analytic'`` (chain rule, exact) or ``'levant'`` (errata 9); module doc.
    levant : payload_common.levant.LevantConfig
        Differentiator gains for ``dxd_source='levant'``.
    link_rate_ff : bool
        Output a finite-difference ``dq_i^d`` (else zeros).
    link_rate_tau : float
        Low-pass time constant of ``dq_i^d`` [s].
    backend : str
        ``'reference'`` (this module's :func:`step`, the documented form) or ``'compiled'``
        (:mod:`payload_controller.control_compiled`, the numba kernel of the same step;
        equal to round-off); parameter ``control.backend``, chosen by
        :func:`payload_controller.config.law`.
    """

    pinv: PinvConfig
    reference: ReferenceConfig
    k_p: float
    k_a: float
    k_a_yaw: float
    amfc1: amfc.AmfcConfig
    amfc2: amfc.AmfcConfig
    vel_ff_gain: float
    acc_ff_gain: float
    dxd_source: str
    levant: LevantConfig
    link_rate_ff: bool
    link_rate_tau: float
    backend: str = 'reference'

    def __post_init__(self):
        for name, cls in (('pinv', PinvConfig), ('reference', ReferenceConfig),
                          ('amfc1', amfc.AmfcConfig), ('amfc2', amfc.AmfcConfig),
                          ('levant', LevantConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f'{name} must be a {cls.__name__}')
        for name in ('amfc1', 'amfc2'):
            if getattr(self, name).n != 3:
                raise ValueError(f'{name} must have n = 3, got {getattr(self, name).n}')
        for name in ('k_p', 'k_a', 'link_rate_tau'):
            object.__setattr__(self, name, validate.positive(name, getattr(self, name)))
        if self.k_a_yaw is not None:
            object.__setattr__(self, 'k_a_yaw', validate.positive('k_a_yaw', self.k_a_yaw))
        for name in ('vel_ff_gain', 'acc_ff_gain'):
            object.__setattr__(self, name, validate.nonnegative(name, getattr(self, name)))
        validate.one_of('dxd_source', self.dxd_source, ('analytic', 'levant'))
        if not isinstance(self.link_rate_ff, bool):
            raise ValueError(f'link_rate_ff must be a bool, got {self.link_rate_ff!r}')
        validate.one_of('backend', self.backend, BACKENDS)


@dataclass(frozen=True, eq=False)
class PayloadMeasurement:
    """What the payload's own sensor module reports (the only measured input).

    Attributes
    ----------
    pos_world : (3,) array
        Payload CoM position p_o in world_ned [m].
    vel_world : (3,) array
        Payload CoM velocity in world_ned [m/s].
    quat_world_payload : (4,) array
        Attitude ``q_world_payload`` [x, y, z, w] (R_o = R_world_payload).
    omega_body : (3,) array
        Payload angular velocity omega_o in payload_frd [rad/s].
    """

    pos_world: np.ndarray
    vel_world: np.ndarray
    quat_world_payload: np.ndarray
    omega_body: np.ndarray

    def __post_init__(self):
        validate.finite_fields(self.__dict__, _MEAS_FIELDS)


_MEAS_FIELDS = (('pos_world', (3,)), ('vel_world', (3,)), ('quat_world_payload', (4,)),
                ('omega_body', (3,)))


@dataclass(frozen=True, eq=False)
class LinkSetpoint:
    """Per-link set-point sent to drone agent i (index 0..3 = drones 1..4).

    Attributes
    ----------
    q_des_world : (3,) array
        Desired unit link vector q_i^d in world_ned (drone to payload joint), eq. (13).
    dq_des_world : (3,) array
        Its time derivative [1/s] (zeros unless ``link_rate_ff``).
    force_des : float
        Desired link force magnitude f_i^d [N], eq. (13).
    """

    q_des_world: np.ndarray
    dq_des_world: np.ndarray
    force_des: float


@dataclass(frozen=True, eq=False)
class PayloadControlState:
    """Controller state (immutable; a new one per step).

    Attributes
    ----------
    amfc1, amfc2 : AmfcState
        AMFC-1 (velocity) and AMFC-2 (angular rate) states.
    levant : payload_common.levant.LevantState or None
        Differentiator state of ``x_d = [v^d; omega^d]`` (6 channels) for
        ``dxd_source='levant'``; None before the first step or when unused.
    q_des_prev : (4, 3) array or None
        Previous ``q_i^d`` (world_ned) for ``link_rate_ff``.
    dq_des : (4, 3) array
        Filtered ``dq_i^d`` [1/s].
    """

    amfc1: amfc.AmfcState
    amfc2: amfc.AmfcState
    levant: LevantState = None
    q_des_prev: np.ndarray = None
    dq_des: np.ndarray = None


@dataclass(frozen=True, eq=False)
class PayloadControlOutputs:
    """Outputs of one step.

    Attributes
    ----------
    links : tuple of 4 LinkSetpoint
    accel_des : (6,) array
        ``X^d = [ddp_o^d (world_ned) [m/s^2]; domega_o^d (payload_frd) [rad/s^2]]``.
    vel_des_world : (3,) array
        AMFC-1 reference ``v^d`` [m/s].
    omega_des_body : (3,) array
        AMFC-2 reference ``omega^d`` [rad/s].
    ref : ReferenceSample
        The reference at ``t``.
    pinv : PinvResult
        Full PINV result (``mu_world`` (4, 3) [N], ``k`` (2,) [N], ...).
    euler : (3,) array
        Measured payload [phi, theta, psi] [rad].
    """

    links: tuple
    accel_des: np.ndarray
    vel_des_world: np.ndarray
    omega_des_body: np.ndarray
    ref: ReferenceSample
    pinv: PinvResult
    euler: np.ndarray


def initial_state(cfg: PayloadControlConfig) -> PayloadControlState:
    """Errata-10 AMFC initial values; no differentiator or link-rate history yet."""
    return PayloadControlState(amfc1=amfc.initial_state(cfg.amfc1),
                               amfc2=amfc.initial_state(cfg.amfc2),
                               levant=None, q_des_prev=None, dq_des=np.zeros((4, 3)))


def link_rate_update(tau: float, q_des_prev: np.ndarray, q_des: np.ndarray,
                     dq_des: np.ndarray, dt: float) -> np.ndarray:
    """One step of the ``dq_i^d`` filter (module doc): backward difference over ``dt``,
    first-order low-pass (time constant ``tau`` [s]), projected tangent to ``q_i^d``.

    Arrays (4, 3), world_ned; returns the new filtered ``dq_i^d`` [1/s].
    """
    raw = (q_des - q_des_prev) / dt
    dq = dq_des + (dt / (tau + dt)) * (raw - dq_des)
    return dq - np.einsum('ij,ij->i', dq, q_des)[:, None] * q_des  # tangent to |q| = 1


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def step(cfg: PayloadControlConfig, state: PayloadControlState, inputs: PayloadMeasurement,
         t: float, dt: float) -> tuple:
    """Run the payload controller once (module doc).

    Parameters
    ----------
    cfg : PayloadControlConfig
    state : PayloadControlState
        State at the start of the step.
    inputs : PayloadMeasurement
        Payload sensor data sampled at ``t``.
    t : float
        Time since the start of the run [s] (reference time).
    dt : float
        Control period until the next call [s] (5 ms at 200 Hz).

    Returns
    -------
    next_state : PayloadControlState
    outputs : PayloadControlOutputs
    """
    dt = validate.check_dt(dt)
    ref = reference.sample(cfg.reference, t)
    r_o = so3.quat_to_rot(inputs.quat_world_payload)
    euler = so3.rot_to_euler_zyx_values(r_o)
    omega = inputs.omega_body
    # 3-vectors as Python floats (each element the IEEE operation of the NumPy expression it
    # replaces: the same numbers); the matrix product stays NumPy
    vel = inputs.vel_world.tolist()
    pos_d, vel_d, acc_d = ref.pos_world.tolist(), ref.vel_world.tolist(), ref.acc_world.tolist()

    # Prop.-4 P loops.
    k_p, k_a, c_v = cfg.k_p, cfg.k_a, cfg.vel_ff_gain
    vel_des = [k_p * (a - b) + c_v * v
               for a, b, v in zip(pos_d, inputs.pos_world.tolist(), vel_d)]
    e_att = [_wrap(a - b) for a, b in zip(ref.euler_des.tolist(), euler)]
    k_z = k_a if cfg.k_a_yaw is None else cfg.k_a_yaw
    omega_des = [k_a * e_att[0], k_a * e_att[1], k_z * e_att[2]]
    shaped = ref.euler_rate_des is not None      # blended attitude: feed its rates forward
    if shaped:
        omega_des = [a + b for a, b in zip(omega_des, ref.euler_rate_des.tolist())]

    # dx_d/dt (errata 9).
    levant_state = state.levant
    if cfg.dxd_source == 'analytic':
        dvel_des = [k_p * (a - b) + c_v * c for a, b, c in zip(vel_d, vel, acc_d)]
        euler_rates = (so3.euler_rates_matrix(euler) @ omega).tolist()
        domega_des = [-k_a * v for v in euler_rates]
        if cfg.k_a_yaw is not None:
            domega_des[2] = -k_z * euler_rates[2]
        if shaped:
            domega_des = [d + k * r + a for d, k, r, a in zip(
                domega_des, (k_a, k_a, k_z), ref.euler_rate_des.tolist(),
                ref.euler_acc_des.tolist())]
    else:
        x_d = np.array(vel_des + omega_des)
        if levant_state is None:
            levant_state = levant_diff.init(x_d)
        levant_state, dx_d = levant_diff.step(cfg.levant, levant_state, x_d, dt)
        dx_d = dx_d.tolist()
        dvel_des, domega_des = dx_d[:3], dx_d[3:]

    amfc1_state, u1 = amfc.step_values(cfg.amfc1, state.amfc1, vel, vel_des, dvel_des, dt)
    amfc2_state, u2 = amfc.step_values(cfg.amfc2, state.amfc2, omega.tolist(), omega_des,
                                       domega_des, dt)
    c_a = cfg.acc_ff_gain
    accel_des = np.array([u + c_a * a for u, a in zip(u1, acc_d)] + u2)
    vel_des, omega_des, euler = np.array(vel_des), np.array(omega_des), np.array(euler)

    res = pinv.solve(cfg.pinv, r_o, omega, accel_des)
    if not (validate.all_finite(res.force) and validate.all_finite(res.q_des_world)):
        # e.g. a formation separation without solution after a large disturbance: a clear
        # error (the node rejects the sample and keeps its state), never a NaN set-point
        raise ValueError(f'payload controller at t = {t:.3f} s: the PINV gave non-finite '
                         f'link set-points (k = {res.k.tolist()}, accel_des = '
                         f'{accel_des.tolist()})')
    q_des = res.q_des_world

    dq = state.dq_des
    if cfg.link_rate_ff and state.q_des_prev is not None:
        dq = link_rate_update(cfg.link_rate_tau, state.q_des_prev, q_des, dq, dt)
    force = res.force.tolist()
    links = tuple(LinkSetpoint(q_des_world=q_des[i], dq_des_world=dq[i],
                               force_des=force[i]) for i in range(pinv.N_LINKS))
    nxt = PayloadControlState(amfc1=amfc1_state, amfc2=amfc2_state, levant=levant_state,
                              q_des_prev=q_des if cfg.link_rate_ff else None, dq_des=dq)
    out = PayloadControlOutputs(links=links, accel_des=accel_des, vel_des_world=vel_des,
                                omega_des_body=omega_des, ref=ref, pinv=res, euler=euler)
    return nxt, out
