"""The flight log: arrays of one flight, one row per control step (no ROS, no bag).

:class:`FlightLog` is what an in-process run returns and what the bag writer writes: one
explicit field per signal, every array holding exactly the ``steps`` rows that were flown
(world_ned unless the name says otherwise). :class:`FlightBuffer` is its preallocated
counterpart that the in-process loop fills row by row; :meth:`FlightBuffer.finish` hands
out the log of the rows filled (views, no copy).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

N_DRONES = 4

# signal -> shape of one row (the leading axis is the step)
ROW_SHAPES = {
    'pos': (3,), 'vel': (3,), 'quat': (4,), 'omega_body': (3,),
    'drone_pos': (N_DRONES, 3), 'drone_vel': (N_DRONES, 3), 'drone_quat': (N_DRONES, 4),
    'drone_omega_body': (N_DRONES, 3), 'q': (N_DRONES, 3), 'dq': (N_DRONES, 3),
    'ref_pos': (3,), 'ref_quat': (4,), 'q_des': (N_DRONES, 3), 'dq_des': (N_DRONES, 3),
    'force_des': (N_DRONES,), 'thrust': (N_DRONES,), 'torque_body': (N_DRONES, 3),
    'u_world': (N_DRONES, 3), 'attitude_des': (N_DRONES, 3), 'q_hat': (N_DRONES, 3),
    'dq_hat': (N_DRONES, 3),
    'thrust_applied': (N_DRONES,), 'torque_applied': (N_DRONES, 3),
    'saturated': (N_DRONES, 4), 'cmd_saturated': (N_DRONES, 4),
    'tx_pos': (3,), 'tx_quat': (4,), 'tx_vel': (3,), 'tx_acc': (3,), 'tx_omega_body': (3,),
    'tx_domega_body': (3,),
}


@dataclass
class FlightLog:
    """One flight, N = ``steps`` rows at t_k = k / rate_hz (k = 0..N-1).

    Payload truth: ``pos`` [m], ``vel`` [m/s] (N, 3) world_ned; ``quat`` (N, 4)
    ``q_world_payload`` [x, y, z, w]; ``omega_body`` [rad/s] (N, 3) payload_frd.
    Drone truth: ``drone_pos``, ``drone_vel`` (N, 4, 3) world_ned; ``drone_quat`` (N, 4, 4)
    ``q_world_drone``; ``drone_omega_body`` (N, 4, 3) drone FRD. True links ``q`` (unit,
    drone -> joint), ``dq`` [1/s] (N, 4, 3). Reference ``ref_pos`` (N, 3), ``ref_quat``
    (N, 4). Set-points ``q_des``, ``dq_des`` (N, 4, 3), ``force_des`` [N] (N, 4).
    Commands ``thrust`` [N] (N, 4), ``torque_body`` [N m] (N, 4, 3); agent diagnostics
    ``u_world`` [N], ``attitude_des`` [rad] (ZYX Euler), ``q_hat``, ``dq_hat`` (N, 4, 3).
    What the actuators delivered over ``[t_k, t_k+1]`` for those commands:
    ``thrust_applied`` [N] (N, 4), ``torque_applied`` [N m] (N, 4, 3) drone FRD and
    ``saturated`` (N, 4, 4) (1.0 where the mixer cut thrust, roll, pitch, yaw; NaN in the last
    row; equal to the commands / 0 with ideal actuators); ``cmd_saturated`` (N, 4, 4): 1.0
    where the agent cut its own request to its rotor limits (thrust, roll, pitch, yaw).
    What the payload transmitted over the radio (its sensor sample of step k, equal to the
    truth while the payload sensor noises are zero): ``tx_pos``, ``tx_vel``, ``tx_acc``
    (N, 3) world_ned [m, m/s, m/s^2], ``tx_quat`` (N, 4), ``tx_omega_body`` [rad/s],
    ``tx_domega_body`` [rad/s^2] (N, 3) payload_frd.
    ``t_ns`` (N,) int64 sim time [ns]. ``failure``: '' or why the flight stopped early;
    ``wall_s``: wall time of the run [s].
    """

    t_ns: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    quat: np.ndarray
    omega_body: np.ndarray
    drone_pos: np.ndarray
    drone_vel: np.ndarray
    drone_quat: np.ndarray
    drone_omega_body: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ref_pos: np.ndarray
    ref_quat: np.ndarray
    q_des: np.ndarray
    dq_des: np.ndarray
    force_des: np.ndarray
    thrust: np.ndarray
    torque_body: np.ndarray
    u_world: np.ndarray
    attitude_des: np.ndarray
    q_hat: np.ndarray
    dq_hat: np.ndarray
    thrust_applied: np.ndarray
    torque_applied: np.ndarray
    saturated: np.ndarray
    cmd_saturated: np.ndarray
    tx_pos: np.ndarray
    tx_quat: np.ndarray
    tx_vel: np.ndarray
    tx_acc: np.ndarray
    tx_omega_body: np.ndarray
    tx_domega_body: np.ndarray
    failure: str = ''
    wall_s: float = 0.0

    def __post_init__(self) -> None:
        self.t_ns = np.asarray(self.t_ns, dtype=np.int64)
        n = self.t_ns.shape[0]
        for name, shape in ROW_SHAPES.items():
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (n, *shape):
                raise ValueError(f'FlightLog.{name}: shape {arr.shape}, expected {(n, *shape)}')
            setattr(self, name, arr)

    @property
    def steps(self) -> int:
        """Number of steps flown (rows)."""
        return int(self.t_ns.shape[0])

    @property
    def t(self) -> np.ndarray:
        """Sim time [s] (N,)."""
        return self.t_ns * 1e-9

    def signals(self) -> dict:
        """``{name: array}`` of ``t_ns`` and every signal (for generic code and tests)."""
        return {'t_ns': self.t_ns, **{n: getattr(self, n) for n in ROW_SHAPES}}

    def head(self, steps: int) -> FlightLog:
        """The first ``steps`` rows (views)."""
        return dataclasses.replace(self, **{k: v[:steps] for k, v in self.signals().items()})


class FlightBuffer:
    """Preallocated rows of a flight of at most ``capacity`` steps, filled step by step.

    ``arrays[name][k]`` is row k of signal ``name`` (NaN until written; ``t_ns`` 0);
    ``steps`` is the number of rows filled, ``failure`` and ``wall_s`` as in
    :class:`FlightLog`.
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = int(capacity)
        self.arrays = {'t_ns': np.zeros(self.capacity, dtype=np.int64)}
        for name, shape in ROW_SHAPES.items():
            self.arrays[name] = np.full((self.capacity, *shape), np.nan)
        self.steps = 0
        self.failure = ''
        self.wall_s = 0.0

    def finish(self) -> FlightLog:
        """The :class:`FlightLog` of the ``steps`` rows filled."""
        n = self.steps
        return FlightLog(**{k: v[:n] for k, v in self.arrays.items()}, failure=self.failure,
                         wall_s=self.wall_s)
