"""The one first-order super-twisting (Levant) differentiator of the project (errata 9).

Pure Python (no ROS). Lemma-1 needs ``dx_d/dt`` and the paper does not say where it comes
from (``docs/paper_errata.md`` item 9); the authors' differentiator is Levant's robust
exact differentiator with ``k1 = 10``, ``k2 = 1`` and a constant 0.01 that replaces the
discontinuous ``sign``. Per channel, explicit Euler at the control period ``dt``::

    s   = z0 - f                     (tracking error of the signal estimate z0)
    v   = z1 - k1 |s|^1/2 sat(s / eps)
    z0 <- z0 + dt v
    z1 <- z1 - dt k2 sat(s / eps)

with ``sat(x) = max(-1, min(1, x))`` and the output ``v`` (the derivative estimate of this
step). ``z0`` starts at the first sample and ``z1`` at zero.

Which saturation (decision, docs/decisions.md "One differentiator"). Two readings of the
0.01 existed in the code: the boundary layer ``sat(s/eps)`` and the smooth sign
``s / (|s| + eps)``. The paper's text names neither: it never mentions a differentiator
(the constants are the authors', docs/paper_errata.md item 9), so the choice rests on what
those constants are for: ``k1 = 10``, ``k2 = 1`` are Levant's gains, whose convergence
conditions (Levant 1998: ``k2 > L``, ``k1^2 >= 4 L (k2 + L) / (k2 - L)`` for a signal
with ``|f''| <= L``) are stated for ``sign``. ``sat(s/eps)`` *is* ``sign`` wherever
``|s| >= eps`` (the classical boundary layer of sliding-mode practice, Slotine & Li,
Applied Nonlinear Control, Sec. 7.2), so those conditions hold outside the layer and the
layer only removes the chattering inside it. ``s / (|s| + eps)`` never equals ``sign``: it
scales the ``k2`` term down by ``|s| / (|s| + eps)`` (to one half at ``|s| = eps``), so
with the authors' small ``k2 = 1`` the bound ``L`` that the differentiator follows shrinks
with the error. ``sat`` is also the form the drone agents have always flown (AMFC-4 angle
channels), so both flying configurations are unchanged bit for bit.
"""
from dataclasses import dataclass
import math

import numpy as np

from payload_common.validate import positive


@dataclass(frozen=True)
class LevantConfig:
    """Gains of the differentiator (no defaults: they come from the parameter schema).

    Attributes
    ----------
    k1 : float
        Gain of the square-root term [unit^1/2 / s], > 0.
    k2 : float
        Gain of the integral term [unit / s^2], > 0; bounds the rate of the estimate.
    eps : float
        Boundary layer of ``sat(s / eps)`` [unit of the signal], > 0.
    """

    k1: float
    k2: float
    eps: float

    def __post_init__(self):
        for name in ('k1', 'k2', 'eps'):
            object.__setattr__(self, name, positive(name, getattr(self, name)))


@dataclass(frozen=True, eq=False)
class LevantState:
    """``z0`` (n,) signal estimate, ``z1`` (n,) derivative estimate (unit, unit/s)."""

    z0: np.ndarray
    z1: np.ndarray


def init(signal) -> LevantState:
    """Start on the first sample ``f(t_0)``, derivative estimate zero."""
    sig = np.array(signal, dtype=float)
    return LevantState(z0=sig, z1=np.zeros_like(sig))


def update(cfg: LevantConfig, z0: list, z1: list, signal: list, dt: float) -> tuple:
    """One step on plain Python float lists (the fast path of every caller).

    Returns ``(derivative, z0_next, z1_next)``, lists of the same length as ``signal``.
    """
    k1, inv_eps, k2dt = cfg.k1, 1.0 / cfg.eps, dt * cfg.k2
    n = len(signal)
    deriv = [0.0] * n
    z0n = [0.0] * n
    z1n = [0.0] * n
    for j in range(n):
        z0j = z0[j]
        z1j = z1[j]
        s = z0j - signal[j]
        sat = max(-1.0, min(1.0, s * inv_eps))
        v = z1j - k1 * math.sqrt(abs(s)) * sat
        deriv[j] = v
        z0n[j] = z0j + dt * v
        z1n[j] = z1j - k2dt * sat
    return deriv, z0n, z1n


def step(cfg: LevantConfig, state: LevantState, signal, dt: float) -> tuple:
    """One step: ``(next_state, derivative)`` with ``derivative`` (n,) [unit/s].

    ``signal`` is the sample ``f(t_k)`` (n,); ``dt`` [s] the step.
    """
    deriv, z0n, z1n = update(cfg, state.z0.tolist(), state.z1.tolist(),
                             np.asarray(signal, dtype=float).tolist(), dt)
    return LevantState(z0=np.array(z0n), z1=np.array(z1n)), np.array(deriv)
