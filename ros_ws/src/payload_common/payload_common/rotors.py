"""Quadrotor rotor geometry and the saturating control allocation (pure, no ROS).

Shared by the simulator (``payload_sim.actuators``: what the vehicle's mixer and motors
do with a command) and by the drone agents (what their flight controller will deliver, so
they command within it and stop their integrators while an axis is saturated). It holds
only what a flight controller is configured with -- rotor layout, arm length, the rotors'
thrust limit and drag-torque coefficient -- never the vehicle's mass or inertia.

Geometry (body ``FRD``: x forward, y right, z down). Rotor ``j`` (0..3) sits at
``r_j = L [cos a_j, sin a_j, 0]`` with ``a_j = 45, 135, 225, 315 deg`` (``'x'`` layout:
front-right, back-right, back-left, front-left) or ``0, 90, 180, 270 deg`` (``'plus'``:
front, right, back, left), and pushes with ``f_j >= 0`` along body ``-z``. Its drag
torque about body ``z`` is ``s_j k_m f_j`` with ``s = (+1, -1, +1, -1)`` (diagonal /
opposite rotors turn the same way). Hence the effectiveness matrix ``M``::

    [T, tau_x, tau_y, tau_z] = M f,   M = [[1, 1, 1, 1],
                                           [-L sin a_j],     (r_j x (-f e3))_x = -f r_y
                                           [ L cos a_j],     (r_j x (-f e3))_y = +f r_x
                                           [ s_j k_m  ]]

(a rotor on the right side lifting rolls the vehicle left, a front rotor lifting pitches
the nose up, as FRD angles count them).

Saturation strategy (:func:`allocate`), each rotor limited to ``[0, f_max]``; the
priorities are those of the payload task, highest first:

1. **Collective thrust** ``T`` is clipped to ``[0, 4 f_max]`` and shared equally. It is
   the link force that carries the payload: giving it up drops the load.
2. **Roll/pitch torque** is added and, if a rotor would leave ``[0, f_max]``, the vector
   ``(tau_x, tau_y)`` is scaled by the largest ``lambda_rp in [0, 1]`` that fits (its
   direction is kept, so the thrust axis still turns the right way, only slower).
3. **Yaw torque** goes last, scaled by the largest ``lambda_y in [0, 1]`` that fits on
   top of 1-2. A drone's yaw does not enter the payload's dynamics (eq. 1; eq. 5 asks for
   ``psi_d = 0``), so it is given up first, as PX4's and Betaflight's mixers also do.

Every step is a closed form (one ratio per rotor), so the allocation is exact and
deterministic; the delivered wrench is ``[T_c, lambda_rp tau_x, lambda_rp tau_y,
lambda_y tau_z]``, and the rotor thrusts are its unique preimage under ``M``.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from payload_common.validate import positive

LAYOUTS = ('x', 'plus')
N_ROTORS = 4
_SPIN = (1.0, -1.0, 1.0, -1.0)
# saturation flags, in this order, in Allocation.saturated
AXES = ('thrust', 'roll', 'pitch', 'yaw')


def rotor_offsets(layout: str, arm_length: float) -> np.ndarray:
    """Rotor centres ``r_j = L [cos a_j, sin a_j, 0]`` (4, 3) [m] in body FRD (module doc)."""
    if layout not in LAYOUTS:
        raise ValueError(f'layout must be one of {LAYOUTS}, got {layout!r}')
    length = float(arm_length)
    start = 0.25 * math.pi if layout == 'x' else 0.0
    ang = [start + 0.5 * math.pi * j for j in range(N_ROTORS)]
    return np.array([[length * math.cos(a), length * math.sin(a), 0.0] for a in ang])


@dataclass(frozen=True, eq=False)
class RotorGeometry:
    """One vehicle's rotors as its flight controller knows them (module doc).

    Attributes
    ----------
    layout : str
        ``'x'`` or ``'plus'``.
    arm_length : float
        Distance ``L`` from the vehicle's centre to each rotor axis [m], > 0.
    yaw_coefficient : float
        ``k_m``: rotor drag torque per unit thrust [N m / N = m], > 0.
    thrust_max : float
        ``f_max``: largest thrust of one rotor [N], > 0 (the smallest is 0).
    """

    layout: str
    arm_length: float
    yaw_coefficient: float
    thrust_max: float

    def __post_init__(self):
        if self.layout not in LAYOUTS:
            raise ValueError(f'layout must be one of {LAYOUTS}, got {self.layout!r}')
        for name in ('arm_length', 'yaw_coefficient', 'thrust_max'):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        r = rotor_offsets(self.layout, self.arm_length)
        mat = np.array([[1.0] * N_ROTORS, [-y for y in r[:, 1].tolist()], r[:, 0].tolist(),
                        [s * self.yaw_coefficient for s in _SPIN]])
        inv = np.linalg.inv(mat)
        mat.setflags(write=False)
        inv.setflags(write=False)
        object.__setattr__(self, 'effectiveness', mat)
        object.__setattr__(self, '_inv_cols', tuple(inv[:, c].tolist() for c in range(4)))

    def wrench(self, rotor_thrust) -> tuple:
        """``(T [N], tau (3,) [N m])`` of rotor thrusts ``f`` (4,) [N]: ``M f``."""
        w = self.effectiveness @ np.asarray(rotor_thrust, dtype=float)
        return float(w[0]), w[1:].copy()

    @property
    def torque_max(self) -> tuple:
        """Largest roll, pitch and yaw torque alone, at the collective that allows it
        (``2 f_max`` shared, so each rotor can swing over its whole range) [N m]."""
        f = self.thrust_max
        m = self.effectiveness
        return tuple(float(0.5 * f * np.abs(m[r]).sum()) for r in (1, 2, 3))


@dataclass(frozen=True, eq=False)
class Allocation:
    """Result of :func:`allocate`.

    Attributes
    ----------
    rotor_thrust : (4,) array
        Rotor thrusts ``f_j`` in ``[0, f_max]`` [N].
    thrust : float
        Delivered collective thrust [N].
    torque : (3,) array
        Delivered body torque, FRD [N m].
    saturated : tuple of 4 bool
        Per :data:`AXES` (thrust, roll, pitch, yaw): the request was cut on that axis.
    """

    rotor_thrust: np.ndarray
    thrust: float
    torque: np.ndarray
    saturated: tuple


# a scale this close to 1 is round-off (a command that was itself allocated, re-allocated)
_LAMBDA_TOL = 1e-9


def _scale_to_fit(base: list, delta: list, f_max: float) -> float:
    """Largest ``lambda in [0, 1]`` with ``0 <= base_j + lambda delta_j <= f_max``
    (1 when within :data:`_LAMBDA_TOL` of it)."""
    lam = 1.0
    for b, d in zip(base, delta):
        if d > 0.0:
            room = f_max - b
            if room < lam * d:
                lam = max(room, 0.0) / d
        elif d < 0.0:
            if b < -lam * d:
                lam = max(b, 0.0) / -d
    return 1.0 if lam > 1.0 - _LAMBDA_TOL else lam


def allocate(geo: RotorGeometry, thrust: float, torque_body) -> Allocation:
    """Saturating allocation of ``(T, tau)`` to the four rotors (module doc, 1-3).

    Parameters
    ----------
    geo : RotorGeometry
    thrust : float
        Requested collective thrust [N] (negative requests get 0).
    torque_body : (3,) array
        Requested body torque, FRD [N m].

    Returns
    -------
    Allocation
    """
    f_max = geo.thrust_max
    t_req = float(thrust)
    tx, ty, tz = (float(v) for v in torque_body)
    t_c = min(max(t_req, 0.0), N_ROTORS * f_max)
    c0, c1, c2, c3 = geo._inv_cols
    base = [t_c * a for a in c0]
    d_rp = [tx * a + ty * b for a, b in zip(c1, c2)]
    lam_rp = _scale_to_fit(base, d_rp, f_max)
    base = [b + lam_rp * d for b, d in zip(base, d_rp)]
    d_y = [tz * a for a in c3]
    lam_y = _scale_to_fit(base, d_y, f_max)
    f = [min(max(b + lam_y * d, 0.0), f_max) for b, d in zip(base, d_y)]  # round-off only
    rp_cut = lam_rp < 1.0
    sat = (t_c != t_req, rp_cut and tx != 0.0, rp_cut and ty != 0.0,
           lam_y < 1.0 and tz != 0.0)
    return Allocation(rotor_thrust=np.array(f), thrust=t_c,
                      torque=np.array([lam_rp * tx, lam_rp * ty, lam_y * tz]), saturated=sat)
