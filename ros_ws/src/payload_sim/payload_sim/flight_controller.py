"""The drones' own flight controllers under the agents, as the simulator models them (pure).

Real autopilots fall back when their offboard commands stop: the Crazyflie firmware levels
the attitude after 0.5 s and stops the motors after 2 s; PX4 leaves offboard mode after
``COM_OF_LOSS_T`` (1 s by default). Here, per drone and per simulator tick, with the age
``a = t_tick - t_cmd`` of the newest command the drone has (sim time):

``offboard`` (``a <= command_hold_s``)
    The command ``(T_i, tau_i)`` is applied as it is (zero-order hold between commands).
``hold`` (``command_hold_s < a <= failsafe_level_s``)
    The command is still held as it is (counted as a fallback).
``level`` (``a > failsafe_level_s``)
    The drone levels its attitude and keeps its last thrust: the torque is the autopilot's
    own attitude loop towards roll = pitch = 0 at the current heading,
    ``tau = J (-w_n^2 e_R - 2 w_n Omega) + Omega x J Omega`` with the geometric error
    ``e_R = vee(R_d^T R - R^T R_d) / 2`` (``R_d = Rz(psi)``), critically damped at the
    bandwidth ``w_n = sim.failsafe_level_bandwidth`` [rad/s]. The autopilot is tuned for
    its own vehicle, so it uses the drone's inertia ``J`` (the simulator knows it; the
    drone agents never do).

Before its first command a drone flies the hover command its autopilot had when the
offboard controller took over (the exact hover of the simulator's start, stamped ``t = 0``),
so the real-time graph can start stepping before the agents' first commands arrive.
Modes are integers (``OFFBOARD, HOLD, LEVEL = 0, 1, 2``), as in payload_msgs/CommandStatus.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from payload_common import params as schema
from payload_common import so3
from payload_common.validate import positive

OFFBOARD, HOLD, LEVEL = 0, 1, 2
MODE_NAMES = ('offboard', 'hold', 'level')


@dataclass(frozen=True)
class FlightControllerConfig:
    """Thresholds and the levelling loop of the drones' own flight controllers.

    Attributes
    ----------
    command_hold_s : float
        Commands older than this are held as fallback [s] (``sim.command_hold_s``).
    failsafe_level_s : float
        Commands older than this make the drone level (``sim.failsafe_level_s``) [s];
        ``>= command_hold_s``.
    level_bandwidth : float
        ``w_n`` of the levelling attitude loop [rad/s] (``sim.failsafe_level_bandwidth``).
    """

    command_hold_s: float
    failsafe_level_s: float
    level_bandwidth: float

    def __post_init__(self):
        for name in ('command_hold_s', 'failsafe_level_s', 'level_bandwidth'):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        if self.failsafe_level_s < self.command_hold_s:
            raise ValueError(f'failsafe_level_s ({self.failsafe_level_s} s) must be >= '
                             f'command_hold_s ({self.command_hold_s} s)')


def build(flat: dict) -> FlightControllerConfig:
    """Resolved parameters (role ``sim``) -> :class:`FlightControllerConfig`."""
    flat = schema.resolve(flat, schema.SIM, strict=False)
    return FlightControllerConfig(command_hold_s=flat['sim.command_hold_s'],
                                  failsafe_level_s=flat['sim.failsafe_level_s'],
                                  level_bandwidth=flat['sim.failsafe_level_bandwidth'])


@dataclass(frozen=True)
class HeldCommand:
    """The newest command of one drone.

    Attributes
    ----------
    stamp_ns : int
        Sim time of the sample the command answers [ns].
    thrust : float
        ``T_i`` [N] along the body ``-z``.
    torque_body : (3,) array
        ``tau_i``, ``drone_<i>/base_link_frd`` [N m].
    """

    stamp_ns: int
    thrust: float
    torque_body: np.ndarray


@dataclass(frozen=True)
class Counts:
    """Fallback counters of the four drones (immutable; :func:`count` returns a new one).

    ``hold_ticks``, ``level_ticks``: ticks spent in each mode; ``hold_events``,
    ``level_events``: switches into the mode (each a tuple of 4 ints).
    """

    hold_ticks: tuple = (0, 0, 0, 0)
    level_ticks: tuple = (0, 0, 0, 0)
    hold_events: tuple = (0, 0, 0, 0)
    level_events: tuple = (0, 0, 0, 0)


def mode_for_age(cfg: FlightControllerConfig, age_s: float) -> int:
    """OFFBOARD, HOLD or LEVEL for a command age [s] (module doc)."""
    if age_s <= cfg.command_hold_s:
        return OFFBOARD
    if age_s <= cfg.failsafe_level_s:
        return HOLD
    return LEVEL


def level_torque(cfg: FlightControllerConfig, inertia: np.ndarray, R_world_drone: np.ndarray,
                 omega_body: np.ndarray) -> np.ndarray:
    """The autopilot's levelling torque (module doc) of one drone.

    Parameters
    ----------
    inertia : (3, 3) array
        ``J_i`` in ``drone_<i>/base_link_frd`` [kg m^2].
    R_world_drone : (3, 3) array
        Attitude ``R_i``.
    omega_body : (3,) array
        Body rates ``Omega_i`` [rad/s].

    Returns
    -------
    (3,) array
        ``tau_i`` [N m], ``drone_<i>/base_link_frd``.
    """
    psi = float(np.arctan2(R_world_drone[1, 0], R_world_drone[0, 0]))
    r_d = so3.euler_zyx_to_rot(np.array([0.0, 0.0, psi]))
    e_r = 0.5 * so3.vee(r_d.T @ R_world_drone - R_world_drone.T @ r_d)
    wn = cfg.level_bandwidth
    j_omega = inertia @ omega_body
    gyro = so3.cross(omega_body, j_omega)
    return inertia @ (-(wn * wn) * e_r - (2.0 * wn) * omega_body) + gyro


def apply(cfg: FlightControllerConfig, inertia: np.ndarray, R_world_drone: np.ndarray,
          omega_body: np.ndarray, held: list, now_ns: int) -> tuple:
    """What the four drones apply at the tick ``now_ns``.

    Parameters
    ----------
    inertia : (4, 3, 3) array
        ``J_i`` [kg m^2].
    R_world_drone : (4, 3, 3) array
    omega_body : (4, 3) array
        [rad/s].
    held : list of 4 HeldCommand
        The newest command of each drone (module doc: the start hover before the first).
    now_ns : int
        Sim time of the tick [ns].

    Returns
    -------
    thrust : (4,) array
        [N].
    torque_body : (4, 3) array
        [N m].
    modes : tuple of 4 int
    ages_s : tuple of 4 float
        Command ages [s].
    """
    thrust = np.empty(4)
    torque = np.empty((4, 3))
    modes, ages = [], []
    for i, cmd in enumerate(held):
        age = (int(now_ns) - int(cmd.stamp_ns)) * 1e-9
        mode = mode_for_age(cfg, age)
        thrust[i] = cmd.thrust
        torque[i] = (cmd.torque_body if mode != LEVEL else
                     level_torque(cfg, inertia[i], R_world_drone[i], omega_body[i]))
        modes.append(mode)
        ages.append(age)
    return thrust, torque, tuple(modes), tuple(ages)


def count(counts: Counts, previous: tuple, modes: tuple) -> Counts:
    """``counts`` after one tick in ``modes`` (``previous``: the modes of the tick before)."""
    def add(ticks, mode):
        return tuple(n + (m == mode) for n, m in zip(ticks, modes))

    def enter(events, mode):
        return tuple(n + (m == mode and p != mode) for n, m, p in zip(events, modes, previous))

    return Counts(hold_ticks=add(counts.hold_ticks, HOLD),
                  level_ticks=add(counts.level_ticks, LEVEL),
                  hold_events=enter(counts.hold_events, HOLD),
                  level_events=enter(counts.level_events, LEVEL))
