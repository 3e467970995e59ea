"""Linear Kalman filter of the link unit vector (paper Lemma-4, eqs. 25-30).

Drone ``i`` hangs on a rigid link of length ``l`` whose payload joint sits at ``rho_i``
(``payload_frd``). With ``q_i`` the unit vector from the drone to its joint (eq. 25,
``p_i = p_o + R_o rho_i - l q_i``) the link obeys the linear kinematics (eq. 29-30)::

    d/dt [q; dq] = [[0, I], [0, 0]] [q; dq] + [0; I] u_ob,     y_ob = [I, 0] [q; dq]

with the measurement (eq. 26) and the input (eq. 28), both built from onboard data only::

    y_ob = (R_o rho_i - (p_i - p_o)) / l
    u_ob = (-(ddp_i - ddp_o) + R_o (w_o x (w_o x rho_i) + dw_o x rho_i)) / l

where ``p_i - p_o`` and ``ddp_i - ddp_o`` are the drone's relative position / acceleration
measurements (``world_ned``) and ``R_o``, ``w_o``, ``dw_o`` come from the payload
(``R_world_payload``; rates in ``payload_frd``).

Discretisation
--------------
Exact zero-order hold at ``dt``: ``F = expm(A dt) = [[I, dt I], [0, I]]``,
``B_d = int_0^dt expm(A s) B ds = [dt^2/2 I; dt I]``. The input of the interval
``[t_{k-1}, t_k]`` is the last measured ``u_ob`` (taken at ``t_{k-1}``, held).

Noise (errata 11: the paper's "variance sigma" is a standard deviation per axis)
--------------------------------------------------------------------------------
* Measurement: ``R = (sigma_pos / l)^2 I_3`` (``y_ob`` is the relative position over ``l``;
  the ``R_o rho_i`` term is noise-free).
* Process: the measured input is ``u_ob`` plus white noise of std ``sigma_acc / l`` per
  axis, held over the step, so ``Q = B_d B_d^T (sigma_acc^2 + sigma_acc_model^2) / l^2``;
  ``sigma_acc_model`` (default 0) is an optional extra for unmodelled effects (input
  variation within a step, payload rate noise, delays).

Axis-separable fast path
------------------------
``A``, ``B``, ``C``, ``Q``, ``R`` and the initial covariance are all ``M kron I_3`` with a
2x2 ``M`` (state ordered ``[q; dq]``), so the 6-state filter is exactly three identical
2-state filters (one per world axis) that share one 2x2 covariance. :func:`step` runs that
path with plain floats for the covariance (Joseph-form update, as filterpy);
:func:`step_filterpy` runs the same filter on the full 6-state matrices with
``filterpy.kalman.predict`` / ``update`` and serves as the reference (agreement to 1e-12 in
the tests).

Unit norm
---------
The filter state is *not* renormalised: ``|q| = 1`` is a nonlinear constraint and a
projection inside the filter would make the estimate inconsistent with its covariance.
For use, :class:`LinkEstimate` also gives ``q_unit = q / |q|`` and the rate projected on
the tangent plane, ``dq_tangent = (I - q_unit q_unit^T) dq`` (``q . dq = 0`` for a unit
vector); the controller uses those.

Initialisation
--------------
From the first measurement: ``q = y_ob``, ``dq = 0``, ``P = diag((sigma_pos/l)^2,
sigma_rate_init^2) kron I_3`` (no predict on that call).
"""
from dataclasses import dataclass, field
import functools
import math

import numpy as np
from payload_common import geometry
from payload_common.so3 import skew
from payload_common import validate
from payload_common.validate import check_dt


@dataclass(frozen=True)
class LinkKfConfig:
    """Geometry and noise of the link observer of one drone (Lemma-4).

    Attributes
    ----------
    link_length : float
        ``l`` [m] (Sec. IV: 2 m).
    rho_payload : (3,) array
        Joint offset ``rho_i`` of this drone's link, ``payload_frd`` [m]
        (Assumption-1: ``[d1, 0, 0]``, ``[-d1, 0, 0]``, ``[0, d2, 0]``, ``[0, -d2, 0]``).
    sigma_pos : float
        Std dev per axis of the relative position ``p_i - p_o`` [m] (Sec. IV: 0.01).
    sigma_acc : float
        Std dev per axis of the relative acceleration ``ddp_i - ddp_o`` [m/s^2] (0.01).
    sigma_acc_model : float
        Extra process-noise std dev [m/s^2] for unmodelled input error (>= 0; default 0).
    sigma_rate_init : float
        Initial std dev of ``dq`` [1/s] (the first measurement gives ``q`` only). Small by
        default: the system starts near rest, and a large value lets the first measurement
        differences (noise ``~ sqrt(2) sigma_pos / (l dt)``, 1.4 1/s at 5 ms) into
        ``dq_hat``; in closed loop on a link plant 1.0 made AMFC-4 diverge within 20 ms.
    skew_rho : (3, 3) array
        Derived, ``rho_i^x`` (not an init argument).
    """

    link_length: float
    rho_payload: np.ndarray
    sigma_pos: float
    sigma_acc: float
    sigma_acc_model: float
    sigma_rate_init: float
    skew_rho: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ('link_length', 'sigma_pos', 'sigma_acc', 'sigma_rate_init'):
            object.__setattr__(self, name, validate.positive(name, getattr(self, name)))
        object.__setattr__(self, 'sigma_acc_model',
                           validate.nonnegative('sigma_acc_model', self.sigma_acc_model))
        rho = validate.finite_array('rho_payload', self.rho_payload, (3,), readonly=True)
        object.__setattr__(self, 'rho_payload', rho)
        skew_rho = skew(rho)
        skew_rho.setflags(write=False)
        object.__setattr__(self, 'skew_rho', skew_rho)

    @functools.cached_property
    def rho_values(self) -> list:
        """``rho_payload`` as a list of 3 Python floats (not to be modified)."""
        return self.rho_payload.tolist()

    @functools.cached_property
    def meas_var(self) -> float:
        """Per-axis variance of ``y_ob`` [-]: ``(sigma_pos / l)^2``."""
        return (self.sigma_pos / self.link_length) ** 2

    @functools.cached_property
    def input_var(self) -> float:
        """Per-axis variance of ``u_ob`` [1/s^4]: ``(sigma_acc^2 + sigma_acc_model^2) / l^2``."""
        return (self.sigma_acc ** 2 + self.sigma_acc_model ** 2) / self.link_length ** 2


@dataclass(frozen=True)
class LinkKfState:
    """State of the link observer (immutable).

    Attributes
    ----------
    q : (3,) array
        Estimate of ``q_i``, ``world_ned`` [-] (not renormalised).
    dq : (3,) array
        Estimate of ``dq_i/dt``, ``world_ned`` [1/s].
    p_qq, p_qd, p_dd : float
        Per-axis 2x2 covariance ``[[p_qq, p_qd], [p_qd, p_dd]]``; the 6x6 covariance is
        that matrix ``kron I_3`` (see :func:`covariance_6x6`).
    u_prev : (3,) array or list of 3 floats
        Input ``u_ob`` of the last call [1/s^2], held over the next interval (:func:`step`
        keeps the list it computed).
    initialized : bool
        False until the first measurement.
    """

    q: np.ndarray
    dq: np.ndarray
    p_qq: float
    p_qd: float
    p_dd: float
    u_prev: np.ndarray
    initialized: bool


@dataclass(frozen=True)
class LinkEstimate:
    """Output of the link observer.

    Attributes
    ----------
    q : (3,) array
        Filter estimate of ``q_i``, ``world_ned`` [-].
    dq : (3,) array
        Filter estimate of ``dq_i``, ``world_ned`` [1/s].
    q_unit : (3,) array
        ``q / |q|`` [-], the direction used by the controller.
    dq_tangent : (3,) array
        ``(I - q_unit q_unit^T) dq`` [1/s].
    """

    q: np.ndarray
    dq: np.ndarray
    q_unit: np.ndarray
    dq_tangent: np.ndarray


def initial_state(cfg: LinkKfConfig) -> LinkKfState:
    """Uninitialised state; the first :func:`step` initialises from its measurement."""
    zero = np.zeros(3)
    return LinkKfState(q=zero, dq=zero, p_qq=cfg.meas_var, p_qd=0.0,
                       p_dd=cfg.sigma_rate_init ** 2, u_prev=zero, initialized=False)


def measurement_eq26(cfg: LinkKfConfig, rel_pos_world: np.ndarray,
                     R_world_payload: np.ndarray) -> np.ndarray:
    """Measurement ``y_ob`` of eq. (26).

    Parameters
    ----------
    cfg : LinkKfConfig
    rel_pos_world : (3,) array
        ``p_i - p_o``, ``world_ned`` [m].
    R_world_payload : (3, 3) array
        ``R_o``.

    Returns
    -------
    (3,) array
        ``(p_o - p_i + R_o rho_i) / l`` [-].
    """
    return geometry.link_direction_from_relative(rel_pos_world, R_world_payload,
                                                 cfg.rho_payload, cfg.link_length)


def input_eq28(cfg: LinkKfConfig, rel_acc_world: np.ndarray, R_world_payload: np.ndarray,
               omega_payload: np.ndarray, domega_payload: np.ndarray) -> np.ndarray:
    """Input ``u_ob`` of eq. (28).

    ``R_o w^x w^x rho + R_o dw^x rho`` is evaluated with ``w x (w x rho) = w (w.rho) -
    rho |w|^2`` and ``dw x rho = -rho^x dw`` (``rho^x`` cached in the config), i.e. without
    building skew matrices per call.

    Parameters
    ----------
    cfg : LinkKfConfig
    rel_acc_world : (3,) array
        ``ddp_i - ddp_o``, ``world_ned`` [m/s^2].
    R_world_payload : (3, 3) array
        ``R_o``.
    omega_payload, domega_payload : (3,) array
        ``w_o`` [rad/s] and ``dw_o`` [rad/s^2], ``payload_frd``.

    Returns
    -------
    (3,) array
        ``ddq_i`` [1/s^2].
    """
    return np.array(_input_eq28_values(
        cfg, np.asarray(rel_acc_world, dtype=float), np.asarray(R_world_payload, dtype=float),
        np.asarray(omega_payload, dtype=float), np.asarray(domega_payload, dtype=float)))


def _input_eq28_values(cfg: LinkKfConfig, rel_acc_world: np.ndarray,
                       R_world_payload: np.ndarray, omega_payload: np.ndarray,
                       domega_payload: np.ndarray) -> list:
    """:func:`input_eq28` of float64 arrays as a list of 3 Python floats: the dot and matrix
    products by NumPy, the element-wise rest in floats (the same numbers)."""
    w = omega_payload
    rho = cfg.rho_payload
    a = float(w @ rho)
    b = float(w @ w)
    c = (cfg.skew_rho @ domega_payload).tolist()
    v = np.array([a * wj - b * rj - cj for wj, rj, cj in zip(w.tolist(), cfg.rho_values, c)])
    l_len = cfg.link_length
    return [(x - y) / l_len for x, y in zip((R_world_payload @ v).tolist(),
                                            rel_acc_world.tolist())]


def _estimate(q: np.ndarray, dq: np.ndarray, q_values: list, dq_values: list) -> LinkEstimate:
    """The estimate of the state ``q``, ``dq`` (arrays, shared with the state: neither is
    written after construction), whose values are ``q_values``, ``dq_values``."""
    q0, q1, q2 = q_values
    d0, d1, d2 = dq_values
    norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    if norm > 0.0:
        q0, q1, q2 = q0 / norm, q1 / norm, q2 / norm
    else:
        q0, q1, q2 = 0.0, 0.0, 1.0
    qd = q0 * d0 + q1 * d1 + q2 * d2
    return LinkEstimate(q=q, dq=dq, q_unit=np.array([q0, q1, q2]),
                        dq_tangent=np.array([d0 - qd * q0, d1 - qd * q1, d2 - qd * q2]))


def step(cfg: LinkKfConfig, state: LinkKfState, rel_pos_world: np.ndarray,
         rel_acc_world: np.ndarray, R_world_payload: np.ndarray, omega_payload: np.ndarray,
         domega_payload: np.ndarray, dt: float) -> tuple:
    """One predict/update of the link observer (fast axis-separable path; module doc).

    Parameters
    ----------
    cfg : LinkKfConfig
    state : LinkKfState
        State at ``t_{k-1}``.
    rel_pos_world : (3,) array
        ``p_i - p_o`` at ``t_k``, ``world_ned`` [m].
    rel_acc_world : (3,) array
        ``ddp_i - ddp_o`` at ``t_k``, ``world_ned`` [m/s^2].
    R_world_payload : (3, 3) array
        ``R_o`` at ``t_k``.
    omega_payload, domega_payload : (3,) array
        ``w_o`` [rad/s], ``dw_o`` [rad/s^2] at ``t_k``, ``payload_frd``.
    dt : float
        ``t_k - t_{k-1}`` [s] (ignored on the initialising call).

    Returns
    -------
    next_state : LinkKfState
    estimate : LinkEstimate
    """
    # eqs. (26) and (28) as Python floats (measurement_eq26, input_eq28: the same numbers)
    y = geometry.link_direction_from_relative_values(rel_pos_world, R_world_payload,
                                                     cfg.rho_payload, cfg.link_length)
    u = _input_eq28_values(cfg, rel_acc_world, R_world_payload, omega_payload,
                           domega_payload)
    r = cfg.meas_var
    if not state.initialized:
        zero = np.zeros(3)
        q = np.array(y)
        nxt = LinkKfState(q=q, dq=zero, p_qq=r, p_qd=0.0,
                          p_dd=cfg.sigma_rate_init ** 2, u_prev=u, initialized=True)
        return nxt, _estimate(q, zero, y, [0.0, 0.0, 0.0])
    dt = check_dt(dt)
    # predict: x = F x + B_d u_prev ; P = F P F^T + s_u B_d B_d^T
    b0 = 0.5 * dt * dt
    p11, p12, p22 = state.p_qq, state.p_qd, state.p_dd
    s_u = cfg.input_var
    p11 = p11 + 2.0 * dt * p12 + dt * dt * p22 + s_u * b0 * b0
    p12 = p12 + dt * p22 + s_u * b0 * dt
    p22 = p22 + s_u * dt * dt
    # update with H = [1, 0], Joseph form (as filterpy.kalman.update); the gain is the same
    # on the three axes, the state update runs per axis in Python floats
    s = p11 + r
    k0 = p11 / s
    k1 = p12 / s
    q_new = [0.0, 0.0, 0.0]
    dq_new = [0.0, 0.0, 0.0]
    u_prev = state.u_prev
    cols = zip(state.q.tolist(), state.dq.tolist(),
               u_prev if type(u_prev) is list else u_prev.tolist(), y)
    for j, (qj, dqj, uj, yj) in enumerate(cols):
        qj = qj + dt * dqj + b0 * uj
        dqj = dqj + dt * uj
        innov = yj - qj
        q_new[j] = qj + k0 * innov
        dq_new[j] = dqj + k1 * innov
    a = 1.0 - k0
    n11 = a * a * p11 + k0 * k0 * r
    n12 = a * (p12 - k1 * p11) + k0 * k1 * r
    n22 = p22 - 2.0 * k1 * p12 + k1 * k1 * p11 + k1 * k1 * r
    q = np.array(q_new)
    dq = np.array(dq_new)
    nxt = LinkKfState(q=q, dq=dq, p_qq=n11, p_qd=n12, p_dd=n22, u_prev=u, initialized=True)
    return nxt, _estimate(q, dq, q_new, dq_new)


def matrices_eq30(cfg: LinkKfConfig, dt: float) -> tuple:
    """Discrete matrices of eq. (29)-(30) at ``dt`` (reference path).

    ``F`` and ``B_d`` come from ``expm`` of the augmented matrix ``[[A, B], [0, 0]] dt``.

    Returns
    -------
    F : (6, 6) array
    B_d : (6, 3) array
    H : (3, 6) array
        ``C_ob``.
    Q : (6, 6) array
        ``B_d B_d^T input_var``.
    R : (3, 3) array
        ``meas_var I_3``.
    """
    eye = np.eye(3)
    zero = np.zeros((3, 3))
    a_ob = np.block([[zero, eye], [zero, zero]])
    b_ob = np.vstack([zero, eye])
    c_ob = np.hstack([eye, zero])
    aug = np.zeros((9, 9))
    aug[:6, :6] = a_ob
    aug[:6, 6:] = b_ob
    from scipy.linalg import expm   # reference path only (start-up: docs/realtime.md)
    e_aug = expm(aug * dt)
    f_d = e_aug[:6, :6]
    b_d = e_aug[:6, 6:]
    q_d = cfg.input_var * (b_d @ b_d.T)
    return f_d, b_d, c_ob, q_d, cfg.meas_var * eye


def covariance_6x6(state: LinkKfState) -> np.ndarray:
    """Full covariance of ``[q; dq]``: ``[[p_qq, p_qd], [p_qd, p_dd]] kron I_3``, (6, 6)."""
    p2 = np.array([[state.p_qq, state.p_qd], [state.p_qd, state.p_dd]])
    return np.kron(p2, np.eye(3))


def step_filterpy(cfg: LinkKfConfig, x: np.ndarray, P: np.ndarray, u_prev: np.ndarray,
                  y: np.ndarray, dt: float) -> tuple:
    """Reference predict/update on the full 6-state model with filterpy's pure functions.

    Parameters
    ----------
    cfg : LinkKfConfig
    x : (6,) array
        ``[q; dq]`` at ``t_{k-1}``.
    P : (6, 6) array
        Covariance at ``t_{k-1}``.
    u_prev : (3,) array
        Held input ``u_ob`` [1/s^2].
    y : (3,) array
        Measurement ``y_ob`` at ``t_k``.
    dt : float
        [s].

    Returns
    -------
    x : (6,) array
    P : (6, 6) array
    """
    f_d, b_d, c_ob, q_d, r = matrices_eq30(cfg, check_dt(dt))
    # Imported here: filterpy pulls in scipy.stats (~0.7 s), which the nodes' fast path
    # never needs; the reference filter is for tests and replays.
    from filterpy.kalman import predict as kf_predict
    from filterpy.kalman import update as kf_update
    x, P = kf_predict(x, P, F=f_d, Q=q_d, u=u_prev, B=b_d)
    x, P = kf_update(x, P, y, r, c_ob)
    return x, P
