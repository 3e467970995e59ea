"""Force allocation of the payload (paper Definition-2, Lemma-2, Lemma-3; eqs. 8-24).

Frames and conventions: ``world_ned`` (NED) and ``payload_frd``; ``R_o = R_world_payload``.
Links are indexed 0..3 for the paper's drones 1..4, with the joint offsets (Assumption-1)
``rho_1 = [d1, 0, 0]``, ``rho_2 = [-d1, 0, 0]``, ``rho_3 = [0, d2, 0]``, ``rho_4 = [0, -d2, 0]``
in ``payload_frd``. ``mu_i`` [N] is the force link i applies to the payload (world_ned),
``mu_i = -f_i q_i`` with ``f_i >= 0`` and ``q_i`` the unit vector from drone i to its joint.

Payload dynamics (eq. 8/9): ``X = B mu + D``, ``X = [ddp_o (world); domega_o (body)]``,
``D = [G; -J^-1 (omega x J omega)]``, ``B`` of eq. (10); ``Z = X - D`` (eq. 11).

Errata applied (``docs/paper_errata.md``):

* 3: for ``r_x > 2 d1`` the force component is ``mu_1^o(1) = +f1 h1``, so ``k1, k2 > 0``.
  The sign-general form used here is ``k = h sqrt(S / (1 - h^2))`` (eq. 20 with ``k = h f``),
  which is the corrected ``+sqrt(S / (1/h^2 - 1))`` for ``h > 0`` and stays right for
  ``r < 2 d`` (``h < 0``).
* 4: ``h2 = (r_y^d - 2 |rho_3(2)|) / (2 l)`` and eq. (20) uses ``1 / h2^2``.
* The geometry of eq. (16) with ``q_i`` pointing from drone to joint (eq. 25) reads
  ``r_x = 2 d1 - 2 l q_1^o(1)``: the target is ``q_1^o(1) = -h1``, ``q_3^o(2) = -h2``.
* 6: eq. (19) assumes that the min-norm solution splits the other force components
  equally. It does so exactly when no torque is requested (``J Z(4:6) = 0``, any ``R_o``);
  with an angular-acceleration demand the split is unequal and the formation has a small
  residual (measured: about 10 um at 0.1 rad/s^2, 0.2 mm at 0.5 rad/s^2 per axis).
  ``formation_mode='exact'`` removes it: ``k1`` only sets ``mu_1^o(1) = -mu_2^o(1)`` and
  no other component of the min-norm solution depends on it (rho_1, rho_2 lie on the x
  axis), so ``k1`` is solved from the true separation
  ``k1/f1 + k1/f2 = 2 h1`` (``f_i = sqrt(k1^2 + s_i)``, ``s_i`` the squared remaining
  components of ``mu_i^o``) by a safeguarded Newton iteration; likewise ``k2``.

Implementation (exact, cheap): the min-norm solution of ``B_ext mu = Z_ext`` (eq. 23) only
depends on the solution set, which is unchanged by multiplying the first six rows by the
invertible ``blockdiag(m_o R_o^T, J_o)`` and by the orthogonal change of variables
``mu_i^o = R_o^T mu_i`` (norm preserving). In body coordinates the system matrix ``A`` is
constant (it depends only on ``d1, d2``), so its pseudo-inverse is precomputed once and a
step costs one 12x10 product. :func:`solve_reference` is the literal eq. (10)/(22)/(23)
implementation in ``world_ned``; the tests check both agree to round-off.
"""
from dataclasses import dataclass
import functools
import math

import numpy as np
from payload_common import geometry, so3
from payload_common import validate

N_LINKS = 4
_MIN_FORCE = 1e-9  # [N] below this a link direction is undefined (nominal one is used)


@dataclass(frozen=True, eq=False)
class PinvConfig:
    """Payload parameters known to the payload controller (values from the parameter schema).

    Attributes
    ----------
    mass : float
        Payload mass m_o [kg].
    inertia : (3,) or (3, 3) array
        Payload centroidal inertia J_o in payload_frd [kg m^2]; a (3,) value is the diagonal.
        Stored as (3, 3), symmetric positive definite.
    d1, d2 : float
        Joint offsets |rho_1(1)| = |rho_2(1)| and |rho_3(2)| = |rho_4(2)| [m].
    link_length : float
        Link length l [m].
    r_x_des, r_y_des : float
        Desired drone separations r_x^d (drones 1-2) and r_y^d (drones 3-4) along the
        payload_frd x and y axes [m]; must satisfy Remark-2 (eq. 24), see below.
    gravity : float
        g_e [m/s^2].
    formation_mode : str
        ``'paper'``: k1, k2 from eq. (20) (errata 3-4); ``'exact'``: k1, k2 such that the
        separations of eq. (16) hold exactly (erratum 6, module doc).

    Notes
    -----
    Remark-2 (eq. 24) with eq. (20): ``|h| < 1`` is needed for a finite link force, i.e.
    ``2 (d1 - l) < r_x^d < 2 (d1 + l)``, and ``r_x^d > 0`` (the paper's bound); likewise for
    ``r_y^d`` with ``d2``. A violation raises ValueError naming the bound.
    """

    mass: float
    inertia: np.ndarray
    d1: float
    d2: float
    link_length: float
    r_x_des: float
    r_y_des: float
    gravity: float
    formation_mode: str

    def __post_init__(self):
        validate.one_of('formation_mode', self.formation_mode, ('paper', 'exact'))
        for name in ('mass', 'd1', 'd2', 'link_length', 'gravity'):
            object.__setattr__(self, name, validate.positive(name, getattr(self, name)))
        inertia = validate.finite_array('inertia', self.inertia)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3):
            raise ValueError(f'inertia must have shape (3,) or (3, 3), got {inertia.shape}')
        inertia = validate.spd('inertia', inertia).copy()
        inertia.setflags(write=False)
        object.__setattr__(self, 'inertia', inertia)
        for name, d in (('r_x_des', self.d1), ('r_y_des', self.d2)):
            r = validate.finite(name, getattr(self, name))
            upper = 2.0 * (d + self.link_length)
            lower = max(0.0, 2.0 * (d - self.link_length))
            if not lower < r < upper:
                raise ValueError(
                    f'{name} = {r!r} violates Remark-2 (eq. 24): need '
                    f'{lower:g} < {name} < 2 (d + l) = {upper:g} [m]')
            object.__setattr__(self, name, r)

    @functools.cached_property
    def h(self) -> tuple:
        """``(h1, h2)`` of eq. (18) with erratum 4 (dimensionless, ``|h| < 1``)."""
        return geometry.formation_h(self.rho_body, self.link_length, self.r_x_des,
                                    self.r_y_des)

    @functools.cached_property
    def inertia_rows(self) -> tuple:
        """J_o as nested Python floats (fast scalar path of :func:`solve`)."""
        return tuple(tuple(row) for row in self.inertia.tolist())

    @functools.cached_property
    def rho_body(self) -> np.ndarray:
        """(4, 3) joint offsets rho_i in payload_frd [m] (Assumption-1)."""
        rho = geometry.joint_offsets(self.d1, self.d2)
        rho.setflags(write=False)
        return rho

    @functools.cached_property
    def inertia_inv(self) -> np.ndarray:
        """(3, 3) J_o^-1 [1/(kg m^2)]."""
        inv = np.linalg.inv(self.inertia)
        inv.setflags(write=False)
        return inv

    @functools.cached_property
    def a_body_pinv(self) -> np.ndarray:
        """(12, 10) pseudo-inverse of the constant body-frame system matrix (module doc)."""
        a = body_system_matrix(self)
        pinv = a.T @ np.linalg.inv(a @ a.T)
        pinv.setflags(write=False)
        return pinv

    @functools.cached_property
    def q_nominal_body(self) -> np.ndarray:
        """(4, 3) hover link directions in payload_frd that realise eq. (16) exactly."""
        q = geometry.formation_link_directions(self.rho_body, self.link_length, self.r_x_des,
                                               self.r_y_des)
        q.setflags(write=False)
        return q


@dataclass(frozen=True, eq=False)
class PinvResult:
    """Output of the PINV module (eqs. 12/23 and 13).

    Attributes
    ----------
    mu_world : (4, 3) array
        Desired link forces on the payload mu_i^d in world_ned [N].
    force : (4,) array
        Desired force magnitudes f_i^d = |mu_i^d| [N].
    q_des_world : (4, 3) array
        Desired unit link vectors q_i^d = -mu_i^d / f_i^d in world_ned (drone to joint).
    k : (2,) array
        (k1, k2) of eq. (20) [N] (zeros for the plain Lemma-2 solution).
    """

    mu_world: np.ndarray
    force: np.ndarray
    q_des_world: np.ndarray
    k: np.ndarray


def d_vector(cfg: PinvConfig, omega_body: np.ndarray) -> np.ndarray:
    """``D = [G; -J^-1 (omega x J omega)]`` of eq. (9), shape (6,) [m/s^2; rad/s^2]."""
    omega = np.asarray(omega_body, dtype=float)
    gyro = so3.skew(omega) @ (cfg.inertia @ omega)
    return np.concatenate([[0.0, 0.0, cfg.gravity], -cfg.inertia_inv @ gyro])


def b_matrix(cfg: PinvConfig, r_world_payload: np.ndarray) -> np.ndarray:
    """``B`` of eq. (10), shape (6, 12): maps mu (world_ned, [N]) to X [m/s^2; rad/s^2]."""
    r_t = np.asarray(r_world_payload, dtype=float).T
    top = np.hstack([np.eye(3) / cfg.mass] * N_LINKS)
    bottom = np.hstack([cfg.inertia_inv @ so3.skew(rho) @ r_t for rho in cfg.rho_body])
    return np.vstack([top, bottom])


def b_ext_matrix(cfg: PinvConfig, r_world_payload: np.ndarray) -> np.ndarray:
    """``B_ext = [B; B_t]`` of eqs. (21)-(22), shape (10, 12)."""
    r_t = np.asarray(r_world_payload, dtype=float).T
    b_x = r_t[0]  # (R_o^T [1, 0, 0]^T)^T as a row acting on mu_i: mu_i^o(1)
    b_y = r_t[1]
    n3 = np.zeros(3)
    b_t = np.array([
        np.concatenate([b_x, b_x, n3, n3]),
        np.concatenate([n3, n3, b_y, b_y]),
        np.concatenate([b_x, n3, n3, n3]),
        np.concatenate([n3, n3, b_y, n3]),
    ])
    return np.vstack([b_matrix(cfg, r_world_payload), b_t])


def body_system_matrix(cfg: PinvConfig) -> np.ndarray:
    """Constant (10, 12) matrix ``A`` with ``A mu^o = [F^o; T^o; 0; 0; k1; k2]``.

    ``mu^o`` stacks ``mu_i^o = R_o^T mu_i`` [N]; ``F^o = m_o R_o^T Z(1:3)`` [N] and
    ``T^o = J_o Z(4:6)`` [N m]; the last four rows are eqs. (14)-(15).
    """
    a = np.zeros((10, 12))
    for i, rho in enumerate(cfg.rho_body):
        a[0:3, 3 * i:3 * i + 3] = np.eye(3)
        a[3:6, 3 * i:3 * i + 3] = so3.skew(rho)
    a[6, 0] = a[6, 3] = 1.0      # mu_1^o(1) + mu_2^o(1) = 0
    a[7, 7] = a[7, 10] = 1.0     # mu_3^o(2) + mu_4^o(2) = 0
    a[8, 0] = 1.0                # mu_1^o(1) = k1
    a[9, 7] = 1.0                # mu_3^o(2) = k2
    return a


def formation_k(cfg: PinvConfig, force_body: np.ndarray) -> tuple:
    """``(k1, k2)`` of eq. (20) with errata 3-4 [N].

    Parameters
    ----------
    cfg : PinvConfig
    force_body : (3,) array
        ``Z^o = m_o R_o^T Z(1:3)``, the total link force requested in payload_frd [N].

    Returns
    -------
    (float, float)
        ``k = h sqrt(S / (1 - h^2))`` with ``S1 = (Z^o(2)/2)^2 + (Z^o(3)/4)^2`` and
        ``S2 = (Z^o(1)/2)^2 + (Z^o(3)/4)^2`` (eq. 19's equal-split assumption).
    """
    fx, fy, fz = (float(v) for v in force_body)
    h1, h2 = cfg.h
    s1 = 0.25 * fy * fy + 0.0625 * fz * fz
    s2 = 0.25 * fx * fx + 0.0625 * fz * fz
    return (h1 * math.sqrt(s1 / (1.0 - h1 * h1)), h2 * math.sqrt(s2 / (1.0 - h2 * h2)))


def _separation_k(h: float, s_a: float, s_b: float) -> float:
    """Solve ``k/sqrt(k^2 + s_a) + k/sqrt(k^2 + s_b) = 2 h`` for k (|h| < 1; erratum 6)."""
    if s_a <= 0.0 or s_b <= 0.0:
        return 0.0
    k = h * math.sqrt(0.5 * (s_a + s_b) / (1.0 - h * h))  # exact when s_a == s_b
    # phi is odd and strictly increasing: bracket the root, Newton with bisection fallback.
    lo, hi = (0.0, 2.0 * abs(k) + 1.0) if h >= 0.0 else (-2.0 * abs(k) - 1.0, 0.0)
    while (hi / math.sqrt(hi * hi + s_a) + hi / math.sqrt(hi * hi + s_b)) < 2.0 * h:
        hi *= 2.0
    while (lo / math.sqrt(lo * lo + s_a) + lo / math.sqrt(lo * lo + s_b)) > 2.0 * h:
        lo *= 2.0
    for _ in range(60):
        fa = k * k + s_a
        fb = k * k + s_b
        phi = k / math.sqrt(fa) + k / math.sqrt(fb) - 2.0 * h
        if phi > 0.0:
            hi = k
        else:
            lo = k
        dphi = s_a / (fa * math.sqrt(fa)) + s_b / (fb * math.sqrt(fb))
        k_new = k - phi / dphi
        if not lo < k_new < hi:
            k_new = 0.5 * (lo + hi)
        if abs(k_new - k) <= 1e-14 * (1.0 + abs(k)):
            return k_new
        k = k_new
    return k


def _directions(cfg: PinvConfig, mu_world: np.ndarray, r_world_payload: np.ndarray) -> tuple:
    """Eq. (13): magnitudes (4,) and unit vectors (4, 3) from forces (4, 3), world_ned."""
    force = np.sqrt(np.einsum('ij,ij->i', mu_world, mu_world))
    if force.min() > _MIN_FORCE:
        return force, mu_world / -force[:, None]
    nominal = cfg.q_nominal_body @ np.asarray(r_world_payload, dtype=float).T
    safe = np.where(force > _MIN_FORCE, force, 1.0)
    q = np.where((force > _MIN_FORCE)[:, None], -mu_world / safe[:, None], nominal)
    return force, q


def solve(cfg: PinvConfig, r_world_payload: np.ndarray, omega_body: np.ndarray,
          accel_des: np.ndarray, k: tuple = None) -> PinvResult:
    """Extended PINV (Lemma-3, eqs. 14-23 with errata 3-4), fast exact body-frame form.

    Parameters
    ----------
    cfg : PinvConfig
    r_world_payload : (3, 3) array
        Payload attitude R_o.
    omega_body : (3,) array
        Payload angular velocity in payload_frd [rad/s].
    accel_des : (6,) array
        ``X^d = [ddp_o^d (world_ned) [m/s^2]; domega_o^d (payload_frd) [rad/s^2]]``.
    k : (float, float), optional
        Override of (k1, k2) [N]; default from ``cfg.formation_mode`` (eq. 20, or the
        exact separation of erratum 6). Used by the tests to reproduce the printed (wrong)
        sign of erratum 3.

    Returns
    -------
    PinvResult
    """
    r = np.asarray(r_world_payload, dtype=float)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r.tolist()
    w0, w1, w2 = np.asarray(omega_body, dtype=float).tolist()
    a0, a1, a2, b0, b1, b2 = np.asarray(accel_des, dtype=float).tolist()
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = cfg.inertia_rows
    m = cfg.mass
    # Z = X^d - D; Z^o = m_o R_o^T Z(1:3) [N] (payload_frd), scalar arithmetic for speed.
    z2 = a2 - cfg.gravity
    fx = m * (r00 * a0 + r10 * a1 + r20 * z2)
    fy = m * (r01 * a0 + r11 * a1 + r21 * z2)
    fz = m * (r02 * a0 + r12 * a1 + r22 * z2)
    # J Z(4:6) = J domega^d + omega x (J omega) [N m].
    jw0 = j00 * w0 + j01 * w1 + j02 * w2
    jw1 = j10 * w0 + j11 * w1 + j12 * w2
    jw2 = j20 * w0 + j21 * w1 + j22 * w2
    tx = j00 * b0 + j01 * b1 + j02 * b2 + (w1 * jw2 - w2 * jw1)
    ty = j10 * b0 + j11 * b1 + j12 * b2 + (w2 * jw0 - w0 * jw2)
    tz = j20 * b0 + j21 * b1 + j22 * b2 + (w0 * jw1 - w1 * jw0)
    a_pinv = cfg.a_body_pinv
    if k is None:
        if cfg.formation_mode == 'paper':
            k = formation_k(cfg, (fx, fy, fz))
        else:
            # k1, k2 enter only mu_1^o(1), mu_2^o(1), mu_3^o(2), mu_4^o(2) (columns 8, 9).
            mf = (a_pinv[:, :6] @ np.array([fx, fy, fz, tx, ty, tz])).tolist()
            h1, h2 = cfg.h
            k = (_separation_k(h1, mf[1] ** 2 + mf[2] ** 2, mf[4] ** 2 + mf[5] ** 2),
                 _separation_k(h2, mf[6] ** 2 + mf[8] ** 2, mf[9] ** 2 + mf[11] ** 2))
    k1, k2 = float(k[0]), float(k[1])
    rhs = np.array([fx, fy, fz, tx, ty, tz, 0.0, 0.0, k1, k2])
    mu_world = (a_pinv @ rhs).reshape(N_LINKS, 3) @ r.T
    force, q = _directions(cfg, mu_world, r)
    return PinvResult(mu_world=mu_world, force=force, q_des_world=q, k=np.array([k1, k2]))


def solve_reference(cfg: PinvConfig, r_world_payload: np.ndarray, omega_body: np.ndarray,
                    accel_des: np.ndarray, k: tuple = None) -> PinvResult:
    """Literal eqs. (9)-(10), (20)-(23) in world_ned (reference for :func:`solve`).

    Same parameters and result as :func:`solve`.
    """
    r = np.asarray(r_world_payload, dtype=float)
    z = np.asarray(accel_des, dtype=float) - d_vector(cfg, omega_body)
    if k is None:
        k = formation_k(cfg, cfg.mass * r.T @ z[:3])
    b_ext = b_ext_matrix(cfg, r)
    z_ext = np.concatenate([z, [0.0, 0.0, k[0], k[1]]])
    mu = b_ext.T @ np.linalg.solve(b_ext @ b_ext.T, z_ext)
    mu_world = mu.reshape(N_LINKS, 3)
    force, q = _directions(cfg, mu_world, r)
    return PinvResult(mu_world=mu_world, force=force, q_des_world=q,
                      k=np.array([float(k[0]), float(k[1])]))


def solve_min_norm(cfg: PinvConfig, r_world_payload: np.ndarray, omega_body: np.ndarray,
                   accel_des: np.ndarray) -> PinvResult:
    """Plain Lemma-2 (eq. 12) solution without the formation constraints (Remark-1)."""
    r = np.asarray(r_world_payload, dtype=float)
    z = np.asarray(accel_des, dtype=float) - d_vector(cfg, omega_body)
    b = b_matrix(cfg, r)
    mu_world = (b.T @ np.linalg.solve(b @ b.T, z)).reshape(N_LINKS, 3)
    force, q = _directions(cfg, mu_world, r)
    return PinvResult(mu_world=mu_world, force=force, q_des_world=q, k=np.zeros(2))


def formation_distances(cfg: PinvConfig, r_world_payload: np.ndarray,
                        q_world: np.ndarray) -> tuple:
    """Drone separations ``(r_x, r_y)`` [m] in payload_frd implied by link directions.

    From eq. (25), ``p_i = p_o + R_o rho_i - l q_i``: ``r_x = e_x^T R_o^T (p_1 - p_2)`` and
    ``r_y = e_y^T R_o^T (p_3 - p_4)``.

    Parameters
    ----------
    cfg : PinvConfig
    r_world_payload : (3, 3) array
    q_world : (4, 3) array
        Unit link vectors in world_ned (drone to joint).
    """
    return geometry.formation_distances(cfg.rho_body, cfg.link_length, r_world_payload,
                                        q_world)
