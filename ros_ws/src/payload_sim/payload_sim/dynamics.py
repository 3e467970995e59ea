"""Payload-links-quadrotors dynamics, eq. (1) of the paper (corrected), numpy only.

The system is a rigid payload (mass ``m_o``, inertia ``J_o``) carried by four quadrotors
(point masses ``m_i`` for translation, rigid bodies ``J_i`` for attitude) through four
massless rigid links of length ``l``, universal joints at both ends (Definition-1,
Assumptions 1-2). All vectors are in ``world_ned`` unless the name says ``body``.

Conventions
-----------
- ``G = [0, 0, g]`` (NED), ``R_o = R_world_payload``, ``omega_payload`` is the payload's
  body rate (``payload_frd``), ``omega_drone[i]`` the body rate of drone ``i``.
- ``q_link_world[i]`` is the unit vector from drone ``i`` to its payload joint, eq. (25):
  ``p_i = p_o + R_o rho_i - l q_i``. ``w_link_world[i]`` is the link's angular velocity,
  ``dq_i = w_i x q_i`` with ``w_i . q_i = 0`` (Assumption-2).
- Drone ``i`` pushes its link with ``u_i = -T_i R_i e3`` (thrust ``T_i`` [N] along its body
  -z axis, ``R_i = R_world_drone[i]``); ``u_par = q q^T u``, ``u_perp = (I - q q^T) u``, eq. (2).
  Any finite thrust is accepted (negative values are not clipped: that is the controller's
  job).
- Drone indices 1..4 of the paper are array indices 0..3.

Equations (errata item 1 applied: ``-G`` in the link line, ``||w_i^2|| = |w_i|^2``, and the
attitude line ``J_i dOmega_i + Omega_i x J_i Omega_i = tau_i``)::

    M_q (ddp_o - G) - sum m_i q_i q_i^T R_o rho_i^x dw_o
        = sum (u_par_i - m_i l |w_i|^2 q_i - m_i q_i q_i^T R_o w_o^x w_o^x rho_i)
    (J_o - sum m_i rho_i^x R_o^T q_i q_i^T R_o rho_i^x) dw_o
        + sum m_i rho_i^x R_o^T q_i q_i^T (ddp_o - G) + w_o^x J_o w_o
        = sum rho_i^x R_o^T (u_par_i - m_i l |w_i|^2 q_i - m_i q_i q_i^T R_o w_o^x w_o^x rho_i)
    dw_i = (1/l) q_i x (ddp_o - G - R_o rho_i^x dw_o + R_o w_o^x w_o^x rho_i)
           - 1/(m_i l) q_i x u_perp_i
    J_i dOmega_i + Omega_i x J_i Omega_i = tau_i

with ``M_q = m_o I + sum m_i q_i q_i^T``. Implementation note: with ``n_i = (R_o^T q_i) x rho_i``
(body) and ``g_i = [q_i; -n_i]`` the first two lines are the symmetric positive-definite
6x6 system ``(diag(m_o I, J_o) + sum m_i g_i g_i^T) [ddp_o - G; dw_o] = sum g_i c_i -
[0; w_o x J_o w_o]`` with ``c_i = q_i . u_i - m_i l |w_i|^2 - m_i q_i . R_o w_o^x w_o^x rho_i``;
the link tension (force pulling the payload joint toward drone ``i``) is then
``f_i = m_i g_i . [ddp_o - G; dw_o] - c_i``. ``test/test_dynamics.py`` checks all of this
against an independent Newton-Euler formulation of the free bodies.

Integration
-----------
:func:`step` is the classical RK4 on the embedded state (rotation matrices as 9 numbers,
``q_i`` as 3), inputs held constant (zero-order hold) over ``dt``, ``substeps`` RK4 steps
per call, followed by a re-projection: ``|q_i| = 1``, ``w_i`` normal to ``q_i``, and one
Newton-Schulz polar step on every rotation (SVD fallback via
:func:`payload_common.so3.orthonormalize`), see :func:`_project`.

Measured (``benchmark_dynamics.py`` and the tests; paper parameters, a flight-like state:
payload 0.75 m/s, 0.37 rad/s, link rates ~0.5 rad/s, drone rates 2-5 rad/s, near-hover
thrusts held open loop, reference = RK4 at dt/64):

=========  ===========================  ===========================  ==================
substeps   pos error after 2 s [m]      q error after 2 s [-]        energy drift, 10 s
=========  ===========================  ===========================  ==================
1          1.8e-6                       5.1e-6                       8.8e-9
2          1.1e-7                       2.8e-7                       5.4e-10
4          7.2e-9                       1.6e-8                       --
=========  ===========================  ===========================  ==================

(energy drift: zero inputs, relative to the internal kinetic energy; the open-loop system
is unstable, inverted-pendulum links, so the 2 s errors include that growth.) The method
is fourth order (``test_rk4_converges_fourth_order``). ``substeps = 1`` is the default at
``dt = 5 ms``: its error is four orders of magnitude below the sensor noise. Cost: about
5 evaluations of eq. (1) per step (4 RK stages + the accelerations at the new state),
0.25-0.3 ms per ``step(dt=0.005)`` on the project's 2-core machine under load.

API
---
``SystemParams``, ``SystemState``, ``Accelerations``, ``DroneKinematics``, ``HoverInputs``
(frozen dataclasses; arrays are stored as read-only float64 copies, ``eq=False`` because
ndarrays do not compare to a bool), and the functions :func:`accelerations`, :func:`step`,
:func:`drone_positions`, :func:`drone_kinematics`, :func:`formation_link_directions`,
:func:`initial_state`, :func:`hover_inputs`, :func:`total_energy`.
"""
from dataclasses import dataclass, field

import numpy as np
from payload_common import geometry, so3, validate

N_DRONES = 4
_E3 = np.array([0.0, 0.0, 1.0])

# skew(a) = (a @ _SKEW_MAP).reshape(3, 3), batched (so3's route for hot paths).
_SKEW_MAP = so3.SKEW_MAP

# Packed state layout used by the integrator (flat float64 vector of length 90).
_SL_POS = slice(0, 3)
_SL_VEL = slice(3, 6)
_SL_Q = slice(6, 18)
_SL_W = slice(18, 30)
_SL_ROT = slice(30, 75)     # (5, 3, 3): payload first, then drones 0..3
_SL_OMEGA = slice(75, 90)   # (5, 3): payload body rate, then drone body rates
_ORTHO_FALLBACK = 1e-6
_ADD_REDUCE = np.add.reduce   # row sums without the overhead of ndarray.sum/einsum
_EYE3 = np.eye(3)
_EYE3.flags.writeable = False
_SL_DOMEGA_O = slice(75, 78)
_SL_DOMEGA_D = slice(78, 90)
_N_PACKED = 90


def _readonly(name: str, value, shape: tuple) -> np.ndarray:
    """A read-only float64 copy of ``value`` of ``shape`` (payload_common.validate)."""
    return validate.finite_array(name, value, shape, readonly=True)


@dataclass(frozen=True, eq=False)
class SystemParams:
    """Physical parameters of Definition-1 (SI units; built from the parameter schema by
    :func:`payload_sim.simulator.build`, no defaults here).

    Parameters
    ----------
    payload_mass : float
        ``m_o`` [kg], > 0.
    payload_inertia : (3, 3) array
        ``J_o`` [kg m^2] about the payload centre of mass, in ``payload_frd``; SPD.
    joint_offsets_payload : (4, 3) array
        ``rho_i`` [m], joint ``i`` relative to the payload centre of mass, ``payload_frd``.
    link_length : float
        ``l`` [m], > 0 (same for all links).
    drone_mass : (4,) array
        ``m_i`` [kg], > 0.
    drone_inertia : (4, 3, 3) array
        ``J_i`` [kg m^2] in each drone's body FRD frame; SPD.
    gravity : float
        ``g`` [m/s^2], ``G = [0, 0, g]`` in ``world_ned``; finite, >= 0.
    """

    payload_mass: float
    payload_inertia: np.ndarray
    joint_offsets_payload: np.ndarray
    link_length: float
    drone_mass: np.ndarray
    drone_inertia: np.ndarray
    gravity: float
    _c: dict = field(init=False, repr=False, default=None)

    def __post_init__(self):
        for name in ('payload_mass', 'link_length'):
            object.__setattr__(self, name, validate.positive(name, getattr(self, name)))
        object.__setattr__(self, 'gravity', validate.nonnegative('gravity', self.gravity))
        j_o = validate.spd('payload_inertia', _readonly('payload_inertia', self.payload_inertia,
                                                        (3, 3)))
        rho = _readonly('joint_offsets_payload', self.joint_offsets_payload, (N_DRONES, 3))
        m_d = validate.finite_array('drone_mass', self.drone_mass, (N_DRONES,), positive=True,
                                    readonly=True)
        j_d = validate.spd('drone_inertia', _readonly('drone_inertia', self.drone_inertia,
                                                      (N_DRONES, 3, 3)))
        object.__setattr__(self, 'payload_inertia', j_o)
        object.__setattr__(self, 'joint_offsets_payload', rho)
        object.__setattr__(self, 'drone_mass', m_d)
        object.__setattr__(self, 'drone_inertia', j_d)
        # Precomputed constants for the hot path (private, derived, read-only).
        mass_mat = np.zeros((6, 6))
        mass_mat[:3, :3] = self.payload_mass * np.eye(3)
        mass_mat[3:, 3:] = j_o
        j_all = np.concatenate([j_o[None], j_d])
        consts = {
            'mass6': mass_mat,
            'J_all': j_all,
            'J_drone_inv': np.linalg.inv(j_d),
            'm_col': m_d[:, None].copy(),
            'm_row': m_d[None, :].copy(),
            'rho': rho,
            'm_rhoT': rho.T * m_d[None, :],
            'rho_skew': so3.skew(rho).reshape(3 * N_DRONES, 3),
            'inv_l': np.array(1.0 / self.link_length),
            'm_l': m_d * self.link_length,
            'inv_m_col': (1.0 / m_d)[:, None],
            'G': np.array([0.0, 0.0, self.gravity]),
        }
        for arr in consts.values():
            arr.flags.writeable = False
        object.__setattr__(self, '_c', consts)


_STATE_FIELDS = (
    ('pos_world', _SL_POS, (3,)),
    ('vel_world', _SL_VEL, (3,)),
    ('R_world_payload', slice(30, 39), (3, 3)),
    ('omega_payload', slice(75, 78), (3,)),
    ('q_link_world', _SL_Q, (N_DRONES, 3)),
    ('w_link_world', _SL_W, (N_DRONES, 3)),
    ('R_world_drone', slice(39, 75), (N_DRONES, 3, 3)),
    ('omega_drone', slice(78, 90), (N_DRONES, 3)),
)
_INVARIANT_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class SystemState:
    """Full state of the payload-links-quadrotors system.

    Parameters
    ----------
    pos_world : (3,) array
        Payload centre-of-mass position ``p_o`` [m], ``world_ned``.
    vel_world : (3,) array
        Payload velocity ``dp_o`` [m/s], ``world_ned``.
    R_world_payload : (3, 3) array
        Payload attitude ``R_o`` (maps ``payload_frd`` to ``world_ned``).
    omega_payload : (3,) array
        Payload body angular velocity ``w_o`` [rad/s], ``payload_frd``.
    q_link_world : (4, 3) array
        Unit link vectors ``q_i`` (drone -> payload joint), ``world_ned``.
    w_link_world : (4, 3) array
        Link angular velocities ``w_i`` [rad/s], ``world_ned``, ``w_i . q_i = 0``.
    R_world_drone : (4, 3, 3) array
        Drone attitudes ``R_i`` (``drone_<i>/base_link_frd`` to ``world_ned``).
    omega_drone : (4, 3) array
        Drone body rates ``Omega_i`` [rad/s], each in its own body FRD frame.

    Notes
    -----
    Arrays are stored as read-only float64 views of one packed vector (used by
    :func:`step`). Construction checks shapes, finiteness and the invariants
    (``|q_i| = 1``, ``w_i . q_i = 0``, rotations orthonormal, to 1e-6) and raises
    ValueError naming the field.
    """

    pos_world: np.ndarray
    vel_world: np.ndarray
    R_world_payload: np.ndarray
    omega_payload: np.ndarray
    q_link_world: np.ndarray
    w_link_world: np.ndarray
    R_world_drone: np.ndarray
    omega_drone: np.ndarray
    _packed: np.ndarray = field(init=False, repr=False, default=None)

    def __post_init__(self):
        packed = np.empty(_N_PACKED)
        for name, sl, shape in _STATE_FIELDS:
            packed[sl] = _readonly(name, getattr(self, name), shape).ravel()
        _check_invariants(packed)
        _bind_packed(self, packed)


def _bind_packed(state: SystemState, packed: np.ndarray) -> None:
    packed.flags.writeable = False
    # the frozen dataclass's fields written in one go (what object.__setattr__ per field
    # does, for a class without __slots__ or properties; this runs every step)
    fields = {name: packed[sl].reshape(shape) for name, sl, shape in _STATE_FIELDS}
    fields['_packed'] = packed
    state.__dict__.update(fields)


def _state_from_packed(packed: np.ndarray) -> SystemState:
    """Trusted fast constructor (no validation) for states produced by :func:`step`."""
    state = object.__new__(SystemState)
    _bind_packed(state, packed)
    return state


def _check_invariants(packed: np.ndarray) -> None:
    q = packed[_SL_Q].reshape(N_DRONES, 3)
    w = packed[_SL_W].reshape(N_DRONES, 3)
    rot = packed[_SL_ROT].reshape(5, 3, 3)
    if np.any(np.abs(np.sqrt((q * q).sum(axis=1)) - 1.0) > _INVARIANT_TOL):
        raise ValueError('q_link_world: rows must be unit vectors')
    if np.any(np.abs((q * w).sum(axis=1)) > _INVARIANT_TOL * max(1.0, np.abs(w).max())):
        raise ValueError('w_link_world: rows must be normal to q_link_world (w_i . q_i = 0)')
    err = np.abs(np.swapaxes(rot, 1, 2) @ rot - np.eye(3)).max(axis=(1, 2))
    if err[0] > _INVARIANT_TOL or np.linalg.det(rot[0]) <= 0.0:
        raise ValueError('R_world_payload: must be a rotation matrix')
    if np.any(err[1:] > _INVARIANT_TOL) or np.any(np.linalg.det(rot[1:]) <= 0.0):
        raise ValueError('R_world_drone: must be rotation matrices')


@dataclass(frozen=True, eq=False)
class Accelerations:
    """Accelerations of eq. (1) at one state under given inputs, plus derived quantities.

    Parameters
    ----------
    acc_payload_world : (3,) array
        ``ddp_o`` [m/s^2], ``world_ned`` (kinematic acceleration, gravity included).
    domega_payload : (3,) array
        ``dw_o`` [rad/s^2], ``payload_frd``.
    dw_link_world : (4, 3) array
        ``dw_i`` [rad/s^2], ``world_ned``.
    domega_drone : (4, 3) array
        ``dOmega_i`` [rad/s^2], each drone's body FRD frame.
    dq_link_world : (4, 3) array
        ``dq_i = w_i x q_i`` [1/s], ``world_ned``.
    ddq_link_world : (4, 3) array
        ``ddq_i = dw_i x q_i - |w_i|^2 q_i`` [1/s^2], ``world_ned`` (eq. 28's left side).
    pos_drone_world, vel_drone_world, acc_drone_world : (4, 3) arrays
        Drone positions [m] (eq. 25), velocities [m/s] and accelerations [m/s^2] (eq. 27),
        ``world_ned``.
    force_drone_world : (4, 3) array
        ``u_i = -T_i R_i e3`` [N], ``world_ned``.
    tension_link : (4,) array
        ``f_i`` [N]: the link pulls the payload joint with ``mu_i = -f_i q_i`` and the drone
        with ``+f_i q_i`` (positive = tension, negative = compression).
    """

    acc_payload_world: np.ndarray
    domega_payload: np.ndarray
    dw_link_world: np.ndarray
    domega_drone: np.ndarray
    dq_link_world: np.ndarray
    ddq_link_world: np.ndarray
    pos_drone_world: np.ndarray
    vel_drone_world: np.ndarray
    acc_drone_world: np.ndarray
    force_drone_world: np.ndarray
    tension_link: np.ndarray


@dataclass(frozen=True, eq=False)
class DroneKinematics:
    """Drone positions [m], velocities [m/s], accelerations [m/s^2] (4, 3), ``world_ned``.

    ``acc_world`` is None when no :class:`Accelerations` was given.
    """

    pos_world: np.ndarray
    vel_world: np.ndarray
    acc_world: np.ndarray = None


@dataclass(frozen=True, eq=False)
class HoverInputs:
    """Static-equilibrium inputs returned by :func:`hover_inputs`.

    Parameters
    ----------
    thrust : (4,) array
        ``T_i`` [N].
    torque_body : (4, 3) array
        ``tau_i`` [N m] (zero), drone body FRD.
    R_world_drone : (4, 3, 3) array
        Drone attitudes with body -z along ``u_i`` (yaw kept as close as possible to the
        given state's).
    tension_link : (4,) array
        Link tensions ``f_i`` [N] (minimum-norm solution when the statics are
        underdetermined, e.g. vertical links).
    force_drone_world : (4, 3) array
        ``u_i`` [N], ``world_ned``.
    state : SystemState
        The input state with ``R_world_drone`` replaced by the aligned attitudes.
    """

    thrust: np.ndarray
    torque_body: np.ndarray
    R_world_drone: np.ndarray
    tension_link: np.ndarray
    force_drone_world: np.ndarray
    state: SystemState


def _check_inputs(thrust, torque_body) -> tuple:
    return (validate.finite_array('thrust', thrust, (N_DRONES,)),
            validate.finite_array('torque_body', torque_body, (N_DRONES, 3)))


def _geometry(params: SystemParams, y: np.ndarray) -> list:
    """The input-independent part of eq. (1) at the packed state ``y``.

    Eq. (1) is affine in the inputs (``u_i = -T_i R_i e3`` and ``tau_i`` enter linearly), so
    everything that depends on the state alone is computed here once per state: the
    rotational kinematics ``dR = R Omega^x``, the gyroscopic terms, the link geometry, the 6x6
    matrix of the payload system and (filled lazily by :func:`_deriv`) its Cholesky factor.
    :func:`step` keeps the geometry of the state it returns, so the first RK4 stage of the
    next step reuses it (the same numbers a fresh evaluation would compute).

    Returns a list ``[base, rot, q, w, omega, r_o, gyro, s, skq, qx, mb, w2, g6, mass6,
    factor]``; ``base`` is the (90,) derivative with the input-independent entries filled.
    """
    c = params._c
    q = y[_SL_Q].reshape(N_DRONES, 3)
    w = y[_SL_W].reshape(N_DRONES, 3)
    rot = y[_SL_ROT].reshape(5, 3, 3)
    omega = y[_SL_OMEGA].reshape(5, 3)
    r_o = rot[0]
    base = np.empty(_N_PACKED)
    base[_SL_POS] = y[_SL_VEL]
    # Rotational kinematics and gyroscopic terms of payload and drones, batched (5 bodies).
    sk5 = (omega @ _SKEW_MAP).reshape(5, 3, 3)                  # Omega^x
    d_rot = base[_SL_ROT].reshape(5, 3, 3)
    np.matmul(rot, sk5, out=d_rot)                              # dR = R Omega^x
    gyro = sk5 @ (c['J_all'] @ omega[:, :, None])               # Omega x J Omega (5, 3, 1)
    # Payload/link geometry.
    s = c['rho'] @ r_o.T                                        # R_o rho_i (4, 3)
    skq = (q @ _SKEW_MAP).reshape(N_DRONES, 3, 3)               # q_i^x
    qx = skq @ np.concatenate((s[:, :, None], w[:, :, None]), axis=2)   # [q x s, q x w]
    np.negative(qx[:, :, 1], out=base[_SL_Q].reshape(N_DRONES, 3))   # dq = w x q
    mb = (d_rot[0] @ (sk5[0] @ c['m_rhoT'])).T                  # m_i R_o w^x w^x rho_i
    w2 = _ADD_REDUCE(w * w, axis=1)                             # |w_i|^2
    g6 = np.concatenate((q, qx[:, :, 0] @ r_o), axis=1)         # [q_i; n_i] (4, 6)
    mass6 = (g6.T * c['m_row']) @ g6
    mass6 += c['mass6']
    return [base, rot, q, w, omega, r_o, gyro, s, skq, qx, mb, w2, g6, mass6, None]


_LAPACK = []   # the module of dposv and dpotrs, once loaded (_lapack)


def _lapack():
    """scipy's LAPACK wrappers (``scipy.linalg.lapack.dposv`` and ``dpotrs`` are the
    functions of its extension ``scipy.linalg._flapack``), loaded on first use.

    The compiled backend (the default) comes here only for the initial state
    (:func:`payload_sim.simulator.start`), on every flight's critical path: ``import
    scipy.linalg`` takes 0.26-0.33 s (its array-API layer imports most of numpy's
    submodules), the extension alone 5 ms. So the extension is loaded by itself (as
    ``scipy.linalg._flapack``: a later ``import scipy.linalg`` finds it loaded and uses
    the same functions, tested); where that fails, from ``scipy.linalg``.
    """
    if not _LAPACK:
        import sys
        module = sys.modules.get('scipy.linalg._flapack')
        if module is None:
            try:
                module = _load_flapack()
            except (ImportError, OSError, StopIteration):
                module = None
        if module is None:
            from scipy.linalg import lapack as module
        _LAPACK.append(module)
    return _LAPACK[0]


def _load_flapack():
    """``scipy.linalg._flapack`` loaded from its file without the packages above it."""
    import importlib.machinery
    import importlib.util
    import pathlib
    spec = importlib.util.find_spec('scipy')      # finds it, does not import it
    if spec is None or spec.origin is None:
        return None
    folder = pathlib.Path(spec.origin).parent / 'linalg'
    path = next(folder / f'_flapack{suffix}' for suffix in importlib.machinery.EXTENSION_SUFFIXES
                if (folder / f'_flapack{suffix}').is_file())
    spec = importlib.util.spec_from_file_location('scipy.linalg._flapack', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _solve_spd(geo: list, rhs: np.ndarray) -> np.ndarray:
    """``mass6^-1 rhs`` by Cholesky (LAPACK dposv/dpotrs), the factor kept in ``geo``.

    ``mass6 = diag(m_o I, J_o) + sum m_i g_i g_i^T`` is symmetric positive definite, so
    Cholesky is exact where LU (np.linalg.solve) is, and its direct LAPACK call costs a
    fraction of np.linalg.solve's overhead. Should LAPACK report failure (never for finite
    data) np.linalg.solve decides, as before.
    """
    lapack = _lapack()
    factor = geo[14]
    if factor is not None:
        x, info = lapack.dpotrs(factor, rhs)
    else:
        factor, x, info = lapack.dposv(geo[13], rhs)
        if info == 0:
            geo[14] = factor
    if info != 0:
        return np.linalg.solve(geo[13], rhs)
    return x


def _deriv(params: SystemParams, y: np.ndarray, neg_thrust_col: np.ndarray,
           torque_col: np.ndarray, full: bool = False, geo: list = None):
    """Time derivative of the packed state (eq. 1 + kinematics); see the module docstring.

    Written for speed (few, batched numpy calls). ``neg_thrust_col`` is ``-T`` as (4, 1) [N],
    ``torque_col`` is ``tau`` as (4, 3, 1) [N m]; ``geo`` is :func:`_geometry` of ``y``
    (computed here if None). The 6x6 system is solved for ``x' = [ddp_o - G; -dw_o]`` with
    ``g'_i = [q_i; n_i]`` (same matrix up to the sign flip of the second block). Returns the
    (90,) derivative and, with ``full``, a tuple of derived quantities.
    """
    c = params._c
    if geo is None:
        geo = _geometry(params, y)
    base, rot, q, w, omega, r_o, gyro, s, skq, qx, mb, w2, g6 = geo[:13]
    dy = base.copy()
    np.matmul(c['J_drone_inv'], torque_col - gyro[1:],
              out=dy[_SL_DOMEGA_D].reshape(N_DRONES, 3, 1))     # attitude line of eq. (1)
    u = neg_thrust_col * rot[1:, :, 2]                          # u_i = -T_i R_i e3
    v = u - mb
    c_i = _ADD_REDUCE(q * v, axis=1)
    c_i -= c['m_l'] * w2
    rhs = c_i @ g6
    rhs[3:] += gyro[0, :, 0]
    x = _solve_spd(geo, rhs)                                    # [ddp_o - G; -dw_o]
    dy[_SL_VEL] = x[:3] + c['G']
    np.negative(x[3:], out=dy[_SL_DOMEGA_O])
    # t_i = joint acceleration - G - u_i / m_i = x1 + R_o (dw_o x rho_i) + b_i - u_i / m_i
    t = (c['rho_skew'] @ x[3:]).reshape(N_DRONES, 3) @ r_o.T
    t += x[:3]
    t -= v * c['inv_m_col']
    dw = dy[_SL_W].reshape(N_DRONES, 3)
    np.matmul(skq, t[:, :, None], out=dw[:, :, None])
    dw *= c['inv_l']                                            # link line of eq. (1)
    if not full:
        return dy
    dq = dy[_SL_Q].reshape(N_DRONES, 3)
    ddq = np.matmul(skq, dw[:, :, None])[:, :, 0]               # q x dw = -(dw x q)
    ddq += w2[:, None] * q
    ddq *= -1.0                                                 # dw x q - |w|^2 q
    l_len = params.link_length
    acc_d = t + u * c['inv_m_col']                              # joint acceleration - G
    acc_d += c['G']
    acc_d -= l_len * ddq                                        # eq. (27)
    pos_d = s - l_len * q
    pos_d += y[_SL_POS]                                         # eq. (25)
    vel_d = (c['rho_skew'] @ omega[0]).reshape(N_DRONES, 3) @ r_o.T    # -(R_o w x rho)
    vel_d += l_len * dq
    np.subtract(y[_SL_VEL], vel_d, out=vel_d)
    tension = c['m_col'][:, 0] * (g6 @ x) - c_i
    return dy, (dq, ddq, pos_d, vel_d, acc_d, u, tension)


def _accelerations_packed(params: SystemParams, y: np.ndarray, neg_thrust_col: np.ndarray,
                          torque_col: np.ndarray, geo: list = None) -> Accelerations:
    dy, (dq, ddq, pos_d, vel_d, acc_d, u, tension) = _deriv(
        params, y, neg_thrust_col, torque_col, full=True, geo=geo)
    dy.flags.writeable = False
    for arr in (ddq, pos_d, vel_d, acc_d, u, tension):
        arr.flags.writeable = False
    return Accelerations(dy[_SL_VEL], dy[_SL_DOMEGA_O], dy[_SL_W].reshape(N_DRONES, 3),
                         dy[_SL_DOMEGA_D].reshape(N_DRONES, 3), dq, ddq, pos_d, vel_d, acc_d,
                         u, tension)


def accelerations(params: SystemParams, state: SystemState, thrust,
                  torque_body) -> Accelerations:
    """Evaluate eq. (1) (with errata item 1) at ``state`` under the given inputs.

    Parameters
    ----------
    params : SystemParams
    state : SystemState
    thrust : (4,) array
        ``T_i`` [N] along each drone's body -z axis.
    torque_body : (4, 3) array
        ``tau_i`` [N m], each drone's body FRD frame.

    Returns
    -------
    Accelerations
        Payload/link/drone accelerations and derived kinematics (see the class).

    Raises
    ------
    ValueError
        Non-finite or wrongly shaped inputs.
    """
    thrust, torque_body = _check_inputs(thrust, torque_body)
    return _accelerations_packed(params, state._packed, -thrust[:, None],
                                 torque_body[:, :, None], geo=_state_geometry(params, state))


def _project(y: np.ndarray) -> None:
    """In place: normalise q_i, remove w_i's component along q_i, orthonormalise rotations.

    Rotations get one Newton-Schulz polar step ``R <- R (3 I - R^T R) / 2``, which maps an
    orthonormality error ``eps`` to ``O(eps^2)`` and agrees with the SVD polar projection of
    :func:`payload_common.so3.orthonormalize` to that order (RK4 leaves ``eps`` ~ 1e-11 per
    step at flight rates, so the result is orthonormal to round-off). Should a rotation ever
    drift by more than ``_ORTHO_FALLBACK`` the exact SVD projection is used instead.
    """
    q = y[_SL_Q].reshape(N_DRONES, 3)
    q /= np.sqrt(_ADD_REDUCE(q * q, axis=1))[:, None]
    w = y[_SL_W].reshape(N_DRONES, 3)
    w -= _ADD_REDUCE(w * q, axis=1)[:, None] * q
    rot = y[_SL_ROT].reshape(5, 3, 3)
    dev = np.swapaxes(rot, 1, 2) @ rot
    dev -= _EYE3                                                # R^T R - I
    if np.abs(dev).max() > _ORTHO_FALLBACK:
        rot[...] = so3.orthonormalize(rot)
    else:
        dev *= -0.5
        dev += _EYE3                                            # (3 I - R^T R) / 2
        rot[...] = rot @ dev


def step(params: SystemParams, state: SystemState, thrust, torque_body, dt: float,
         substeps: int = 1) -> tuple:
    """Advance the system by ``dt`` [s] with inputs held constant (zero-order hold).

    Classical RK4, ``substeps`` steps of ``dt / substeps``, then a re-projection onto the
    constraint manifold (see the module docstring for the measured accuracy).

    Parameters
    ----------
    params : SystemParams
    state : SystemState
    thrust : (4,) array
        ``T_i`` [N], held over ``dt``.
    torque_body : (4, 3) array
        ``tau_i`` [N m], drone body FRD, held over ``dt``.
    dt : float
        Step [s], > 0.
    substeps : int
        RK4 steps per call, >= 1.

    Returns
    -------
    (SystemState, Accelerations)
        The state at ``t + dt`` and the accelerations at that state under the held inputs
        (what an accelerometer would report at the next sample).

    Raises
    ------
    ValueError
        Non-finite inputs or state, ``dt <= 0``, ``substeps < 1``, or a non-finite result.
    """
    thrust, torque_body = _check_inputs(thrust, torque_body)
    dt = validate.check_dt(dt)
    substeps = validate.integer('substeps', substeps, 1)
    # A SystemState is finite by construction (checked by its constructor, or by the
    # integration check below for states returned here), so it is not re-checked.
    y = state._packed
    h = dt / int(substeps)
    half = 0.5 * h
    sixth = h / 6.0
    neg_thrust_col = -thrust[:, None]
    torque_col = torque_body[:, :, None]
    geo = _state_geometry(params, state)
    for _ in range(int(substeps)):
        k1 = _deriv(params, y, neg_thrust_col, torque_col, geo=geo)
        k2 = _deriv(params, y + half * k1, neg_thrust_col, torque_col)
        k3 = _deriv(params, y + half * k2, neg_thrust_col, torque_col)
        k4 = _deriv(params, y + h * k3, neg_thrust_col, torque_col)
        k2 += k3
        k2 *= 2.0
        k1 += k2
        k1 += k4
        k1 *= sixth
        y = y + k1
        geo = None
    if not validate.all_finite(y):
        raise ValueError('step: integration produced non-finite values')
    _project(y)
    new_state = _state_from_packed(y)
    acc = _accelerations_packed(params, y, neg_thrust_col, torque_col,
                                geo=_state_geometry(params, new_state))
    return new_state, acc


def _state_geometry(params: SystemParams, state: SystemState) -> list:
    """:func:`_geometry` of ``state``, computed once and kept on the (immutable) state."""
    cached = state.__dict__.get('_geometry')
    if cached is not None and cached[0] is params:
        return cached[1]
    geo = _geometry(params, state._packed)
    state.__dict__['_geometry'] = (params, geo)
    return geo


def drone_positions(params: SystemParams, state: SystemState) -> np.ndarray:
    """Drone positions ``p_i = p_o + R_o rho_i - l q_i`` [m], eq. (25), (4, 3) ``world_ned``.

    :func:`payload_common.geometry.drone_positions` of the state (:func:`step` computes the
    same in its fused path; ``test/test_dynamics.py`` holds them equal).
    """
    return geometry.drone_positions(state.pos_world, state.R_world_payload,
                                    params.joint_offsets_payload, params.link_length,
                                    state.q_link_world)


def drone_kinematics(params: SystemParams, state: SystemState,
                     acc: Accelerations = None) -> DroneKinematics:
    """Drone positions (eq. 25), velocities and, given ``acc``, accelerations (eq. 27).

    The functions of :mod:`payload_common.geometry` applied to the state.

    Parameters
    ----------
    params : SystemParams
    state : SystemState
    acc : Accelerations, optional
        Accelerations at ``state`` (e.g. from :func:`step`); without it ``acc_world`` is None.

    Returns
    -------
    DroneKinematics
        (4, 3) arrays in ``world_ned`` [m], [m/s], [m/s^2].
    """
    rho, l_len, r_o = params.joint_offsets_payload, params.link_length, state.R_world_payload
    pos = drone_positions(params, state)
    vel = geometry.drone_velocities(state.vel_world, r_o, state.omega_payload, rho, l_len,
                                    geometry.link_rate(state.w_link_world, state.q_link_world))
    if acc is None:
        return DroneKinematics(pos, vel, None)
    acc_d = geometry.drone_accelerations(acc.acc_payload_world, r_o, state.omega_payload,
                                         acc.domega_payload, rho, l_len, acc.ddq_link_world)
    return DroneKinematics(pos, vel, acc_d)


def formation_link_directions(params: SystemParams, r_x: float, r_y: float,
                              R_world_payload=None) -> np.ndarray:
    """Link vectors of the paper's formation (Prop. 6, eq. 16, errata item 3), (4, 3).

    :func:`payload_common.geometry.formation_link_directions` with this system's joints and
    link length: drones 1-2 ``r_x`` [m] apart along the payload x axis and 3-4 ``r_y`` [m]
    along y, rotated to ``world_ned`` by ``R_world_payload`` (identity by default).
    """
    return geometry.formation_link_directions(params.joint_offsets_payload,
                                              params.link_length, r_x, r_y, R_world_payload)


def initial_state(params: SystemParams, pos_world, q_link_world, R_world_payload=None,
                  vel_world=None, omega_payload=None, w_link_world=None,
                  R_world_drone=None, omega_drone=None) -> SystemState:
    """Build a :class:`SystemState`; omitted velocities are zero, rotations identity.

    ``q_link_world`` (4, 3) rows are normalised here; ``w_link_world`` (if given) is
    projected normal to them. See :class:`SystemState` for frames and units.
    """
    del params  # same signature as the other helpers; the state does not depend on it
    q = np.array(q_link_world, dtype=float)
    if q.shape != (N_DRONES, 3):
        raise ValueError(f'q_link_world: expected shape (4, 3), got {q.shape}')
    norm = np.linalg.norm(q, axis=1)
    if not (validate.all_finite(norm) and np.all(norm > 0.0)):
        raise ValueError('q_link_world: rows must be finite and non-zero')
    q /= norm[:, None]
    w = np.zeros((N_DRONES, 3)) if w_link_world is None else np.array(w_link_world, float)
    if w.shape == (N_DRONES, 3):
        w = w - (w * q).sum(axis=1)[:, None] * q
    return SystemState(
        pos_world=pos_world,
        vel_world=np.zeros(3) if vel_world is None else vel_world,
        R_world_payload=np.eye(3) if R_world_payload is None else R_world_payload,
        omega_payload=np.zeros(3) if omega_payload is None else omega_payload,
        q_link_world=q, w_link_world=w,
        R_world_drone=np.tile(np.eye(3), (N_DRONES, 1, 1)) if R_world_drone is None
        else R_world_drone,
        omega_drone=np.zeros((N_DRONES, 3)) if omega_drone is None else omega_drone)


def hover_inputs(params: SystemParams, state: SystemState) -> HoverInputs:
    """Exact static-equilibrium inputs for a state at rest.

    Solves ``sum f_i q_i = m_o G`` and ``sum rho_i x R_o^T (f_i q_i) = 0`` for the link
    tensions (minimum norm), then ``u_i = -m_i G - f_i q_i``, ``T_i = |u_i|`` and drone
    attitudes with body -z along ``u_i`` (heading kept from ``state``), ``tau_i = 0``.

    Raises
    ------
    ValueError
        If the state is not at rest or its link directions admit no static equilibrium.
    """
    y = state._packed
    if (np.any(y[_SL_VEL] != 0.0) or np.any(y[_SL_W] != 0.0)
            or np.any(y[_SL_OMEGA] != 0.0)):
        raise ValueError('state: hover_inputs needs a state at rest (all velocities zero)')
    q = state.q_link_world
    r_o = state.R_world_payload
    grav = params._c['G']
    a_mat = np.concatenate(
        (q.T, so3.cross(params.joint_offsets_payload, q @ r_o).T), axis=0)   # (6, 4)
    rhs = np.concatenate((params.payload_mass * grav, np.zeros(3)))
    tension, *_ = np.linalg.lstsq(a_mat, rhs, rcond=None)
    resid = np.abs(a_mat @ tension - rhs).max()
    if resid > 1e-9 * max(1.0, params.payload_mass * params.gravity):
        raise ValueError(f'q_link_world: no static equilibrium (residual {resid:.3g} N)')
    u = -params.drone_mass[:, None] * grav - tension[:, None] * q
    thrust = np.linalg.norm(u, axis=1)
    if np.any(thrust <= 0.0):
        raise ValueError('hover needs positive thrust on every drone')
    z_b = -u / thrust[:, None]
    x_c = state.R_world_drone[:, :, 0]
    x_b = x_c - (x_c * z_b).sum(axis=1)[:, None] * z_b
    x_norm = np.linalg.norm(x_b, axis=1)
    bad = x_norm < 1e-6
    if np.any(bad):
        alt = np.array([0.0, 1.0, 0.0])
        x_b[bad] = alt - (z_b[bad] @ alt)[:, None] * z_b[bad]
        x_norm = np.linalg.norm(x_b, axis=1)
    x_b /= x_norm[:, None]
    y_b = so3.cross(z_b, x_b)
    r_d = np.stack((x_b, y_b, z_b), axis=2)
    new_state = SystemState(state.pos_world, state.vel_world, state.R_world_payload,
                            state.omega_payload, state.q_link_world, state.w_link_world,
                            r_d, state.omega_drone)
    torque = np.zeros((N_DRONES, 3))
    return HoverInputs(thrust=thrust, torque_body=torque, R_world_drone=new_state.R_world_drone,
                       tension_link=tension, force_drone_world=u, state=new_state)


def total_energy(params: SystemParams, state: SystemState) -> float:
    """Kinetic + gravitational potential energy [J] of payload and drones.

    Includes the payload's and drones' rotational kinetic energy; the potential is
    ``-g (m_o z_o + sum m_i z_i)`` (NED: z down). Links are massless.
    """
    kin = drone_kinematics(params, state)
    m_d = params.drone_mass
    ke = 0.5 * params.payload_mass * float(state.vel_world @ state.vel_world)
    ke += 0.5 * float(state.omega_payload @ params.payload_inertia @ state.omega_payload)
    ke += 0.5 * float((m_d * (kin.vel_world ** 2).sum(axis=1)).sum())
    j_om = (params.drone_inertia @ state.omega_drone[:, :, None])[:, :, 0]
    ke += 0.5 * float((state.omega_drone * j_om).sum())
    pe = -params.gravity * (params.payload_mass * state.pos_world[2]
                            + float(m_d @ kin.pos_world[:, 2]))
    return ke + pe
