"""The simulator as the graph sees it: one lockstep step of dynamics + sensors (pure).

Both the ``payload_sim`` node and the in-process runner use exactly this, so the two modes
are the same computation. Time is integer nanoseconds: step ``k`` is at ``t_k = k dt_ns``.

Per step (zero-order hold of the commands over ``[t_k, t_k+1]``):

1. :func:`measure` samples every sensor at ``x_k`` with the accelerations ``a_k`` that the
   previous command produced at ``x_k`` (what an IMU reads at ``t_k``); at ``k = 0`` the
   system is at rest in the exact hover equilibrium, so ``a_0`` are the hover accelerations
   (zero).
2. The drone agents answer with ``(T_i, tau_i)`` for step ``k``.
3. :func:`advance` passes the commands through the drones' actuators
   (:mod:`payload_sim.actuators`: mixer with rotor limits, motor lag; skipped when
   ``actuators.enabled`` is false), integrates the *applied* thrust and torque to ``x_k+1``
   (RK4, ``substeps``) and returns ``a_k+1``; what was applied is kept in
   :attr:`SimRun.applied` (the bag records it next to the commands; with ideal actuators
   the commands themselves, never saturated).

The noise generator (``np.random.Generator``, seeded by ``seed``) is the one piece of
mutable state; it is carried in :class:`SimRun` and drawn a fixed number of times per step.

Backends (``sim.backend``): ``reference`` runs the readable numpy forms
(:func:`payload_sim.dynamics.step`, :func:`payload_sim.sensors.measure`,
:func:`payload_sim.actuators.step`); ``compiled`` (the default) runs the same maths on the
numba kernels of :mod:`payload_sim.kernels` through :mod:`payload_sim.compiled` (same
signatures, same noise draws, equal to round-off: ``test/test_compiled.py``). The start
(:func:`start`: hover, initial accelerations and rotor thrusts) is the reference in both.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from payload_common import geometry, validate
from payload_common import params as schema
from payload_common.lockstep import dt_ns_from_rate

from payload_common import rotors

from payload_sim import actuators, dynamics, sensors


@dataclass(frozen=True, eq=False)
class SimConfig:
    """Everything the simulator needs (built from parameters by :func:`build`).

    Attributes
    ----------
    system : dynamics.SystemParams
        The truth, drone masses and inertias included.
    sensors : sensors.SensorConfig
    dt_ns : int
        Control period [ns].
    substeps : int
        RK4 sub-steps per control period.
    duration_ns : int
        Flight duration [ns].
    seed : int
    initial_pos_world : (3,) array
        Initial payload position, world_ned [m] (at rest, level, in the formation).
    r_x, r_y : float
        Formation distances of the initial state [m].
    actuators : actuators.ActuatorConfig
        The drones' rotors and motors.
    backend : str
        ``'compiled'`` or ``'reference'`` (module doc).
    """

    system: dynamics.SystemParams
    sensors: sensors.SensorConfig
    dt_ns: int
    substeps: int
    duration_ns: int
    seed: int
    initial_pos_world: np.ndarray
    r_x: float
    r_y: float
    actuators: actuators.ActuatorConfig
    backend: str

    def __post_init__(self):
        validate.one_of('sim.backend', self.backend, schema.BACKENDS)
        if self.backend == 'compiled':
            from payload_sim import compiled
            impl = (compiled.measure, compiled.advance)
        else:
            impl = (sensors.measure, None)
        object.__setattr__(self, '_impl', impl)

    @property
    def dt(self) -> float:
        return self.dt_ns * 1e-9

    @property
    def n_steps(self) -> int:
        """Number of integration steps of the flight."""
        return int(self.duration_ns // self.dt_ns)


@dataclass(eq=False)
class SimRun:
    """Mutable run state: step index, physical state, accelerations, noise generator.

    ``rotor_thrust`` (4 drones, 4 rotors) [N] is the motors' state (None with ideal
    actuators); ``applied`` what the actuators delivered over the last period (None at
    step 0 and with ideal actuators).
    """

    k: int
    state: dynamics.SystemState
    acc: dynamics.Accelerations
    rng: np.random.Generator
    rotor_thrust: np.ndarray = None
    applied: actuators.Applied = None

    def t_ns(self, cfg: SimConfig) -> int:
        return self.k * cfg.dt_ns


def build(flat: dict) -> SimConfig:
    """Resolved parameters (role ``sim``) -> :class:`SimConfig`."""
    flat = schema.resolve(flat, schema.SIM, strict=False)
    rho = geometry.joint_offsets(flat['payload.joint_offset_x'], flat['payload.joint_offset_y'])
    j_drone = np.array([np.diag(np.asarray(flat['drones.inertia_diag']) * s)
                        for s in flat['drones.inertia_scale']])
    system = dynamics.SystemParams(
        payload_mass=flat['payload.mass'],
        payload_inertia=np.diag(flat['payload.inertia_diag']),
        joint_offsets_payload=rho, link_length=flat['link.length'],
        drone_mass=np.asarray(flat['drones.mass']), drone_inertia=j_drone,
        gravity=flat['gravity'])
    sens = sensors.SensorConfig(
        sigma_rel_pos=flat['noise.rel_position_std'],
        sigma_rel_acc=flat['noise.rel_acceleration_std'],
        sigma_payload_pos=flat['noise.payload_position_std'],
        sigma_payload_vel=flat['noise.payload_velocity_std'],
        sigma_payload_omega=flat['noise.payload_angular_velocity_std'],
        sigma_payload_domega=flat['noise.payload_angular_acceleration_std'],
        sigma_payload_att=flat['noise.payload_attitude_std'],
        sigma_payload_acc=flat['noise.payload_acceleration_std'],
        sigma_drone_att=flat['noise.drone_attitude_std'],
        sigma_drone_omega=flat['noise.drone_angular_velocity_std'])
    dt_ns = dt_ns_from_rate(flat['rate_hz'])
    return SimConfig(actuators=actuator_config(flat),
                     system=system, sensors=sens, dt_ns=dt_ns, substeps=flat['sim.substeps'],
                     duration_ns=int(round(flat['duration_s'] * 1e9)), seed=flat['seed'],
                     initial_pos_world=np.asarray(flat['initial.position'], dtype=float),
                     r_x=flat['formation.r_x'], r_y=flat['formation.r_y'],
                     backend=flat['sim.backend'])


def actuator_config(flat: dict) -> actuators.ActuatorConfig:
    """Resolved parameters (``actuators.*``) -> :class:`actuators.ActuatorConfig`."""
    geo = tuple(rotors.RotorGeometry(layout=flat['actuators.layout'],
                                     arm_length=flat['actuators.arm_length'],
                                     yaw_coefficient=flat['actuators.yaw_torque_coefficient'],
                                     thrust_max=f_max)
                for f_max in flat['actuators.rotor_thrust_max'])
    return actuators.ActuatorConfig(enabled=flat['actuators.enabled'], geometry=geo,
                                    time_constant=flat['actuators.motor_time_constant'])


def start(cfg: SimConfig) -> SimRun:
    """Step 0: at rest, level, links in the desired formation, drones in exact hover."""
    q0 = dynamics.formation_link_directions(cfg.system, cfg.r_x, cfg.r_y)
    state = dynamics.initial_state(cfg.system, cfg.initial_pos_world, q0)
    hover = dynamics.hover_inputs(cfg.system, state)
    state = dynamics.initial_state(cfg.system, cfg.initial_pos_world, q0,
                                   R_world_drone=hover.R_world_drone)
    acc = dynamics.accelerations(cfg.system, state, hover.thrust, hover.torque_body)
    rotor_thrust = None
    if cfg.actuators.enabled:
        rotor_thrust = actuators.initial_rotor_thrust(cfg.actuators, hover.thrust,
                                                      hover.torque_body)
    return SimRun(k=0, state=state, acc=acc, rng=np.random.default_rng(cfg.seed),
                  rotor_thrust=rotor_thrust)


def measure(cfg: SimConfig, run: SimRun) -> sensors.Measurements:
    """All sensor readings at step ``run.k`` (draws the step's noise)."""
    return cfg._impl[0](cfg.sensors, cfg.system, run.state, run.acc, run.rng)


def truth(cfg: SimConfig, run: SimRun) -> dynamics.DroneKinematics:
    """Ground-truth drone kinematics at step ``run.k`` (world_ned).

    The positions, velocities and accelerations of eqs. (25) and (27) were already evaluated
    with ``run.acc`` at ``run.state`` (the same formulas as
    :func:`payload_sim.dynamics.drone_kinematics`, equal to round-off; a test checks it), so
    they are returned from there instead of being recomputed.
    """
    del cfg
    acc = run.acc
    return dynamics.DroneKinematics(acc.pos_drone_world, acc.vel_drone_world,
                                    acc.acc_drone_world)


def advance(cfg: SimConfig, run: SimRun, thrust, torque_body) -> SimRun:
    """Integrate one control period with the commands of step ``run.k`` held.

    ``thrust`` (4,) [N] and ``torque_body`` (4, 3) [N m] are the agents' commands; with
    ``actuators.enabled`` the dynamics get what the rotors deliver (module doc, 3).
    Raises ValueError for non-finite commands (never integrated) or a non-finite state.
    """
    fast = cfg._impl[1]
    if fast is not None:
        out = fast(cfg, run, thrust, torque_body)
        if out is not None:
            state, acc, rotor_thrust, applied = out
            return SimRun(k=run.k + 1, state=state, acc=acc, rng=run.rng,
                          rotor_thrust=rotor_thrust, applied=applied)
    return _advance_reference(cfg, run, thrust, torque_body)


def _advance_reference(cfg: SimConfig, run: SimRun, thrust, torque_body) -> SimRun:
    """:func:`advance` in the reference form (``sim.backend: reference``, and the compiled
    backend's fallback)."""
    rotor_thrust = run.rotor_thrust
    if cfg.actuators.enabled:
        thrust = validate.finite_array('thrust', thrust)
        torque_body = validate.finite_array('torque_body', torque_body)
        rotor_thrust, applied = actuators.step(cfg.actuators, rotor_thrust, thrust,
                                               torque_body, cfg.dt)
        thrust, torque_body = applied.thrust, applied.torque_body
    else:
        applied = actuators.Applied(thrust=np.array(thrust, dtype=float),
                                    torque_body=np.array(torque_body, dtype=float),
                                    saturated=np.zeros((actuators.N_DRONES, len(rotors.AXES)),
                                                       dtype=bool))
    state, acc = dynamics.step(cfg.system, run.state, thrust, torque_body, cfg.dt,
                               cfg.substeps)
    return SimRun(k=run.k + 1, state=state, acc=acc, rng=run.rng, rotor_thrust=rotor_thrust,
                  applied=applied)
