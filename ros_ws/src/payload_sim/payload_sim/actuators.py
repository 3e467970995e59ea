"""The drones' actuators: mixer with saturation and four first-order motors each (pure).

What a drone does with the command ``(T_i, tau_i)`` of its agent (``/drone_<i>/cmd``):

1. Its flight controller's mixer turns it into four rotor thrust set-points within
   ``[0, f_max]`` (:func:`payload_common.rotors.allocate`: collective thrust first, then
   roll/pitch, yaw given up first).
2. Each motor follows its set-point with a first-order lag ``tau_m df/dt = f_cmd - f``
   (motor and propeller spin-up; ``tau_m = 0``: instantaneous). With the set-point held
   over the control period ``dt`` (zero-order hold, as the simulator holds every command)
   the lag is integrated exactly: ``f(dt) = f_cmd + (f_0 - f_cmd) e^{-dt/tau_m}``. A convex
   combination of values in ``[0, f_max]`` stays there.
3. The wrench the dynamics (eq. 1) receive over the period is that of the period's mean
   rotor thrust, ``f_cmd + (f_0 - f_cmd) (tau_m/dt) (1 - e^{-dt/tau_m})``: the wrench is
   linear in ``f``, so this is the exact impulse of the motors over the period, held
   constant like every other input of :func:`payload_sim.dynamics.step` (the error
   against a time-varying input inside the period is second order in ``dt``, as the
   zero-order hold of the commands itself).

The state is the rotor thrusts, (4 drones, 4 rotors) [N]. At start they are the exact
hover allocation of the simulator's hover inputs (the flight starts in equilibrium).

Defaults (``actuators.*`` in payload_common/params.py) are sized for the paper's drone
(m = 1 kg, J = diag(0.08, 0.08, 0.14) kg m^2) carrying a quarter of the 5 kg payload; the
sizing is written down in docs/decisions.md ("Actuators").
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import numpy as np
from payload_common import rotors, validate

N_DRONES = 4


@dataclass(frozen=True, eq=False)
class ActuatorConfig:
    """Actuators of the four drones.

    Attributes
    ----------
    enabled : bool
        False: ideal actuators, the commands act unchanged (the runs before this model).
    geometry : tuple of 4 rotors.RotorGeometry
        Each drone's rotors (layout, arm, yaw coefficient, ``f_max``).
    time_constant : float
        Motor time constant ``tau_m`` [s], >= 0 (0: no lag).
    """

    enabled: bool
    geometry: tuple
    time_constant: float

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise ValueError(f'enabled must be a bool, got {self.enabled!r}')
        geo = tuple(self.geometry)
        if len(geo) != N_DRONES or not all(isinstance(g, rotors.RotorGeometry) for g in geo):
            raise ValueError('geometry must be 4 RotorGeometry (one per drone)')
        object.__setattr__(self, 'geometry', geo)
        tau = validate.nonnegative('time_constant [s]', self.time_constant)
        object.__setattr__(self, 'time_constant', tau)

    def lag_factors(self, dt: float) -> tuple:
        """``(e^{-dt/tau}, (tau/dt)(1 - e^{-dt/tau}))``: end-point and mean weights of f_0."""
        tau = self.time_constant
        if tau == 0.0:
            return 0.0, 0.0
        decay = math.exp(-dt / tau)
        return decay, tau / dt * (1.0 - decay)


@dataclass(frozen=True, eq=False)
class Applied:
    """What the actuators delivered over one control period.

    Attributes
    ----------
    thrust : (4,) array
        Collective thrust per drone [N] (mean over the period).
    torque_body : (4, 3) array
        Body torque per drone, FRD [N m] (mean over the period).
    saturated : (4, 4) bool array
        Per drone, per :data:`payload_common.rotors.AXES` (thrust, roll, pitch, yaw): the
        mixer cut the command on that axis.
    """

    thrust: np.ndarray
    torque_body: np.ndarray
    saturated: np.ndarray


def initial_rotor_thrust(cfg: ActuatorConfig, thrust, torque_body) -> np.ndarray:
    """Rotor thrusts (4, 4) [N] of the start's hover inputs; ValueError if they don't fit."""
    out = np.zeros((N_DRONES, rotors.N_ROTORS))
    for i, geo in enumerate(cfg.geometry):
        alloc = rotors.allocate(geo, thrust[i], torque_body[i])
        if any(alloc.saturated):
            raise ValueError(f'drone {i + 1}: the hover thrust {float(thrust[i]):.2f} N does '
                             f'not fit its rotors (4 x {geo.thrust_max:g} N): raise '
                             'actuators.rotor_thrust_max')
        out[i] = alloc.rotor_thrust
    return out


def step(cfg: ActuatorConfig, rotor_thrust: np.ndarray, thrust, torque_body,
         dt: float) -> tuple:
    """Advance the motors over one period with the commands held (module doc).

    Parameters
    ----------
    cfg : ActuatorConfig
        ``enabled`` must be True.
    rotor_thrust : (4, 4) array
        Rotor thrusts at the start of the period [N].
    thrust : (4,) array
        Commanded collective thrusts [N].
    torque_body : (4, 3) array
        Commanded torques, FRD [N m].
    dt : float
        Period [s].

    Returns
    -------
    rotor_thrust_next : (4, 4) array
    applied : Applied
    """
    decay, mean_w = cfg.lag_factors(dt)
    nxt = np.empty((N_DRONES, rotors.N_ROTORS))
    t_app = np.empty(N_DRONES)
    tau_app = np.empty((N_DRONES, 3))
    sat = np.zeros((N_DRONES, len(rotors.AXES)), dtype=bool)
    for i, geo in enumerate(cfg.geometry):
        alloc = rotors.allocate(geo, thrust[i], torque_body[i])
        f_cmd = alloc.rotor_thrust
        f_0 = rotor_thrust[i]
        nxt[i] = f_cmd + decay * (f_0 - f_cmd)
        if mean_w == 0.0:
            t_app[i], tau_app[i] = alloc.thrust, alloc.torque
        else:
            t_app[i], tau_app[i] = geo.wrench(f_cmd + mean_w * (f_0 - f_cmd))
        sat[i] = alloc.saturated
    return nxt, Applied(thrust=t_app, torque_body=tau_app, saturated=sat)
