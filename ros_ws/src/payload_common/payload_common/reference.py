"""Payload reference trajectory: per-axis sums of sinusoids with a hold and a C2 start.

Position in ``world_ned`` [m]: for each axis ``j``,

    f_j(tau) = offset_j + sum_k amplitude_jk sin(omega_jk tau + phase_jk),

with ``tau = t - hold_time`` the time since the end of the hold. The reference is

    p_d(t) = f(0)                                    for t <= hold_time,
    p_d(t) = f(0) + s(tau / T) (f(tau) - f(0))       for 0 < tau < T = blend_time,
    p_d(t) = f(tau)                                  afterwards,

where ``s(x) = 10 x^3 - 15 x^4 + 6 x^5`` (``blend_order = 2``, quintic smoothstep; s, s',
s'' are 0 at x = 0 and s = 1, s' = s'' = 0 at x = 1), so position, velocity and
acceleration are continuous (C2): the payload starts from rest at ``f(0)`` without the
velocity step that errata 12 warns about. ``blend_order = 4`` uses the nonic smoothstep
``s(x) = x^5 (126 - 420 x + 540 x^2 - 315 x^3 + 70 x^4)`` (``s' = 630 x^4 (1 - x)^4``), whose
first four derivatives vanish at both ends: the reference is C4. The controller feeds the
acceleration forward into ``X^d`` and hence into ``q_i^d``, and the link-rate feed-forward
``dq_i^d`` carries its derivative (the jerk) to the agents, whose attitude feed-forward
differentiates once more (snap): with C2 the jerk has a kink at both ends of the blend and
the attitude loops see it as a step (a 6 N m torque spike at t = 8 s, docs/decisions.md
section 12); C4 keeps every fed-forward derivative continuous. Velocity and acceleration
are analytic (product rule). With ``hold_time = blend_time = 0`` the reference is exactly
``f(t)``: the paper's Sec. IV instance ``p_d = [1.2 sin(0.2 pi t), 4.2 cos(0.1 pi t), -0.5]``
is :meth:`ReferenceConfig.paper`.

The attitude reference is the Z-Y-X Euler triple ``euler_des = [phi, theta, psi]`` [rad]
(``R_world_payload`` of the desired attitude; zero = payload aligned with NED). With
``attitude_blend_time = 0`` it is that constant from ``t = 0`` (a step from the level start,
the paper's form); with ``attitude_blend_time = T_a > 0`` it is shaped like the position:
``euler(t) = s(t / T_a) euler_des`` from the level, zero-yaw start of the simulator, with
the same smoothstep ``s`` (``blend_order``), and its analytic rates and accelerations in
:class:`ReferenceSample` for the feed-forward.
"""
from dataclasses import dataclass
import math

import numpy as np
from payload_common import validate

BLEND_ORDERS = (2, 4)


def _as_table(name: str, value, n_terms: int = None) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape == (3,):
        arr = arr.reshape(3, 1)  # one term per axis
    if arr.ndim != 2 or arr.shape[0] != 3 or (n_terms is not None and arr.shape[1] != n_terms):
        want = '(3, K)' if n_terms is None else f'(3, {n_terms})'
        raise ValueError(f'{name} must have shape {want}, got {np.shape(value)}')
    return validate.finite_array(name, arr, readonly=True)


@dataclass(frozen=True, eq=False)
class ReferenceConfig:
    """Parameters of the payload reference (module doc).

    Attributes
    ----------
    amplitude : (3, K) array
        Sinusoid amplitudes per axis of world_ned [m].
    omega : (3, K) array
        Angular frequencies [rad/s], non-negative.
    phase : (3, K) array
        Phases [rad].
    offset : (3,) array
        Constant offsets per axis [m].
    hold_time : float
        Time the start point f(0) is held [s], >= 0.
    blend_time : float
        Duration of the C2 blend into the sinusoids [s], >= 0.
    euler_des : (3,) array
        Desired payload attitude [phi, theta, psi] (Z-Y-X) [rad].
    blend_order : int
        Continuity of the blends: 2 (quintic smoothstep, C2) or 4 (nonic, C4).
    attitude_blend_time : float
        Duration of the attitude blend from zero to ``euler_des``, from ``t = 0`` [s];
        0: ``euler_des`` at once.
    """

    amplitude: np.ndarray = ((1.2, 0.0), (0.0, 4.2), (0.0, 0.0))
    omega: np.ndarray = ((0.2 * math.pi, 0.0), (0.0, 0.1 * math.pi), (0.0, 0.0))
    phase: np.ndarray = ((0.0, 0.0), (0.0, 0.5 * math.pi), (0.0, 0.0))
    offset: np.ndarray = (0.0, 0.0, -0.5)
    hold_time: float = 0.0
    blend_time: float = 0.0
    euler_des: np.ndarray = (0.0, 0.0, 0.0)
    blend_order: int = 2
    attitude_blend_time: float = 0.0

    def __post_init__(self):
        amp = _as_table('amplitude', self.amplitude)
        object.__setattr__(self, 'amplitude', amp)
        object.__setattr__(self, 'omega', _as_table('omega', self.omega, amp.shape[1]))
        object.__setattr__(self, 'phase', _as_table('phase', self.phase, amp.shape[1]))
        if np.any(self.omega < 0.0):
            raise ValueError('omega must be non-negative [rad/s]')
        for name in ('offset', 'euler_des'):
            object.__setattr__(self, name, validate.finite_array(name, getattr(self, name), (3,),
                                                                 readonly=True))
        if self.blend_order not in BLEND_ORDERS:
            raise ValueError(f'blend_order must be one of {BLEND_ORDERS}, '
                             f'got {self.blend_order!r}')
        for name in ('hold_time', 'blend_time', 'attitude_blend_time'):
            object.__setattr__(self, name, validate.nonnegative(name, getattr(self, name)))
        terms = tuple((j, a, w, p) for j in range(3) for a, w, p in
                      zip(amp[j].tolist(), self.omega[j].tolist(), self.phase[j].tolist())
                      if a != 0.0)
        object.__setattr__(self, '_terms', terms)

    @classmethod
    def paper(cls, hold_time: float = 0.0, blend_time: float = 0.0) -> 'ReferenceConfig':
        """Sec. IV reference ``[1.2 sin(0.2 pi t), 4.2 cos(0.1 pi t), -0.5]`` [m]."""
        return cls(hold_time=hold_time, blend_time=blend_time)

    @classmethod
    def paper_smooth(cls, hold_time: float = 2.0, blend_time: float = 6.0) -> 'ReferenceConfig':
        """The Sec. IV reference held at its start point, then blended in C2 (errata 12)."""
        return cls(hold_time=hold_time, blend_time=blend_time)

    @classmethod
    def hover(cls, pos_world: tuple = (0.0, 0.0, -0.5)) -> 'ReferenceConfig':
        """A constant set-point [m] (no sinusoid)."""
        return cls(amplitude=np.zeros((3, 1)), omega=np.zeros((3, 1)), phase=np.zeros((3, 1)),
                   offset=pos_world)


@dataclass(frozen=True, eq=False)
class ReferenceSample:
    """Reference at one time.

    Attributes
    ----------
    pos_world, vel_world, acc_world : (3,) array
        Desired payload position [m], velocity [m/s], acceleration [m/s^2] in world_ned.
    euler_des : (3,) array
        Desired [phi, theta, psi] [rad].
    euler_rate_des, euler_acc_des : (3,) array
        Their time derivatives [rad/s], [rad/s^2] while the attitude is blended; None
        (zero) otherwise.
    """

    pos_world: np.ndarray
    vel_world: np.ndarray
    acc_world: np.ndarray
    euler_des: np.ndarray
    euler_rate_des: np.ndarray = None
    euler_acc_des: np.ndarray = None


def _sinusoids(cfg: ReferenceConfig, tau: float) -> tuple:
    pos = cfg.offset.tolist()
    vel = [0.0, 0.0, 0.0]
    acc = [0.0, 0.0, 0.0]
    for j, a, w, p in cfg._terms:
        arg = w * tau + p
        s, c = math.sin(arg), math.cos(arg)
        pos[j] += a * s
        vel[j] += a * w * c
        acc[j] -= a * w * w * s
    return pos, vel, acc


def smoothstep(x: float) -> tuple:
    """Quintic smoothstep ``s(x)`` and its first two derivatives, clipped to [0, 1]."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    x2 = x * x
    return (x2 * x * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (1.0 - x) ** 2,
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x))


def smoothstep_c4(x: float) -> tuple:
    """Nonic smoothstep (first four derivatives zero at 0 and 1) and ``s'``, ``s''``."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    y = 1.0 - x
    x2 = x * x
    x3 = x2 * x
    return (x3 * x2 * (126.0 + x * (-420.0 + x * (540.0 + x * (-315.0 + 70.0 * x)))),
            630.0 * x2 * x2 * (y * y) ** 2, 2520.0 * x3 * y * y * y * (1.0 - 2.0 * x))


def _blend(cfg: ReferenceConfig, x: float) -> tuple:
    return smoothstep(x) if cfg.blend_order == 2 else smoothstep_c4(x)


def sample(cfg: ReferenceConfig, t: float) -> ReferenceSample:
    """Reference position, velocity and acceleration at time ``t`` [s] (world_ned).

    Parameters
    ----------
    cfg : ReferenceConfig
    t : float
        Time [s] since the start of the run.

    Returns
    -------
    ReferenceSample
    """
    tau = float(t) - cfg.hold_time
    if tau < 0.0:
        pos, _, _ = _sinusoids(cfg, 0.0)
        vel = acc = [0.0, 0.0, 0.0]
    elif tau >= cfg.blend_time:
        pos, vel, acc = _sinusoids(cfg, tau)
    else:
        p0, _, _ = _sinusoids(cfg, 0.0)
        f, df, ddf = _sinusoids(cfg, tau)
        inv_t = 1.0 / cfg.blend_time
        s, ds, dds = _blend(cfg, tau * inv_t)
        ds *= inv_t
        dds *= inv_t * inv_t
        pos = [p0[j] + s * (f[j] - p0[j]) for j in range(3)]
        vel = [ds * (f[j] - p0[j]) + s * df[j] for j in range(3)]
        acc = [dds * (f[j] - p0[j]) + 2.0 * ds * df[j] + s * ddf[j] for j in range(3)]
    if cfg.attitude_blend_time > 0.0 and t < cfg.attitude_blend_time:
        inv_a = 1.0 / cfg.attitude_blend_time
        s, ds, dds = _blend(cfg, float(t) * inv_a)
        e = cfg.euler_des
        return ReferenceSample(pos_world=np.array(pos), vel_world=np.array(vel),
                               acc_world=np.array(acc), euler_des=s * e,
                               euler_rate_des=(ds * inv_a) * e,
                               euler_acc_des=(dds * inv_a * inv_a) * e)
    return ReferenceSample(pos_world=np.array(pos), vel_world=np.array(vel),
                           acc_world=np.array(acc), euler_des=cfg.euler_des)
