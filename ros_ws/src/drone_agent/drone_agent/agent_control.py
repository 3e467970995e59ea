"""Onboard control law of one drone: link loop, AMFC-3, eq. (4)-(5), AMFC-4 (paper Fig. 2).

Everything here uses only what drone ``i`` has onboard: its relative position / acceleration
to the payload, what the payload transmits (``R_o``, ``w_o``, ``dw_o``), its own IMU
(``R_world_drone``, body rates) and its link set-point ``(q_i^d, dq_i^d, f_i^d)`` from the
payload controller. No drone mass or inertia, no other drone, no absolute drone position.

Per control step (``world_ned`` unless stated; ``q = q_hat / |q_hat|``, ``P_q = I - q q^T``):

1. Link observer (Lemma-4, :mod:`drone_agent.link_kf`): ``q_hat``, ``dq_hat``, used
   renormalised: ``q`` and ``dq = P_q dq_hat``.
2. Link loop (Prop.-4, gain ``k_q``): ``dq_ref = P_q (dq_des + k_q (q_des - q))``. The
   projection keeps the reference tangent to the sphere (``q . dq = 0``): the component along
   ``q`` cannot be produced by ``u_perp`` and would only wind up the AMFC-3 integrators.
3. AMFC-3 (Lemma-1, ``n = 3``, ``x = dq``, ``x_d = dq_ref``) gives ``N_i``. Errata 5: the
   corrected eq. (1) gives ``ddq = (1/l) P_q (ddp_joint - G) - u_perp / (m l) - |w|^2 q``,
   so with the model-free ``B = +I`` the output enters as ``u_perp = -P_q N_i``.
4. Parallel force. The link pulls the payload with ``mu_i = -f_i q_i`` (Def.-2); the drone's
   force along the link is ``q^T u`` and the tension is ``f_i = -q^T u + m_i q^T (ddp_i - G)``
   (drone Newton law with the link force ``+f_i q_i`` on the drone), so a tension ``f_i^d``
   needs ``u_par = -f_i^d q`` (the drone weight is not known onboard: the payload controller's
   integral action takes it up, errata 13). ``u_par_mode='projected'`` (the literal eq. 2
   reading, which ``tests/test_closed_loop.py`` shows diverges) uses the component of the
   desired link force along the actual link, ``u_par = q q^T mu_i^d = -f_i^d (q . q_des) q``
   (as refs [8], [9]; ``q . q_des`` clipped at 0 so the drone never pushes);
   ``'along_link'`` uses ``-f_i^d q``; ``'desired'`` (both parameter gain sets,
   docs/decisions.md "u_par") pulls along the *desired* link, ``u_par = -f_i^d q_des``.

   Why ``'desired'``: the drone sits *above* its joint, so in the perpendicular dynamics
   ``m l P ddq = m P (ddp_joint - G) - u_perp`` its own weight is an inverted-pendulum
   stiffness ``+g cos(alpha) / l`` (``~ 4.75 1/s^2``, destabilising). A pull along the
   *actual* link (``'projected'``, ``'along_link'``) rotates with the link and has no
   perpendicular component, so the only restoring action left is AMFC-3, whose model-free
   ``B = I`` overestimates the true input gain ``1/(m_i l)`` (0.5 at 1 kg, 0.33 at 1.5 kg):
   the linearised link loop (AMFC-3 with ``p = sqrt(2)``, ``k_q = 10``, analytic ff3) has
   a pair at ~1.35 rad/s with damping 0.31 at 1 kg, 0.18 at 1.3 kg, 0.10 at 1.5 kg, which
   couples with the payload velocity loop (same frequency) into the slowly growing swing
   seen in closed loop. Pulling along ``q_des`` keeps the tension's restoring stiffness:
   for ``q = q_des + d`` the pull has the perpendicular part ``+f_d d`` relative to ``q``,
   i.e. ``P ddq ~ -(f_d / (m l)) (q - q_des)`` (``~ 6.4 1/s^2`` at 5 kg, growing with the
   load), which turns the inverted pendulum into a hanging one about ``q_des``. At
   ``q = q_des`` all modes give the same force, so the set-point is unchanged.
5. Eq. (4) ``u = u_par + u_perp``; ``T = |u|``. Eq. (5) with errata 2, the exact inverse of
   ``u = -T R(phi, theta, 0) e3 = -T [c_phi s_theta, -s_phi, c_phi c_theta]``:
   ``phi_d = arcsin(u(2) / T)``, ``theta_d = atan2(-u(1), -u(3))`` (= ``arctan(u(1)/u(3))``
   for ``u(3) < 0``, i.e. thrust up in NED), ``psi_d = 0``.
6. AMFC-4 (errata 8): one six-channel AMFC on ``x = [Phi; Omega]``,
   ``x_d = [Phi_d; u4(1:3)]``, ``tau = u4(4:6)`` with diagonal gains. Being diagonal it is
   exactly two three-channel AMFCs run in sequence (angles, then rates with the angle
   output as the body-rate reference, same step); ``cfg.amfc4`` holds the six-channel gains
   and is split once at construction.

7. Actuator limits (``cfg.rotors``, the flight controller's knowledge of its own rotors:
   layout, arm, ``f_max``, drag coefficient -- not the vehicle's mass or inertia). The
   request ``(T, tau)`` goes through the same saturating allocation as the vehicle's mixer
   (:func:`payload_common.rotors.allocate`: thrust, then roll/pitch, yaw first given up),
   and the agent commands what the rotors can deliver. Anti-windup (conditional
   integration, :func:`payload_common.amfc.step` ``hold``) on the axes that were cut:

   * AMFC-4 rate channel ``j`` (body roll, pitch, yaw) holds its integrators when axis
     ``j`` was cut and its error ``e_j = Omega_ref_j - Omega_j`` has the sign of the cut
     ``tau_j - tau_applied_j`` (integrating would push further into the limit);
   * AMFC-4 angle channel ``j`` holds under the same condition on its own error (its
     output is the rate reference of the saturated loop: the cascade's outer integrator);
   * AMFC-3 holds all channels while the thrust or roll/pitch is cut (the link loop acts
     through the thrust vector, whose size or turn is then limited).

   ``cfg.rotors = None``: no limit, no hold (ideal actuators, the former behaviour).

8. Own-weight feed-forward (``cfg.weight``, ``tracking``; docs/decisions.md section 12).
   The PINV sizes the link forces for the payload alone, so with step 4 nobody carries the
   drone's own weight until AMFC-1 has integrated it from the payload's fall (the 26 cm
   start-up sag, errata 13) and AMFC-3 from the link's swing (its perpendicular part; the
   A-hat drift of section 7). The agent estimates its weight onboard instead of being told
   its mass: a massless link pushes only along itself, so the drone's Newton law
   perpendicular to the link is free of the unknown tension,
   ``P_q u = m P_q (ddp_i - G)``, with ``u = -T R_world_drone e3`` the force its rotors
   produced (the IMU attitude, the thrust the motors delivered: the command through the
   first-order motor model ``tau_m`` the flight controller knows) and
   ``ddp_i = (ddp_i - ddp_o) + ddp_o`` from its relative acceleration and the payload's
   transmitted acceleration. The regressor ``P_q (ddp_i - G)`` contains ``-P_q G``,
   ``g sin(alpha)`` = 2.45 m/s^2 in the paper's formation, so it is excited in hover.
   Least squares with exponential forgetting (time constant ``tau_w``):
   ``S_yp <- l S_yp + y.p``, ``S_pp <- l S_pp + p.p``, ``m_hat = S_yp / S_pp``
   (``y = P_q u``, ``p = P_q (ddp_i - G)``, ``l = exp(-dt / tau_w)``), and the command gets
   ``u <- u + m_hat (ddp_o - G)``: its weight, and (``inertia``) the force that
   accelerates its own mass with the payload, which the PINV (sized for the payload) does
   not provide either -- the drones' share of errata 14's ``m_o / (m_o + sum m_i)``
   under-response, so ``tracking`` no longer needs the ``c_a`` feed-forward. Bumpless
   take-over: when the agent starts, its motors deliver the hover collective ``T_0`` of
   the flight controller it takes over from, which it does not know (it is ``m g``-sized:
   telling it would tell the mass). ``T_0`` is the second unknown of the least squares:
   the delivered thrust is the motor model's response to the commands plus
   ``coef_k T_0`` (``coef`` = 1 at the take-over, then decaying with ``tau_m``), and
   step 0's hover sample and the first commands determine both. Before, the first
   command was taken as delivered at once: the first samples then underestimated the
   mass by 25-40 % for ~0.2 s (the command lacked the weight the rotors were still
   delivering), so mixed drones sagged unequally at the start, the payload tilted,
   AMFC-2 wound up and the lightest, slowest drone's link flipped (mixes 5 and 23 of
   tools/robustness.py, 1.5-1.7 s; docs/decisions.md section 12, "Mechanism"). Until
   both unknowns are determined (step 0) ``m_hat = 0``. Without the payload's acceleration
   (``acc_payload_world = None``) the estimate is kept and only the weight is added.
   **Joining a flight under way** (a respawned agent, docs/realtime.md): there is no hover
   sample, and ``m_hat = 0`` in the first command drops the drone's weight from it (thrust
   14.5 N against 22.4 N of hover in a kill flight) and turns the attitude set-point by
   the link's tilt, so its AMFC-4 answers with torques of several N m and the step goes
   to every agent through the payload's acceleration (tools/agent_outage.py: 29 of 90
   restarts lost). But the drone's own flight controller still flies the last command of
   the agent that died, so the drone's thrust axis ``b = -R e3`` (the IMU) is where that
   agent's ``u`` pointed. The first command of a joining agent takes the ``m_hat`` that
   puts its own ``u = u_link + m_hat a`` (``a`` the weight term's acceleration,
   ``ddp_o + a_turn - G``) on that axis, least squares perpendicular to ``b``
   (:func:`take_over_mass`); from the next step the least squares take over as at a start
   (the first command's known part determines both unknowns). Same 90 restarts: none
   lost. Onboard only: the IMU attitude, the link estimate and the transmitted payload
   state; no mass is told. Where the axis does not tell (``|P_b a| < 0.05 g``: a drone
   level within ~3 deg) the first command keeps ``m_hat = 0`` as before.

9. AMFC-3 input gain (``cfg.weight.mass_norm`` = ``m_n`` > 0, ``tracking``; docs/decisions.md
   section 12, "Mechanism"). Lemma-1 is model-free with ``B = I``, but the link plant of
   step 3 has the input gain ``1 / (m_i l)``: Table I's AMFC-3 acts, through ``N_i``, on a
   link loop whose gain falls with the drone's unknown mass. With the own weight carried
   (step 8) that loop alone has to turn the link after ``q_i^d``, and the heavy drones'
   slower link loop let the payload's lateral mode (payload translation against the
   links' sideways swing, ~5 rad/s) grow: linearised at hover, 1.5 kg drones
   ``s = +0.21 +- 5.1j`` 1/s, 1.3 kg ``+0.002``, 1.0 kg stable. The agent scales the AMFC-3
   output by its onboard estimate, ``u_perp = -(m_hat / m_n) P_q N_i``, so every drone's
   link loop has the gain of the ``m_n`` drone Table I was set for (the paper's 1 kg).
   Before the first estimate (``m_hat = 0``) the output is unscaled.

10. Own rotational inertia (``cfg.weight.turn``, ``tracking``; docs/decisions.md section 12,
    "Yaw"). Step 8 carries the drone's mass as it translates with the payload; as the
    payload turns, the drone, ``r_i = R_o rho_i - l q_i`` from the payload centre (eq. 25),
    also has to accelerate by ``a_i = dw x r_i + w x (w x r_i)`` (``w = R_o w_o``,
    ``dw = R_o dw_o``: eq. 27 for a link that keeps its direction in ``payload_frd``,
    :func:`payload_common.geometry.rigid_turn_acceleration`). Without it that force comes
    out of the link tension, so the payload's rotation sees the drones' inertia about it,
    ``sum m_i |r_i x e|^2`` (~9 kg m^2 about the yaw axis in the paper's formation,
    against ``J_o`` = 0.83 kg m^2 the PINV sizes the torque for: the rotational form of
    errata 14). The agent adds ``m_hat a_i``, from what it has onboard: the transmitted
    ``w_o``, ``dw_o``, ``R_o``, the payload geometry it is configured with (``rho_i``,
    ``l``) and its own link estimate ``q``; never its true mass or position.

The thrust ``T`` [N] is applied by the vehicle along its *actual* body ``-z`` axis; the
torque ``tau`` [N m] is in ``drone_<i>/base_link_frd``.

Feed-forward ``dx_d`` (errata 9; Lemma-1 needs it, the paper does not say where it comes
from). Each AMFC has its own :class:`FeedForwardConfig`:

* ``'analytic'`` (AMFC-3 only, default there): the time derivative of step 2 with
  ``d(dq_des)/dt = 0``: ``d/dt dq_ref = -(dq (q.w) + q (dq.w)) + k_q P_q (dq_des - dq)``,
  ``w = dq_des + k_q (q_des - q)``. It is built from the filter's smooth ``dq``, so it adds
  the ``k_q`` rate damping of the link without differentiating noise.
* ``'levant'``: first-order super-twisting (Levant) differentiator of
  :mod:`payload_common.levant` (the project's one; ``s = z0 - f``,
  ``v = z1 - k1 |s|^1/2 sat(s/eps)``, ``dz0 = v``, ``dz1 = -k2 sat(s/eps)``, output ``v``,
  explicit Euler); the authors' constants ``k1 = 10``, ``k2 = 1``, ``eps = 0.01``.
  Default for the AMFC-4 angle channels (``dPhi_d/dt``), which the attitude loop needs to
  keep up with the links (inverted-pendulum-like, ``sqrt(g/l) ~ 2.2 rad/s``).
* ``'filtered'``: dirty derivative of the first-order low-pass ``z0`` (time constant
  ``tau``, exact step ``z0 <- f + (z0 - f) exp(-dt/tau)``); the output
  ``(f - z0) (1 - exp(-dt/tau)) / dt`` (-> ``(f - z0) / tau`` as ``dt -> 0``) is exact on
  ramps.
* ``'none'``: zero. Default for the AMFC-4 rate channels: differentiating the rate
  reference (itself built from estimates) makes the torques chatter; that loop is fast
  anyway (small inertia, ``gamma = 1e3``).

The differentiators start at the first sample (zero output on the first call).
"""
from dataclasses import dataclass, field, replace
import math

from drone_agent import link_kf
import numpy as np
from payload_common import amfc, geometry
from payload_common import levant as levant_diff
from payload_common import validate
from payload_common.rotors import allocate, RotorGeometry
from payload_common.so3 import rot_to_euler_zyx_values
from payload_common.validate import check_dt, positive

FF_MODES = ('none', 'analytic', 'levant', 'filtered')
U_PAR_MODES = ('projected', 'along_link', 'desired')
BACKENDS = ('compiled', 'reference')   # payload_common.params.BACKENDS (a test holds them)
THRUST_EPS = 1e-9  # [N] below this |u| the direction of eq. (5) is undefined: Phi_d = 0


def _sub_amfc(cfg: amfc.AmfcConfig, sl: slice) -> amfc.AmfcConfig:
    return amfc.AmfcConfig(n=3, q=cfg.q[sl], r=cfg.r[sl], gamma1=cfg.gamma1[sl],
                           gamma2=cfg.gamma2[sl], beta1=cfg.beta1, beta2=cfg.beta2)


@dataclass(frozen=True)
class FeedForwardConfig:
    """How the reference derivative ``dx_d`` of one AMFC is obtained (module doc).

    Attributes
    ----------
    mode : str
        ``'none'``, ``'analytic'`` (AMFC-3 only), ``'levant'`` or ``'filtered'``.
    k1 : float
        Levant square-root gain [unit^1/2 / s].
    k2 : float
        Levant integral gain [unit / s^2].
    eps : float
        Levant boundary layer: ``sign`` becomes ``sat(s / eps)`` [unit of the signal].
    tau : float
        Time constant of the filtered derivative [s].
    levant : payload_common.levant.LevantConfig
        Derived (not an init argument): ``(k1, k2, eps)``.
    """

    mode: str
    k1: float
    k2: float
    eps: float
    tau: float

    levant: levant_diff.LevantConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        validate.one_of('mode', self.mode, FF_MODES)
        for name in ('k1', 'k2', 'eps', 'tau'):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, 'levant', levant_diff.LevantConfig(self.k1, self.k2, self.eps))


@dataclass(frozen=True)
class WeightConfig:
    """Own-weight estimate (module doc, step 8).

    Attributes
    ----------
    tau : float
        Forgetting time constant of the least squares [s], > 0.
    motor_time_constant : float
        The motors' first-order time constant [s], >= 0, to predict the delivered thrust.
    gravity : float
        ``g`` [m/s^2] (``G = [0, 0, g]``, world_ned).
    inertia : bool
        Also carry the drone's own inertia as it moves with the payload,
        ``u += m_hat ddp_o`` (transmitted payload acceleration).
    mass_norm : float
        ``m_n`` [kg] of the AMFC-3 input-gain normalisation (module doc, step 9),
        ``u_perp = -(m_hat / m_n) P_q N_i``; 0: off (``B = I`` as in the paper).
    turn : bool
        Also carry the drone's own inertia as it turns with the payload (module doc,
        step 10), ``u += m_hat (dw x r_i + w x (w x r_i))``, ``r_i = R_o rho_i - l q_i``.
    """

    tau: float
    motor_time_constant: float
    gravity: float
    inertia: bool
    mass_norm: float
    turn: bool

    def __post_init__(self):
        object.__setattr__(self, 'mass_norm', validate.nonnegative('mass_norm', self.mass_norm))
        object.__setattr__(self, 'tau', positive('tau', self.tau))
        object.__setattr__(self, 'motor_time_constant',
                           validate.nonnegative('motor_time_constant', self.motor_time_constant))
        object.__setattr__(self, 'gravity', validate.positive('gravity', self.gravity))
        object.__setattr__(self, 'inertia', bool(self.inertia))
        object.__setattr__(self, 'turn', bool(self.turn))


@dataclass(frozen=True)
class WeightState:
    """Least-squares sums, estimates and motor prediction of the weight estimate.

    The unknowns are ``m`` and the collective ``T_0`` the motors deliver when the agent
    takes over (module doc, step 8): each sample's force is
    ``(thrust_est + coef T_0) g``, ``g = P_q (-R e3)``.

    Attributes
    ----------
    s_pp, s_pg, s_gg, s_py, s_gy : float
        Forgetting sums of the normal equations (``p = P_q (ddp_i - G)``, ``y`` the known
        part of the force) [m^2/s^4], [m/s^2], [-], [N m/s^2], [N].
    mass : float
        ``m_hat`` [kg] (0 until the estimate is determined).
    thrust0 : float
        ``T_0`` estimate [N] (0 until determined).
    thrust_est : float
        Known part of the predicted delivered thrust, mean over the last period [N]
        (the motor model started from 0).
    thrust_end : float
        Known part at the end of the last period [N].
    coef, coef_end : float
        Coefficient of ``T_0`` in the delivered thrust over the last period and at its end
        [-] (1 before the first command: the motors hold ``T_0``).
    joining : bool
        The agent joins a flight under way (a restart: :func:`initial_state` with
        ``joining=True``): its first command takes ``m_hat`` from the drone's attitude
        (:func:`take_over_mass`, module doc step 8). Cleared by the first step.
    """

    s_pp: float = 0.0
    s_pg: float = 0.0
    s_gg: float = 0.0
    s_py: float = 0.0
    s_gy: float = 0.0
    mass: float = 0.0
    thrust0: float = 0.0
    thrust_est: float = 0.0
    thrust_end: float = 0.0
    coef: float = 1.0
    coef_end: float = 1.0
    joining: bool = False


@dataclass(frozen=True)
class AgentConfig:
    """Configuration of one drone agent (no defaults: :func:`drone_agent.config.build` makes
    it from the parameter schema, the one home of every default).

    Attributes
    ----------
    kf : link_kf.LinkKfConfig
        Link observer, including this drone's ``link_length`` [m] and joint offset
        ``rho_payload`` (``payload_frd``, [m]) (Lemma-4).
    k_q : float
        Link attitude gain [1/s] (Table I: 10).
    amfc3 : amfc.AmfcConfig
        AMFC-3 gains, ``n = 3`` (Table I).
    amfc4 : amfc.AmfcConfig
        AMFC-4 gains, ``n = 6`` on ``[Phi; Omega]`` (Table I, errata 8).
    ff3, ff4_angle, ff4_rate : FeedForwardConfig
        ``dx_d`` of AMFC-3, of the AMFC-4 angle channels and of its rate channels.
    u_par_mode : str
        ``'projected'``, ``'along_link'`` or ``'desired'`` (module doc, step 4).
    rotors : payload_common.rotors.RotorGeometry or None
        This drone's rotors (module doc, step 7); None: ideal actuators.
    weight : WeightConfig or None
        Own-weight feed-forward (module doc, step 8); None: off (the paper).
    backend : str
        ``'reference'`` (this module's :func:`step`) or ``'compiled'``
        (:mod:`drone_agent.agent_compiled`, the same law on a numba kernel, equal to
        round-off); :func:`drone_agent.config.law` picks the module (``control.backend``).
    amfc4_angle, amfc4_rate : amfc.AmfcConfig
        Derived (not init arguments): the two diagonal halves of ``amfc4``.
    """

    kf: link_kf.LinkKfConfig
    k_q: float
    amfc3: amfc.AmfcConfig
    amfc4: amfc.AmfcConfig
    ff3: FeedForwardConfig
    ff4_angle: FeedForwardConfig
    ff4_rate: FeedForwardConfig
    u_par_mode: str
    rotors: RotorGeometry
    weight: WeightConfig
    backend: str = 'reference'
    amfc4_angle: amfc.AmfcConfig = field(init=False, repr=False, compare=False)
    amfc4_rate: amfc.AmfcConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.kf, link_kf.LinkKfConfig):
            raise ValueError(f'kf must be a LinkKfConfig, got {type(self.kf).__name__}')
        object.__setattr__(self, 'k_q', positive('k_q', self.k_q))
        for name, n in (('amfc3', 3), ('amfc4', 6)):
            val = getattr(self, name)
            if not isinstance(val, amfc.AmfcConfig) or val.n != n:
                raise ValueError(f'{name} must be an AmfcConfig with n = {n}, got {val!r}')
        for name in ('ff3', 'ff4_angle', 'ff4_rate'):
            val = getattr(self, name)
            if not isinstance(val, FeedForwardConfig):
                raise ValueError(f'{name} must be a FeedForwardConfig, got {val!r}')
            if name != 'ff3' and val.mode == 'analytic':
                raise ValueError(f"{name}.mode 'analytic' exists only for ff3")
        validate.one_of('u_par_mode', self.u_par_mode, U_PAR_MODES)
        validate.one_of('backend', self.backend, BACKENDS)
        if self.rotors is not None and not isinstance(self.rotors, RotorGeometry):
            raise ValueError(f'rotors must be a RotorGeometry or None, got {self.rotors!r}')
        if self.weight is not None and not isinstance(self.weight, WeightConfig):
            raise ValueError(f'weight must be a WeightConfig or None, got {self.weight!r}')
        object.__setattr__(self, 'amfc4_angle', _sub_amfc(self.amfc4, slice(0, 3)))
        object.__setattr__(self, 'amfc4_rate', _sub_amfc(self.amfc4, slice(3, 6)))

    @property
    def link_length(self) -> float:
        """``l`` [m] (from ``kf``)."""
        return self.kf.link_length

    @property
    def rho_payload(self) -> np.ndarray:
        """``rho_i`` of this drone, ``payload_frd`` [m] (from ``kf``)."""
        return self.kf.rho_payload


@dataclass(frozen=True)
class DiffState:
    """State of one three-channel differentiator.

    Attributes
    ----------
    z0 : (3,) array or list of 3 floats
        Tracked signal (Levant) or low-passed signal (filtered); :func:`step` keeps lists
        (the next step reads them as they are, no array in between).
    z1 : (3,) array or list of 3 floats
        Derivative estimate (Levant only).
    initialized : bool
        False until the first sample.
    """

    z0: np.ndarray
    z1: np.ndarray
    initialized: bool


@dataclass(frozen=True)
class AgentState:
    """State of one drone agent (immutable).

    Attributes
    ----------
    kf : link_kf.LinkKfState
    amfc3 : amfc.AmfcState
        ``n = 3``.
    amfc4_angle, amfc4_rate : amfc.AmfcState
        The angle and rate halves of the six-channel AMFC-4 state (``n = 3`` each).
    ff3, ff4_angle, ff4_rate : DiffState
    weight : WeightState
    """

    kf: link_kf.LinkKfState
    amfc3: amfc.AmfcState
    amfc4_angle: amfc.AmfcState
    amfc4_rate: amfc.AmfcState
    ff3: DiffState
    ff4_angle: DiffState
    ff4_rate: DiffState
    weight: WeightState = WeightState()


_INPUT_SHAPES = (
    ('rel_pos_world', (3,)), ('rel_acc_world', (3,)), ('R_world_payload', (3, 3)),
    ('omega_payload_frd', (3,)), ('domega_payload_frd', (3,)), ('R_world_drone', (3, 3)),
    ('omega_drone_frd', (3,)), ('q_des_world', (3,)), ('dq_des_world', (3,)),
)
_INPUT_SHAPES_ACC = (('acc_payload_world', (3,)),) + _INPUT_SHAPES


@dataclass(frozen=True)
class AgentInputs:
    """Onboard data of one drone for one control step.

    Attributes
    ----------
    rel_pos_world : (3,) array
        ``p_i - p_o``, ``world_ned`` [m] (relative measurement, noisy).
    rel_acc_world : (3,) array
        ``ddp_i - ddp_o``, ``world_ned`` [m/s^2] (relative measurement, noisy).
    R_world_payload : (3, 3) array
        ``R_o`` (transmitted by the payload).
    omega_payload_frd : (3,) array
        ``w_o``, ``payload_frd`` [rad/s] (transmitted).
    domega_payload_frd : (3,) array
        ``dw_o``, ``payload_frd`` [rad/s^2] (transmitted).
    R_world_drone : (3, 3) array
        ``R_world_drone`` from the drone's IMU.
    omega_drone_frd : (3,) array
        ``Omega_i``, body rates, ``drone_<i>/base_link_frd`` [rad/s].
    q_des_world : (3,) array
        ``q_i^d`` (eq. 13), ``world_ned`` [-]; non-zero, normalised in :func:`step`.
    dq_des_world : (3,) array
        ``dq_i^d/dt``, ``world_ned`` [1/s] (zeros if not available).
    force_des : float
        ``f_i^d >= 0`` (eq. 13) [N].
    acc_payload_world : (3,) array or None
        ``ddp_o``, ``world_ned`` [m/s^2] (transmitted in the payload's state). Read by the
        own-weight estimate (step 8) and by the model-based baseline
        (:mod:`drone_agent.baseline_agent`); None: not given.
    """

    rel_pos_world: np.ndarray
    rel_acc_world: np.ndarray
    R_world_payload: np.ndarray
    omega_payload_frd: np.ndarray
    domega_payload_frd: np.ndarray
    R_world_drone: np.ndarray
    omega_drone_frd: np.ndarray
    q_des_world: np.ndarray
    dq_des_world: np.ndarray
    force_des: float
    acc_payload_world: np.ndarray = None

    def __post_init__(self):
        # every array in one validate call (this runs four times per control step); the
        # optional acc_payload_world first, as before (the first error is the same)
        d = self.__dict__
        validate.finite_fields(d, _INPUT_SHAPES if d['acc_payload_world'] is None
                               else _INPUT_SHAPES_ACC)
        d['force_des'] = validate.nonnegative('force_des', d['force_des'])
        q0, q1, q2 = d['q_des_world'].tolist()   # |q|^2 > 0 (the sum of squares' sign)
        if not q0 * q0 + q1 * q1 + q2 * q2 > 0.0:
            raise ValueError('q_des_world must be non-zero')


@dataclass(frozen=True)
class AgentOutputs:
    """Commands and diagnostics of one step.

    Attributes
    ----------
    thrust : float
        ``T_i = |u_i|`` [N], along the drone's actual body ``-z``.
    torque_body : (3,) array
        ``tau_i``, ``drone_<i>/base_link_frd`` [N m].
    q_hat : (3,) array
        Unit link estimate, ``world_ned`` [-].
    dq_hat : (3,) array
        Tangent link-rate estimate, ``world_ned`` [1/s].
    u_world : (3,) array
        ``u_i`` of eq. (4), ``world_ned`` [N].
    Phi_d : (3,) array
        ``[phi_d, theta_d, psi_d]`` of eq. (5) [rad].
    saturated : tuple of 4 bool
        The request was cut on (thrust, roll, pitch, yaw) by the rotor limits (step 7).
    mass_est : float
        Own-weight estimate ``m_hat`` [kg] (step 8; 0 when off).
    """

    thrust: float
    torque_body: np.ndarray
    q_hat: np.ndarray
    dq_hat: np.ndarray
    u_world: np.ndarray
    Phi_d: np.ndarray
    saturated: tuple = (False, False, False, False)
    mass_est: float = 0.0


def initial_diff_state() -> DiffState:
    """Uninitialised differentiator (set from its first sample)."""
    return DiffState(z0=np.zeros(3), z1=np.zeros(3), initialized=False)


def initial_state(cfg: AgentConfig, joining: bool = False) -> AgentState:
    """Initial agent state: filter waits for its first measurement; AMFCs per errata 10.
    ``joining``: the agent joins a flight under way (a restart; module doc, step 8)."""
    return AgentState(kf=link_kf.initial_state(cfg.kf), weight=WeightState(joining=joining),
                      amfc3=amfc.initial_state(cfg.amfc3),
                      amfc4_angle=amfc.initial_state(cfg.amfc4_angle),
                      amfc4_rate=amfc.initial_state(cfg.amfc4_rate),
                      ff3=initial_diff_state(), ff4_angle=initial_diff_state(),
                      ff4_rate=initial_diff_state())


def differentiate(cfg: FeedForwardConfig, state: DiffState, signal: np.ndarray,
                  dt: float) -> tuple:
    """One step of the configured differentiator (module doc), three channels.

    Parameters
    ----------
    cfg : FeedForwardConfig
        ``mode`` must be ``'levant'``, ``'filtered'`` or ``'none'``.
    state : DiffState
    signal : (3,) array
        Sample ``f(t_k)`` (any unit).
    dt : float
        [s].

    Returns
    -------
    next_state : DiffState
    derivative : (3,) array
        Estimate of ``df/dt`` at ``t_k`` [unit/s].
    """
    nxt, deriv = _differentiate(cfg, state, _floats(signal), dt)
    return nxt, np.array(deriv)


_ZEROS3 = (0.0, 0.0, 0.0)


def _floats(v) -> list:
    """A 3-vector as Python floats (a list or tuple of floats as it is)."""
    return v if type(v) is list or type(v) is tuple else np.asarray(v, dtype=float).tolist()


def _differentiate(cfg: FeedForwardConfig, state: DiffState, fs: list, dt: float) -> tuple:
    """:func:`differentiate` on Python floats: ``(next_state, derivative)``, the derivative
    a list or tuple of 3 floats and the state's ``z0``, ``z1`` lists (the same numbers)."""
    if cfg.mode == 'none':
        return state, _ZEROS3
    if not state.initialized:
        return DiffState(z0=list(fs), z1=[0.0, 0.0, 0.0], initialized=True), _ZEROS3
    # per-channel Python floats: several times cheaper than NumPy on 3-vectors
    z0s = _floats(state.z0)
    if cfg.mode == 'filtered':
        decay = math.exp(-dt / cfg.tau)
        gain = (1.0 - decay) / dt
        deriv = [(f - z) * gain for f, z in zip(fs, z0s)]
        z0n = [f + decay * (z - f) for f, z in zip(fs, z0s)]
        return DiffState(z0=z0n, z1=state.z1, initialized=True), deriv
    if cfg.mode == 'levant':
        deriv, z0n, z1n = levant_diff.update(cfg.levant, z0s, _floats(state.z1), fs, dt)
        return DiffState(z0=z0n, z1=z1n, initialized=True), deriv
    raise ValueError(f'differentiate: unsupported mode {cfg.mode!r}')


def weight_step(cfg: WeightConfig, state: WeightState, q: np.ndarray,
                R_world_drone: np.ndarray, acc_drone_world: np.ndarray,
                dt: float) -> WeightState:
    """One least-squares update of the own-weight estimate (module doc, step 8).

    ``acc_drone_world`` is ``ddp_i`` at ``t_k`` [m/s^2], the response to the thrust
    delivered over the previous period, ``state.thrust_est + state.coef T_0`` [N] along
    the IMU's body ``-z`` (before the first command: ``T_0`` itself, the take-over hover).
    Perpendicular to the link, ``m p - T_0 coef g = thrust_est g``; the two unknowns are
    fitted together (2x2 normal equations); once ``T_0`` no longer enters (its
    coefficient decays with the motor lag) and is forgotten, ``m = S_py / S_pp``.
    Returns the state with the new estimates; the caller records the step's command
    with :func:`weight_command`.
    """
    r2 = R_world_drone[:, 2]
    g = q * float(q @ r2) - r2                                 # P_q (-R e3)
    reg = acc_drone_world - np.array([0.0, 0.0, cfg.gravity])
    p = reg - float(q @ reg) * q
    c = state.coef
    known = state.thrust_est
    pp, pg, gg = float(p @ p), float(p @ g), float(g @ g)
    lam = math.exp(-dt / cfg.tau)
    s_pp = lam * state.s_pp + pp
    s_pg = lam * state.s_pg + c * pg
    s_gg = lam * state.s_gg + c * c * gg
    s_py = lam * state.s_py + known * pg
    s_gy = lam * state.s_gy + c * known * gg
    mass, thrust0 = state.mass, state.thrust0
    det = s_pp * s_gg - s_pg * s_pg
    if s_gg > 1e-300 and det > 1e-9 * s_pp * s_gg:
        mass = (s_py * s_gg - s_pg * s_gy) / det
        thrust0 = (s_pg * s_py - s_pp * s_gy) / det
    elif s_pp > 1e-12 and s_gg <= 1e-9 * s_pp:              # T_0 no longer enters
        mass = s_py / s_pp
    return WeightState(s_pp=s_pp, s_pg=s_pg, s_gg=s_gg, s_py=s_py, s_gy=s_gy,
                       mass=max(mass, 0.0), thrust0=thrust0, thrust_est=state.thrust_est,
                       thrust_end=state.thrust_end, coef=state.coef, coef_end=state.coef_end)


def weight_command(cfg: WeightConfig, state: WeightState, thrust: float,
                   dt: float) -> WeightState:
    """Record the step's thrust command and predict what the motors deliver over the
    period: first order with ``cfg.motor_time_constant`` from the end of the last period
    (the collective is linear in the rotor thrusts), split into the part known from the
    commands (the model started from 0) and the coefficient of the unknown take-over
    thrust ``T_0`` (module doc, step 8)."""
    tm = cfg.motor_time_constant
    decay = math.exp(-dt / tm) if tm > 0.0 else 0.0
    mean_w = tm / dt * (1.0 - decay) if tm > 0.0 else 0.0
    f0 = state.thrust_end
    return WeightState(s_pp=state.s_pp, s_pg=state.s_pg, s_gg=state.s_gg, s_py=state.s_py,
                       s_gy=state.s_gy, mass=state.mass, thrust0=state.thrust0,
                       thrust_est=thrust + mean_w * (f0 - thrust),
                       thrust_end=thrust + decay * (f0 - thrust),
                       coef=mean_w * state.coef_end, coef_end=decay * state.coef_end)


TAKE_OVER_MIN_TILT = 0.05   # [-] |P_b a| / g below which the thrust axis tells no mass


def take_over_mass(u_world, a_world, R_world_drone: np.ndarray, gravity: float) -> float:
    """``m_hat`` [kg] of a joining agent's first command (module doc, step 8): the ``m`` that
    puts ``u + m a`` on the drone's thrust axis ``b = -R_world_drone e3``, least squares
    perpendicular to ``b``: ``m = -(P_b u . P_b a) / |P_b a|^2``, at least 0; 0 where
    ``|P_b a| < TAKE_OVER_MIN_TILT * gravity`` (the axis does not tell).

    ``u_world`` [N] is the command without the weight term, ``a_world`` [m/s^2] the weight
    term's acceleration (``ddp_o + a_turn - G``), both ``world_ned``.
    """
    b = (-R_world_drone[0, 2], -R_world_drone[1, 2], -R_world_drone[2, 2])
    bu = b[0] * u_world[0] + b[1] * u_world[1] + b[2] * u_world[2]
    ba = b[0] * a_world[0] + b[1] * a_world[1] + b[2] * a_world[2]
    pu = [u_world[i] - bu * b[i] for i in range(3)]
    pa = [a_world[i] - ba * b[i] for i in range(3)]
    den = pa[0] * pa[0] + pa[1] * pa[1] + pa[2] * pa[2]
    if den < (TAKE_OVER_MIN_TILT * gravity) ** 2:
        return 0.0
    return max(0.0, -(pu[0] * pa[0] + pu[1] * pa[1] + pu[2] * pa[2]) / den)


def link_rate_reference(q: np.ndarray, q_des: np.ndarray, dq_des: np.ndarray,
                        k_q: float) -> np.ndarray:
    """Link loop: ``dq_ref = (I - q q^T) (dq_des + k_q (q_des - q))`` (Prop.-4).

    Parameters
    ----------
    q : (3,) array
        Unit link estimate, ``world_ned``.
    q_des : (3,) array
        Unit desired link, ``world_ned``.
    dq_des : (3,) array
        Desired link rate [1/s].
    k_q : float
        [1/s].

    Returns
    -------
    (3,) array
        ``dq_ref`` [1/s], orthogonal to ``q``.
    """
    return np.array(_link_rate_reference(q.tolist(), q_des.tolist(), dq_des.tolist(), k_q))


def _link_rate_reference(q: list, q_des: list, dq_des: list, k_q: float) -> list:
    """:func:`link_rate_reference` on lists of Python floats (the same numbers)."""
    q0, q1, q2 = q
    v0, v1, v2 = dq_des
    e0, e1, e2 = q_des
    w0, w1, w2 = v0 + k_q * (e0 - q0), v1 + k_q * (e1 - q1), v2 + k_q * (e2 - q2)
    qw = q0 * w0 + q1 * w1 + q2 * w2
    return [w0 - qw * q0, w1 - qw * q1, w2 - qw * q2]


def link_rate_reference_derivative(q: np.ndarray, dq: np.ndarray, q_des: np.ndarray,
                                   dq_des: np.ndarray, k_q: float) -> np.ndarray:
    """Analytic ``d(dq_ref)/dt`` of :func:`link_rate_reference` with ``d(dq_des)/dt = 0``.

    ``d/dt [P_q w] = -(dq (q.w) + q (dq.w)) + P_q dw``, ``w = dq_des + k_q (q_des - q)``,
    ``dw = k_q (dq_des - dq)``.

    Parameters
    ----------
    q, dq : (3,) array
        Unit link estimate and its (tangent) rate [1/s], ``world_ned``.
    q_des, dq_des : (3,) array
        Desired link and its rate [1/s].
    k_q : float
        [1/s].

    Returns
    -------
    (3,) array
        [1/s^2].
    """
    return np.array(_link_rate_reference_derivative(q.tolist(), dq.tolist(), q_des.tolist(),
                                                    dq_des.tolist(), k_q))


def _link_rate_reference_derivative(q: list, dq: list, q_des: list, dq_des: list,
                                    k_q: float) -> list:
    """:func:`link_rate_reference_derivative` on lists of Python floats (the same numbers)."""
    q0, q1, q2 = q
    d0, d1, d2 = dq
    v0, v1, v2 = dq_des
    e0, e1, e2 = q_des
    w0, w1, w2 = v0 + k_q * (e0 - q0), v1 + k_q * (e1 - q1), v2 + k_q * (e2 - q2)
    a0, a1, a2 = k_q * (v0 - d0), k_q * (v1 - d1), k_q * (v2 - d2)
    qw = q0 * w0 + q1 * w1 + q2 * w2
    dw = d0 * w0 + d1 * w1 + d2 * w2
    qa = q0 * a0 + q1 * a1 + q2 * a2
    return [a0 - qa * q0 - qw * d0 - dw * q0, a1 - qa * q1 - qw * d1 - dw * q1,
            a2 - qa * q2 - qw * d2 - dw * q2]


def perpendicular_force(q: np.ndarray, n_amfc3: np.ndarray) -> np.ndarray:
    """``u_perp = -(I - q q^T) N_i`` (errata 5), ``world_ned`` [N], (3,)."""
    return float(q @ n_amfc3) * q - n_amfc3


def parallel_force(q: np.ndarray, q_des: np.ndarray, force_des: float,
                   mode: str = 'projected') -> np.ndarray:
    """Desired force along the link ``u_par`` (module doc, step 4), ``world_ned`` [N], (3,).

    Parameters
    ----------
    q, q_des : (3,) array
        Unit link estimate and unit desired link.
    force_des : float
        ``f_i^d`` [N].
    mode : str
        ``'projected'``: ``-f_d max(q.q_des, 0) q``; ``'along_link'``: ``-f_d q``;
        ``'desired'``: ``-f_d q_des`` (not parallel to ``q`` off the set-point: module doc).
    """
    if mode == 'projected':
        return (-force_des * max(float(q @ q_des), 0.0)) * q
    if mode == 'along_link':
        return -force_des * q
    if mode == 'desired':
        return -force_des * q_des
    raise ValueError(f'mode must be one of {U_PAR_MODES}, got {mode!r}')


def thrust_to_attitude(u_world: np.ndarray) -> tuple:
    """Eq. (5) with errata 2: exact inverse of ``u = -T R(phi, theta, 0) e3``.

    Parameters
    ----------
    u_world : (3,) array
        Desired drone force ``u_i``, ``world_ned`` [N].

    Returns
    -------
    thrust : float
        ``T = |u|`` [N].
    Phi_d : (3,) array
        ``[arcsin(u(2)/T), atan2(-u(1), -u(3)), 0]`` [rad] (zeros if ``T`` < ``THRUST_EPS``).
    """
    thrust, phi_d = _thrust_to_attitude(*(float(v) for v in u_world))
    return thrust, np.array(phi_d)


def _thrust_to_attitude(u0: float, u1: float, u2: float) -> tuple:
    """:func:`thrust_to_attitude` of the components of ``u_world``: ``(T, [phi, theta, psi])``
    with a list of Python floats (the same numbers)."""
    thrust = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    if thrust < THRUST_EPS:
        return thrust, [0.0, 0.0, 0.0]
    phi = math.asin(max(-1.0, min(1.0, u1 / thrust)))
    theta = math.atan2(-u0, -u2)
    return thrust, [phi, theta, 0.0]


def step(cfg: AgentConfig, state: AgentState, inputs: AgentInputs, dt: float) -> tuple:
    """One control step of the drone agent (module doc, steps 1-10).

    Parameters
    ----------
    cfg : AgentConfig
    state : AgentState
    inputs : AgentInputs
        Validated onboard data at ``t_k`` (finite, right shapes).
    dt : float
        Control period [s] (positive).

    Returns
    -------
    next_state : AgentState
    outputs : AgentOutputs

    3-vectors travel as lists of Python floats between the stages (each element the same
    IEEE operation as the NumPy expression it stands for, so the numbers are the same);
    the dot products that NumPy evaluates (which may fuse multiply-adds) stay NumPy, and
    arrays are made once, for the outputs.
    """
    dt = check_dt(dt)
    kf_state, est = link_kf.step(cfg.kf, state.kf, inputs.rel_pos_world, inputs.rel_acc_world,
                                 inputs.R_world_payload, inputs.omega_payload_frd,
                                 inputs.domega_payload_frd, dt)
    q = est.q_unit
    dq = est.dq_tangent
    q_des = inputs.q_des_world
    q_des = q_des / math.sqrt(float(q_des @ q_des))
    ql, dql, qdl = q.tolist(), dq.tolist(), q_des.tolist()
    dqdl = inputs.dq_des_world.tolist()

    # link loop + AMFC-3 -> u_perp (errata 5)
    dq_ref = _link_rate_reference(ql, qdl, dqdl, cfg.k_q)
    ff3_state = state.ff3
    if cfg.ff3.mode == 'analytic':
        ddq_ref = _link_rate_reference_derivative(ql, dql, qdl, dqdl, cfg.k_q)
    else:
        ff3_state, ddq_ref = _differentiate(cfg.ff3, ff3_state, dq_ref, dt)
    amfc3_state, n_i = amfc.step_values(cfg.amfc3, state.amfc3, dql, dq_ref, ddq_ref, dt)
    c = float(q @ np.array(n_i))                          # perpendicular_force, per element
    u_perp = [c * qj - nj for qj, nj in zip(ql, n_i)]
    if cfg.weight is not None and cfg.weight.mass_norm > 0.0 and state.weight.mass > 0.0:
        scale = state.weight.mass / cfg.weight.mass_norm   # step 9
        u_perp = [scale * v for v in u_perp]
    mode = cfg.u_par_mode                                  # parallel_force, per element
    if mode == 'desired':
        mf = -inputs.force_des
        u_par = [mf * v for v in qdl]
    elif mode == 'along_link':
        mf = -inputs.force_des
        u_par = [mf * v for v in ql]
    else:
        mf = -inputs.force_des * max(float(q @ q_des), 0.0)
        u_par = [mf * v for v in ql]
    u_world = [a + b for a, b in zip(u_par, u_perp)]
    weight_state = state.weight
    if cfg.weight is not None:                 # step 8
        acc_o = (0.0, 0.0, 0.0)
        if inputs.acc_payload_world is not None:   # else: keep the estimate, weight only
            weight_state = weight_step(cfg.weight, weight_state, q, inputs.R_world_drone,
                                       inputs.rel_acc_world + inputs.acc_payload_world, dt)
            if cfg.weight.inertia:
                acc_o = inputs.acc_payload_world.tolist()
        m_hat = weight_state.mass
        if cfg.weight.turn:                    # step 10
            a_turn = geometry.rigid_turn_acceleration(
                inputs.R_world_payload, inputs.omega_payload_frd, inputs.domega_payload_frd,
                cfg.kf.rho_payload, cfg.kf.link_length, q).tolist()
            acc_o = [a + b for a, b in zip(acc_o, a_turn)]
        a_w = [acc_o[0], acc_o[1], acc_o[2] - cfg.weight.gravity]
        if state.weight.joining:               # the first step of a joining agent
            m_hat = take_over_mass(u_world, a_w, inputs.R_world_drone, cfg.weight.gravity)
            weight_state = replace(weight_state, mass=m_hat)
        u_world = [u_world[0] + m_hat * a_w[0], u_world[1] + m_hat * a_w[1],
                   u_world[2] + m_hat * a_w[2]]

    # eq. (5) -> AMFC-4 (errata 8): angles, then rates with the angle output as reference
    thrust, phi_d = _thrust_to_attitude(*u_world)
    phi = rot_to_euler_zyx_values(inputs.R_world_drone)
    omega_l = inputs.omega_drone_frd.tolist()
    ff4a_state, dphi_d = _differentiate(cfg.ff4_angle, state.ff4_angle, phi_d, dt)
    amfc4a_state, omega_ref = amfc.step_values(cfg.amfc4_angle, state.amfc4_angle, phi, phi_d,
                                               dphi_d, dt)
    ff4r_state, domega_ref = _differentiate(cfg.ff4_rate, state.ff4_rate, omega_ref, dt)
    amfc4r_state, torque = amfc.step_values(cfg.amfc4_rate, state.amfc4_rate, omega_l,
                                            omega_ref, domega_ref, dt)
    torque = np.array(torque)
    saturated = (False, False, False, False)
    if cfg.rotors is not None:                 # step 7: command within the rotor limits
        alloc = allocate(cfg.rotors, thrust, torque)
        saturated = alloc.saturated
        if any(saturated):
            cut = (torque - alloc.torque).tolist()
            e_rate = [a - b for a, b in zip(omega_ref, omega_l)]
            e_ang = [a - b for a, b in zip(phi_d, phi)]
            hold_rate = [saturated[j + 1] and e_rate[j] * cut[j] > 0.0 for j in range(3)]
            hold_ang = [saturated[j + 1] and e_ang[j] * cut[j] > 0.0 for j in range(3)]
            if any(hold_rate):
                amfc4r_state, _ = amfc.step_values(cfg.amfc4_rate, state.amfc4_rate, omega_l,
                                                   omega_ref, domega_ref, dt, hold=hold_rate)
            if any(hold_ang):
                amfc4a_state, _ = amfc.step_values(cfg.amfc4_angle, state.amfc4_angle, phi,
                                                   phi_d, dphi_d, dt, hold=hold_ang)
            if saturated[0] or saturated[1] or saturated[2]:
                amfc3_state, _ = amfc.step_values(cfg.amfc3, state.amfc3, dql, dq_ref,
                                                  ddq_ref, dt, hold=(True, True, True))
            thrust, torque = alloc.thrust, alloc.torque

    if cfg.weight is not None:
        weight_state = weight_command(cfg.weight, weight_state, thrust, dt)
    nxt = AgentState(kf=kf_state, amfc3=amfc3_state, amfc4_angle=amfc4a_state,
                     amfc4_rate=amfc4r_state, ff3=ff3_state, ff4_angle=ff4a_state,
                     ff4_rate=ff4r_state, weight=weight_state)
    out = AgentOutputs(thrust=thrust, torque_body=torque, q_hat=q, dq_hat=dq,
                       u_world=np.array(u_world), Phi_d=np.array(phi_d), saturated=saturated,
                       mass_est=weight_state.mass)
    return nxt, out
