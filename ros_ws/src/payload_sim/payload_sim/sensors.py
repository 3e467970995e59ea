"""Sensor models of Sec. IV and Remarks 4-5 (numpy only, no ROS).

Three groups of measurements are produced from the simulator's ground truth:

- per drone, relative to the payload (Remarks 4-5): position ``p_i - p_o`` and acceleration
  ``ddp_i - ddp_o`` in ``world_ned`` (what eqs. 26 and 28 need), Gaussian noise with standard
  deviations ``sigma_rel_pos`` = 0.01 m and ``sigma_rel_acc`` = 0.01 m/s^2 per axis by default
  (errata item 11: the paper's "variance sigma = 10 mm" is a standard deviation);
- the payload's own sensor module: position, velocity, orientation, linear (kinematic)
  acceleration in ``world_ned``, body angular velocity and body angular acceleration
  (``payload_frd``), noise-free by default (Sec. IV: "very low after filtering");
- each drone's own IMU/attitude estimate: orientation ``R_world_drone`` and body rates,
  noise-free by default.

Determinism: every call draws exactly ``N_NOISE = 66`` standard normals from the given
``np.random.Generator`` in one call, whatever the configuration (zero deviations simply
scale their samples by 0), in this fixed order::

    [ 0:12) relative position, drone-major (drone 0 x, y, z, drone 1 x, ...)
    [12:24) relative acceleration, drone-major
    [24:27) payload position          [27:30) payload velocity
    [30:33) payload attitude error     [33:36) payload acceleration
    [36:39) payload body rate          [39:42) payload body angular acceleration
    [42:54) drone attitude errors, drone-major
    [54:66) drone body rates, drone-major

so two runs with the same seed are bit-identical, and changing one deviation does not shift
the noise of any other channel. Attitude noise is a body-frame rotation vector ``d`` [rad]:
``R_meas = R exp(d^x)``; with zero deviation the true rotation is returned unchanged.
Quaternions are ``[x, y, z, w]`` (scalar last, ``w >= 0``), via :mod:`payload_common.so3`.
"""
from dataclasses import dataclass, fields

import numpy as np
from payload_common import so3, validate

from payload_sim.dynamics import Accelerations, N_DRONES, SystemParams, SystemState

N_NOISE = 66


@dataclass(frozen=True)
class SensorConfig:
    """Noise standard deviations (per axis, >= 0, finite; from the schema, no defaults).

    Parameters
    ----------
    sigma_rel_pos : float
        [m] relative position ``p_i - p_o``.
    sigma_rel_acc : float
        [m/s^2] relative acceleration ``ddp_i - ddp_o``.
    sigma_payload_pos, sigma_payload_vel : float
        [m], [m/s] payload position and velocity.
    sigma_payload_att : float
        [rad] payload attitude error (body rotation vector).
    sigma_payload_acc : float
        [m/s^2] payload linear acceleration.
    sigma_payload_omega, sigma_payload_domega : float
        [rad/s], [rad/s^2] payload body rate and angular acceleration.
    sigma_drone_att : float
        [rad] drone attitude error (body rotation vector).
    sigma_drone_omega : float
        [rad/s] drone body rates.
    """

    sigma_rel_pos: float
    sigma_rel_acc: float
    sigma_payload_pos: float
    sigma_payload_vel: float
    sigma_payload_att: float
    sigma_payload_acc: float
    sigma_payload_omega: float
    sigma_payload_domega: float
    sigma_drone_att: float
    sigma_drone_omega: float

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, validate.nonnegative(f.name, getattr(self, f.name)))


@dataclass(frozen=True, eq=False)
class RelativeMeasurement:
    """Drone-to-payload measurements (Remarks 4-5), ``world_ned``.

    Parameters
    ----------
    pos_rel_world : (4, 3) array
        ``p_i - p_o`` [m].
    acc_rel_world : (4, 3) array
        ``ddp_i - ddp_o`` [m/s^2].
    """

    pos_rel_world: np.ndarray
    acc_rel_world: np.ndarray


@dataclass(frozen=True, eq=False)
class PayloadSensorReport:
    """The payload sensor module's report.

    Parameters
    ----------
    pos_world : (3,) array
        [m], ``world_ned``.
    vel_world : (3,) array
        [m/s], ``world_ned``.
    quat_world_payload : (4,) array
        Orientation ``[x, y, z, w]`` of ``payload_frd`` in ``world_ned``.
    R_world_payload : (3, 3) array
        The same orientation as a matrix.
    acc_world : (3,) array
        Kinematic acceleration ``ddp_o`` [m/s^2], ``world_ned`` (gravity included, not a
        specific force).
    omega_body : (3,) array
        [rad/s], ``payload_frd``.
    domega_body : (3,) array
        [rad/s^2], ``payload_frd``.
    """

    pos_world: np.ndarray
    vel_world: np.ndarray
    quat_world_payload: np.ndarray
    R_world_payload: np.ndarray
    acc_world: np.ndarray
    omega_body: np.ndarray
    domega_body: np.ndarray


@dataclass(frozen=True, eq=False)
class DroneImu:
    """Each drone's own attitude and rate measurements (drone index 0..3).

    Parameters
    ----------
    quat_world_drone : (4, 4) array
        Orientations ``[x, y, z, w]`` of ``drone_<i>/base_link_frd`` in ``world_ned``.
    R_world_drone : (4, 3, 3) array
        The same orientations as matrices.
    omega_body : (4, 3) array
        Body rates [rad/s], each drone's body FRD frame.
    """

    quat_world_drone: np.ndarray
    R_world_drone: np.ndarray
    omega_body: np.ndarray


@dataclass(frozen=True, eq=False)
class Measurements:
    """All sensor outputs of one sample."""

    relative: RelativeMeasurement
    payload: PayloadSensorReport
    drones: DroneImu


def _perturb(rot: np.ndarray, dphi: np.ndarray, sigma: float) -> np.ndarray:
    if sigma == 0.0:
        return rot.copy()
    return rot @ so3.exp_so3(sigma * dphi)


def _noisy(value: np.ndarray, sigma: float, z: np.ndarray) -> np.ndarray:
    """``value + sigma z`` as a new array (a copy of ``value`` when ``sigma`` is 0)."""
    if sigma == 0.0:
        return value.copy()
    return value + sigma * z


def measure(config: SensorConfig, params: SystemParams, state: SystemState,
            acc: Accelerations, rng: np.random.Generator) -> Measurements:
    """Sample every sensor at ``state``.

    Parameters
    ----------
    config : SensorConfig
    params : SystemParams
    state : SystemState
        Ground truth at the sample time.
    acc : Accelerations
        Accelerations at ``state`` (as returned by :func:`payload_sim.dynamics.step` for the
        new state, or :func:`payload_sim.dynamics.accelerations`).
    rng : np.random.Generator
        The single noise source; exactly ``N_NOISE`` normals are drawn (see module doc).

    Returns
    -------
    Measurements

    Notes
    -----
    A channel with zero deviation is an exact copy of the truth (not ``truth + 0 z``, which
    differs only in the sign of a zero); its normals are drawn all the same.
    """
    del params  # kept for a stable signature: the geometry (eq. 25) is already in ``acc``
    z = rng.standard_normal(N_NOISE)
    cfg = config
    pos_rel = acc.pos_drone_world - state.pos_world
    if cfg.sigma_rel_pos != 0.0:
        pos_rel += cfg.sigma_rel_pos * z[0:12].reshape(N_DRONES, 3)
    acc_rel = acc.acc_drone_world - acc.acc_payload_world
    if cfg.sigma_rel_acc != 0.0:
        acc_rel += cfg.sigma_rel_acc * z[12:24].reshape(N_DRONES, 3)
    r_o = _perturb(state.R_world_payload, z[30:33], cfg.sigma_payload_att)
    payload = PayloadSensorReport(
        pos_world=_noisy(state.pos_world, cfg.sigma_payload_pos, z[24:27]),
        vel_world=_noisy(state.vel_world, cfg.sigma_payload_vel, z[27:30]),
        quat_world_payload=so3.rot_to_quat(r_o),
        R_world_payload=r_o,
        acc_world=_noisy(acc.acc_payload_world, cfg.sigma_payload_acc, z[33:36]),
        omega_body=_noisy(state.omega_payload, cfg.sigma_payload_omega, z[36:39]),
        domega_body=_noisy(acc.domega_payload, cfg.sigma_payload_domega, z[39:42]))
    if cfg.sigma_drone_att == 0.0:
        r_d = state.R_world_drone.copy()
    else:
        dphi = z[42:54].reshape(N_DRONES, 3)
        r_d = np.stack([_perturb(state.R_world_drone[i], dphi[i], cfg.sigma_drone_att)
                        for i in range(N_DRONES)])
    quat_d = np.empty((N_DRONES, 4))
    for i in range(N_DRONES):
        quat_d[i] = so3.rot_to_quat(r_d[i])
    drones = DroneImu(
        quat_world_drone=quat_d,
        R_world_drone=r_d,
        omega_body=_noisy(state.omega_drone, cfg.sigma_drone_omega,
                          z[54:66].reshape(N_DRONES, 3)))
    return Measurements(RelativeMeasurement(pos_rel, acc_rel), payload, drones)
