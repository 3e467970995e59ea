"""Adaptive model-free controller (AMFC) of the paper's Lemma-1, with ``B = I``.

For a plant ``dx/dt = A x + B u + g`` with unknown ``A`` and ``g`` (eq. 6), Lemma-1 gives
(with ``B = I`` in every module of the paper, errata 10)::

    u      = dx_d - A_hat x - g_hat - zeta + (I + 2 P^-1 Q + A_hat) sigma - 1/4 R P sigma
    dP     = A_hat^T P + P A_hat - P R P + 2 Q
    dg_hat = -gamma1 P sigma - beta1 gamma1 g_hat
    dnu    = -gamma2 P M_sigma (x - sigma) - beta2 gamma2 nu,     A_hat = diag(nu)

with ``e = x_d - x`` (eq. 3), ``zeta = int_0^t e dt``, ``sigma = e + zeta`` and the initial
values ``P = I``, ``A_hat = 0``, ``g_hat = 0``, ``zeta = 0`` (errata 10).

Every matrix of the paper's Table I is diagonal (errata 8), so the law splits exactly into
``n`` independent scalar channels. :func:`step` is that fast path (plain Python floats per
channel, which is several times cheaper than NumPy on 3-vectors); :func:`step_matrix` is the
full-matrix reference (full ``Q, R, gamma1, gamma2, P``; ``A_hat`` diagonal through ``nu``)
and agrees with :func:`step` to round-off on diagonal data.

Discretisation (sampled data, one call per control period ``dt``)
----------------------------------------------------------------
The output ``u`` is computed from the state at the start of the step and held over ``dt``
(zero-order hold). The state is then advanced over ``dt`` with ``x``, ``x_d`` and therefore
``e`` and ``sigma`` frozen at their sampled values:

* ``zeta_{k+1} = zeta_k + dt e_k`` (exact for the held ``e``).
* ``P``: the Riccati equation with ``A_hat`` frozen at ``A_hat_k`` is integrated *exactly*.
  Scalar channel: ``dp = -r p^2 + 2 a p + 2 q = -r (p - p_+)(p - p_-)`` with the roots
  ``p_+ > 0 > p_-``; ``y = (p - p_+)/(p - p_-)`` obeys ``y(t) = y_0 exp(-2 s t)``,
  ``s = sqrt(a^2 + 2 r q)``, hence ``p_{k+1} = (p_+ - y p_-)/(1 - y)``. It stays positive for
  any ``dt`` and converges monotonically to ``p_+``. Matrix path: the Hamiltonian form
  ``P = Y X^-1``, ``d[X; Y] = [[-A, R], [2Q, A^T]] [X; Y]``, ``[X; Y](0) = [I; P_k]``.
* ``g_hat`` and ``nu``: for frozen ``P_k``, ``sigma_k`` and ``x_k`` these ODEs are linear
  with constant input, so they are integrated exactly (exponential / ZOH form),
  ``g_{k+1} = E1 g_k + (I - E1) g_inf`` with ``E1 = exp(-beta1 gamma1 dt)`` and the
  equilibrium ``g_inf = -P sigma / beta1`` (same for ``nu`` with ``beta2, gamma2`` and
  ``nu_inf = -P M_sigma (x - sigma) / beta2``).

Why: with Table I gains (``gamma = 1e3``, ``beta = 1``) the leakage rate
``gamma beta dt = 5`` at ``dt = 5 ms``, so explicit Euler of the adaptation laws has the
multiplier ``1 - 5 = -4`` and diverges; the exact form has ``exp(-5)`` and is
unconditionally stable. The scheme reduces to the continuous law as ``dt -> 0``.

Projection (optional, ``a_hat_max``)
-----------------------------------
With a small ``beta2`` the A-hat law integrates ``P sigma (sigma - x) > 0`` whenever the
loop oscillates or is noisy (``sigma ~ -x``), so ``A_hat`` and with it the loop gain
(``~ 1 + 1.5 A_hat``) can grow without bound (parameter drift). ``a_hat_max`` projects
``nu`` onto ``nu_i <= a_hat_max_i`` after each step (the upper face of the usual box
projection of robust adaptive control); the Riccati equation then sees the bounded
``A_hat``. Without it (None, default, or all ``inf``) the step is bit-identical to the
plain law. Used by the ``tracking`` configuration's AMFC-2 yaw channel
(docs/decisions.md section 8).

Anti-windup (optional, ``hold``)
--------------------------------
When the actuator cannot deliver ``u`` on a channel (a rotor at its limit), integrating
``zeta``, ``g_hat`` and ``A_hat`` there only stores error the loop cannot act on (wind-up),
released later as an overshoot. :func:`step` takes an optional per-channel ``hold``: a held
channel keeps ``zeta``, ``g_hat`` and ``nu`` for this step (conditional integration; ``P``
still evolves, it depends only on ``A_hat``). The caller decides when (the drone agent:
its rotors saturate on that axis and the error pushes further into the limit). The output
``u`` of the step is the same either way (it uses the state at the start of the step).
"""
from dataclasses import dataclass
import functools
import math

import numpy as np
from payload_common import validate
from payload_common.validate import check_dt


def expm(a: np.ndarray) -> np.ndarray:
    """``scipy.linalg.expm``, imported on first use: only the full-matrix reference forms
    need it, and scipy.linalg costs a node ~0.4 s of start-up (docs/realtime.md)."""
    from scipy.linalg import expm as _expm
    return _expm(a)


def _vector(name: str, value, n: int) -> np.ndarray:
    """A positive (n,) gain vector (a nested (n,)-element value is flattened)."""
    if np.ndim(value) == 0 or np.size(value) != n:
        raise ValueError(f'{name} must have shape ({n},), got {np.shape(value)}')
    return validate.finite_array(name, np.reshape(value, -1), (n,), positive=True,
                                 readonly=True)


@dataclass(frozen=True, eq=False)
class AmfcConfig:
    """Gains of one diagonal AMFC (Lemma-1, Table I).

    Attributes
    ----------
    n : int
        Number of channels (plant states).
    q, r : (n,) array
        Diagonals of the Riccati weights ``Q`` and ``R`` (positive).
    gamma1, gamma2 : (n,) array
        Diagonals of the adaptation gains of ``g_hat`` and ``A_hat`` (positive).
    beta1, beta2 : float
        Leakage (sigma-modification) factors of ``g_hat`` and ``A_hat`` (positive).
    a_hat_max : (n,) array or None
        Optional projection of ``A_hat`` (module doc, "Projection"): after each step
        ``nu_i <- min(nu_i, a_hat_max_i)``; ``inf`` leaves a channel free. None (default):
        no projection, the plain Lemma-1 law.
    """

    n: int
    q: np.ndarray
    r: np.ndarray
    gamma1: np.ndarray
    gamma2: np.ndarray
    beta1: float
    beta2: float
    a_hat_max: np.ndarray = None

    def __post_init__(self):
        if not isinstance(self.n, (int, np.integer)):
            raise ValueError(f'n must be a positive int, got {self.n!r}')
        object.__setattr__(self, 'n', validate.integer('n', self.n, 1))
        for name in ('q', 'r', 'gamma1', 'gamma2'):
            object.__setattr__(self, name, _vector(name, getattr(self, name), self.n))
        for name in ('beta1', 'beta2'):
            object.__setattr__(self, name, validate.positive(name, getattr(self, name)))
        if self.a_hat_max is not None:
            bound = np.array(self.a_hat_max, dtype=float).reshape(-1) \
                if np.ndim(self.a_hat_max) else None
            if bound is None or bound.shape != (self.n,):
                raise ValueError(f'a_hat_max must have shape ({self.n},), '
                                 f'got {np.shape(self.a_hat_max)}')
            if np.any(np.isnan(bound)) or np.any(bound <= 0.0):
                raise ValueError(f'a_hat_max must be positive (inf = free), got {bound}')
            bound.setflags(write=False)
            object.__setattr__(self, 'a_hat_max', bound)

    @functools.cached_property
    def _a_max(self):
        """Per-channel bounds as Python floats, or None (no projection: fast path as before)."""
        if self.a_hat_max is None or bool(np.isinf(self.a_hat_max).all()):  # inf: no bound
            return None
        return self.a_hat_max.tolist()

    @functools.cached_property
    def _channels(self) -> tuple:
        """Per-channel Python floats (q, r, gamma1, gamma2) for the fast path."""
        return (self.q.tolist(), self.r.tolist(), self.gamma1.tolist(), self.gamma2.tolist())

    @functools.cached_property
    def _step_constants(self) -> dict:
        """``dt`` -> per-channel constants of :func:`step` (filled on first use of a ``dt``)."""
        return {}

    def _constants(self, dt: float) -> tuple:
        """Per-channel tuples ``(r, 2 q, -2 q, 2 r q, 0.25 r, e1, 1 - e1, e2, 1 - e2)``.

        Each is the same floating-point expression that :func:`step` would evaluate, so
        caching changes no result.
        """
        table = self._step_constants
        consts = table.get(dt)
        if consts is None:
            qs, rs, g1s, g2s = self._channels
            b1, b2 = self.beta1, self.beta2
            consts = []
            for q, r, g1, g2 in zip(qs, rs, g1s, g2s):
                e1 = math.exp(-b1 * g1 * dt)
                e2 = math.exp(-b2 * g2 * dt)
                consts.append((r, 2.0 * q, -2.0 * q, 2.0 * r * q, 0.25 * r,
                               e1, 1.0 - e1, e2, 1.0 - e2))
            consts = tuple(consts)
            if len(table) < 64:      # bounded: a node with jittery dt must not grow it
                table[dt] = consts
        return consts

    @classmethod
    def uniform(cls, n: int, q: float = 1.0, r: float = 1.0, gamma1: float = 1.0,
                gamma2: float = 1.0, beta1: float = 1.0, beta2: float = 1.0,
                a_hat_max=None) -> 'AmfcConfig':
        """Config with the same scalar gain on every channel (``Q = q I`` etc.)."""
        one = np.ones(n)
        return cls(n=n, q=q * one, r=r * one, gamma1=gamma1 * one, gamma2=gamma2 * one,
                   beta1=beta1, beta2=beta2, a_hat_max=a_hat_max)


@dataclass(frozen=True, eq=False)
class AmfcState:
    """State of a diagonal AMFC.

    Attributes
    ----------
    p : (n,) array
        Diagonal of the Riccati matrix ``P`` (positive).
    a_hat : (n,) array
        ``nu``, the diagonal of ``A_hat``.
    g_hat : (n,) array
        Estimate of the unknown nonlinearity ``g``.
    zeta : (n,) array
        Integral of the tracking error ``e = x_d - x``.

    A state made by :func:`step` holds the four as lists of Python floats (``values``)
    and builds each array on first access: the next step reads the lists, and no array is
    made for a state nobody looks into (three AMFCs per agent, two in the controller, every
    control step).
    """

    p: np.ndarray
    a_hat: np.ndarray
    g_hat: np.ndarray
    zeta: np.ndarray

    def __post_init__(self):
        for name in ('p', 'a_hat', 'g_hat', 'zeta'):
            if not isinstance(getattr(self, name), np.ndarray):
                object.__setattr__(self, name, np.array(getattr(self, name), dtype=float))
        shape = self.p.shape
        if len(shape) != 1:
            raise ValueError(f'p must be 1-D, got shape {shape}')
        if not self.a_hat.shape == self.g_hat.shape == self.zeta.shape == shape:
            raise ValueError(f'a_hat, g_hat and zeta must have shape {shape}')

    @property
    def values(self) -> tuple:
        """``(p, a_hat, g_hat, zeta)`` as lists of Python floats (not to be modified)."""
        d = self.__dict__
        vals = d.get('_values')
        if vals is None:
            vals = (d['p'].tolist(), d['a_hat'].tolist(), d['g_hat'].tolist(),
                    d['zeta'].tolist())
        return vals

    def __getattr__(self, name: str):
        # only for a state of step() whose array ``name`` was not built yet (class doc)
        vals = self.__dict__.get('_values')
        index = _STATE_FIELDS.get(name)
        if vals is None or index is None:
            raise AttributeError(name)
        arr = np.array(vals[index])
        self.__dict__[name] = arr
        return arr


_STATE_FIELDS = {'p': 0, 'a_hat': 1, 'g_hat': 2, 'zeta': 3}


def initial_state(cfg: AmfcConfig) -> AmfcState:
    """Errata-10 initial values: ``P = I``, ``A_hat = 0``, ``g_hat = 0``, ``zeta = 0``."""
    return AmfcState(p=np.ones(cfg.n), a_hat=np.zeros(cfg.n), g_hat=np.zeros(cfg.n),
                     zeta=np.zeros(cfg.n))


def riccati_scalar_exact(p0: float, a: float, q: float, r: float, dt: float) -> float:
    """Exact solution at ``dt`` of ``dp/dt = 2 a p - r p^2 + 2 q``, ``p(0) = p0 > 0``.

    Parameters
    ----------
    p0 : float
        Initial value (positive).
    a : float
        Frozen ``A_hat`` entry.
    q, r : float
        Positive weights.
    dt : float
        Horizon [s], non-negative.

    Returns
    -------
    float
        ``p(dt)``, positive, between ``p0`` and the stable root ``p_+``.
    """
    s = math.sqrt(a * a + 2.0 * r * q)
    # Roots of -r p^2 + 2 a p + 2 q, written without cancellation (p_+ p_- = -2 q / r).
    if a >= 0.0:
        p_plus = (a + s) / r
        p_minus = -2.0 * q / (a + s)
    else:
        p_plus = 2.0 * q / (s - a)
        p_minus = (a - s) / r
    y = (p0 - p_plus) / (p0 - p_minus) * math.exp(-2.0 * s * dt)
    return (p_plus - y * p_minus) / (1.0 - y)


def step(cfg: AmfcConfig, state: AmfcState, x: np.ndarray, x_d: np.ndarray,
         dx_d: np.ndarray, dt: float, hold=None) -> tuple:
    """One sampled step of the diagonal AMFC (Lemma-1, ``B = I``; fast scalar path).

    Parameters
    ----------
    cfg : AmfcConfig
    state : AmfcState
        State at the start of the step.
    x : (n,) array
        Measured plant state (units of the loop, e.g. [m/s] for AMFC-1).
    x_d : (n,) array
        Desired plant state.
    dx_d : (n,) array
        Time derivative of ``x_d`` (units of ``x`` per second).
    dt : float
        Step length [s] (the control period, 5 ms at 200 Hz).
    hold : sequence of n bool, optional
        Channels whose ``zeta``, ``g_hat``, ``A_hat`` are kept this step (module doc,
        "Anti-windup"); None: none.

    Returns
    -------
    next_state : AmfcState
        State advanced by ``dt`` (exact integration for frozen ``x``, ``x_d``; module doc).
    u : (n,) array
        Control output from the state at the start of the step (units of ``dx/dt``).
    """
    nxt, u = step_values(cfg, state, _floats(x), _floats(x_d), _floats(dx_d), check_dt(dt),
                         hold)
    return nxt, np.array(u)


def _floats(v) -> list:
    return v if type(v) is list else np.asarray(v, dtype=float).tolist()


def step_values(cfg: AmfcConfig, state: AmfcState, xs: list, xds: list, dxds: list,
                dt: float, hold=None) -> tuple:
    """:func:`step` on sequences of Python floats ``x``, ``x_d``, ``dx_d`` (the cores' scalar
    path): ``(next_state, u)`` with ``u`` a list of ``n`` floats (the same numbers).

    ``dt`` is a period its caller has checked (``validate.check_dt``: the agent and
    controller steps check theirs once, not once per AMFC).
    """
    n = cfg.n
    if not (len(xs) == len(xds) == len(dxds) == n):
        raise ValueError(f'x, x_d, dx_d must have shape ({n},)')
    b1 = cfg.beta1
    b2 = cfg.beta2
    u = []
    p_new = []
    a_new = []
    g_new = []
    z_new = []
    # Per channel: the arithmetic of riccati_scalar_exact and of the module doc, inlined,
    # with the dt-only factors from the config's cache (same expressions, same results).
    consts = cfg._step_constants.get(dt) or cfg._constants(dt)
    ps0, as0, gs0, zs0 = state.values
    for (r, two_q, m2q, two_rq, r4, e1, c1, e2, c2), p, a, g, z, xi, xdi, dxdi in zip(
            consts, ps0, as0, gs0, zs0, xs, xds, dxds):
        e = xdi - xi
        sig = e + z
        u.append(dxdi - a * xi - g - z + (1.0 + two_q / p + a) * sig - r4 * p * sig)
        s = math.sqrt(a * a + two_rq)
        if a >= 0.0:
            p_plus = (a + s) / r
            p_minus = m2q / (a + s)
        else:
            p_plus = two_q / (s - a)
            p_minus = (a - s) / r
        y = (p - p_plus) / (p - p_minus) * math.exp(-2.0 * s * dt)
        p_new.append((p_plus - y * p_minus) / (1.0 - y))
        ps = -p * sig
        g_new.append(e1 * g + c1 * (ps / b1))
        a_new.append(e2 * a + c2 * (ps * (xi - sig) / b2))
        z_new.append(z + dt * e)
    a_max = cfg._a_max
    if a_max is not None:                    # projection (module doc); None: untouched
        a_new = [a if a <= hi else hi for a, hi in zip(a_new, a_max)]
    if hold is not None:                     # anti-windup (module doc)
        if len(hold) != n:
            raise ValueError(f'hold must have {n} elements, got {len(hold)}')
        for j, h in enumerate(hold):
            if h:
                a_new[j], g_new[j], z_new[j] = as0[j], gs0[j], zs0[j]
    nxt = object.__new__(AmfcState)          # trusted: shapes hold by construction
    nxt.__dict__['_values'] = (p_new, a_new, g_new, z_new)   # arrays on access (class doc)
    return nxt, u


@dataclass(frozen=True, eq=False)
class AmfcMatrixConfig:
    """Full-matrix AMFC gains (reference implementation of Lemma-1, ``B = I``).

    Attributes
    ----------
    q, r : (n, n) array
        Symmetric positive-definite Riccati weights ``Q``, ``R``.
    gamma1, gamma2 : (n, n) array
        Adaptation gain matrices (eigenvalues with positive real part).
    beta1, beta2 : float
        Positive leakage factors.
    a_hat_max : (n,) array or None
        Optional upper bound of ``nu`` (projection, as :class:`AmfcConfig`).
    """

    q: np.ndarray
    r: np.ndarray
    gamma1: np.ndarray
    gamma2: np.ndarray
    beta1: float
    beta2: float
    a_hat_max: np.ndarray = None

    def __post_init__(self):
        shape = np.shape(self.q)
        if len(shape) != 2 or shape[0] != shape[1] or shape[0] < 1:
            raise ValueError(f'q must be a square (n, n) matrix, got shape {shape}')
        for name in ('q', 'r', 'gamma1', 'gamma2'):
            mat = validate.finite_array(name, getattr(self, name), shape, readonly=True)
            object.__setattr__(self, name, mat)
        for name in ('q', 'r'):
            validate.spd(name, getattr(self, name))
        for name in ('gamma1', 'gamma2'):
            if np.min(np.linalg.eigvals(getattr(self, name)).real) <= 0.0:
                raise ValueError(f'{name} must have eigenvalues with positive real part')
        for name in ('beta1', 'beta2'):
            object.__setattr__(self, name, validate.positive(name, getattr(self, name)))

    @property
    def n(self) -> int:
        """Number of channels."""
        return self.q.shape[0]

    @classmethod
    def from_diagonal(cls, cfg: AmfcConfig) -> 'AmfcMatrixConfig':
        """The matrix form of a diagonal :class:`AmfcConfig`."""
        return cls(q=np.diag(cfg.q), r=np.diag(cfg.r), gamma1=np.diag(cfg.gamma1),
                   gamma2=np.diag(cfg.gamma2), beta1=cfg.beta1, beta2=cfg.beta2,
                   a_hat_max=cfg.a_hat_max)


@dataclass(frozen=True, eq=False)
class AmfcMatrixState:
    """Full-matrix AMFC state: ``p`` (n, n) SPD; ``a_hat`` (= nu), ``g_hat``, ``zeta`` (n,)."""

    p: np.ndarray
    a_hat: np.ndarray
    g_hat: np.ndarray
    zeta: np.ndarray

    @classmethod
    def from_diagonal(cls, state: AmfcState) -> 'AmfcMatrixState':
        """The matrix form of a diagonal :class:`AmfcState`."""
        return cls(p=np.diag(state.p), a_hat=state.a_hat.copy(), g_hat=state.g_hat.copy(),
                   zeta=state.zeta.copy())


def initial_matrix_state(cfg: AmfcMatrixConfig) -> AmfcMatrixState:
    """Errata-10 initial values in matrix form (``P = I``)."""
    n = cfg.n
    return AmfcMatrixState(p=np.eye(n), a_hat=np.zeros(n), g_hat=np.zeros(n),
                           zeta=np.zeros(n))


def riccati_matrix_exact(p0: np.ndarray, a_hat: np.ndarray, q: np.ndarray, r: np.ndarray,
                         dt: float) -> np.ndarray:
    """Exact ``P(dt)`` of ``dP = A^T P + P A - P R P + 2 Q`` for constant ``A``.

    Uses ``P = Y X^-1`` with ``d[X; Y]/dt = [[-A, R], [2 Q, A^T]] [X; Y]``,
    ``[X; Y](0) = [I; P0]``.

    Parameters
    ----------
    p0 : (n, n) array
    a_hat : (n, n) array
        Frozen ``A_hat``.
    q, r : (n, n) array
    dt : float
        Horizon [s].

    Returns
    -------
    (n, n) array
    """
    n = p0.shape[0]
    ham = np.block([[-a_hat, r], [2.0 * q, a_hat.T]])
    xy = expm(ham * dt) @ np.vstack([np.eye(n), p0])
    x_blk, y_blk = xy[:n], xy[n:]
    return np.linalg.solve(x_blk.T, y_blk.T).T


def _exact_leaky(value: np.ndarray, equilibrium: np.ndarray, rate: np.ndarray,
                 dt: float) -> np.ndarray:
    """Exact solution at dt of ``dv = -rate (v - equilibrium)`` for constant inputs."""
    decay = expm(-rate * dt)
    return decay @ value + (np.eye(len(value)) - decay) @ equilibrium


def step_matrix(cfg: AmfcMatrixConfig, state: AmfcMatrixState, x: np.ndarray,
                x_d: np.ndarray, dx_d: np.ndarray, dt: float) -> tuple:
    """Full-matrix reference of :func:`step` (Lemma-1, ``B = I``; same discretisation).

    Parameters
    ----------
    cfg : AmfcMatrixConfig
    state : AmfcMatrixState
    x, x_d, dx_d : (n,) array
        Plant state, desired state and its time derivative.
    dt : float
        Step length [s].

    Returns
    -------
    next_state : AmfcMatrixState
    u : (n,) array
    """
    dt = check_dt(dt)
    x = np.asarray(x, dtype=float)
    x_d = np.asarray(x_d, dtype=float)
    dx_d = np.asarray(dx_d, dtype=float)
    n = cfg.n
    eye = np.eye(n)
    p = state.p
    a_mat = np.diag(state.a_hat)
    e = x_d - x
    sig = e + state.zeta
    u = (dx_d - a_mat @ x - state.g_hat - state.zeta
         + (eye + 2.0 * np.linalg.solve(p, cfg.q) + a_mat) @ sig
         - 0.25 * cfg.r @ p @ sig)
    p_new = riccati_matrix_exact(p, a_mat, cfg.q, cfg.r, dt)
    # Equilibria of the leaky laws: (beta gamma)^-1 gamma = I / beta.
    g_new = _exact_leaky(state.g_hat, -(p @ sig) / cfg.beta1, cfg.beta1 * cfg.gamma1, dt)
    nu_inf = -(p @ np.diag(sig) @ (x - sig)) / cfg.beta2
    a_new = _exact_leaky(state.a_hat, nu_inf, cfg.beta2 * cfg.gamma2, dt)
    if cfg.a_hat_max is not None:
        a_new = np.minimum(a_new, np.asarray(cfg.a_hat_max, dtype=float))
    nxt = AmfcMatrixState(p=p_new, a_hat=a_new, g_hat=g_new, zeta=state.zeta + dt * e)
    return nxt, u
