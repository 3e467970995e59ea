"""The simulator's per-step maths on the numba kernels: ``sim.backend: compiled`` (pure).

Functions with the signatures and results of their reference forms, which stay the
documented ones (the docs cite them; ``sim.backend: reference`` flies them):

================================  ==================================================
here                              reference
================================  ==================================================
:func:`step`                      :func:`payload_sim.dynamics.step` (eq. 1, RK4)
:func:`actuator_step`             :func:`payload_sim.actuators.step`
:func:`measure`                   :func:`payload_sim.sensors.measure`
:func:`advance`                   :func:`payload_sim.simulator.advance` (the rotor
                                  model and the step in one kernel call; the one the
                                  simulator uses, beside :func:`measure`)
================================  ==================================================

Each checks its inputs as the reference does (same errors), calls one kernel of
:mod:`payload_sim.kernels` and wraps the result in the reference's dataclasses (views of one
buffer). The noise is drawn here in numpy, ``rng.standard_normal(N_NOISE)`` once per call
as the reference does, so the same seed gives the same numbers in both backends. Where a
kernel reports a case it does not handle (a non-finite integration, a rotation that needs
the SVD re-projection, a 6x6 matrix that is not SPD) :func:`step` runs the reference step
instead, which raises the reference's error or takes its fallback. ``test/test_compiled.py``
holds both backends equal (each function on random inputs; whole flights to 1e-12).

Where the kernels come from (:data:`KERNELS_FROM`): ``'aot'``, the extension module
``payload_sim_kernels`` that the set-up compiled ahead of time from this ``kernels.py``
(``tools/setup.sh`` runs :mod:`payload_sim.build_kernels` after each build; its source
stamp must equal this ``kernels.py``'s); otherwise ``'jit'``, :mod:`payload_sim.kernels`
itself (numba, compiled on first use and cached in ``NUMBA_CACHE_DIR``: e.g. benchmarks that
import a source tree). No flight of the set-up's install pays a compilation, nor numba's
import.
"""
from __future__ import annotations

import numpy as np
from payload_common import aot, validate

from payload_sim import actuators, dynamics, kernel_abi, sensors

N_DRONES = dynamics.N_DRONES


def _load_kernels() -> tuple:
    """``(module, 'aot' | 'jit')``: the ahead-of-time module if it matches the sources."""
    return aot.load('payload_sim_kernels', kernel_abi.source_stamp(), 'payload_sim.kernels')


kernels, KERNELS_FROM = _load_kernels()
# Frozen dataclasses of what the kernels computed are made without their __init__ (which
# sets each field through object.__setattr__): object.__new__, then the fields into
# __dict__ in one update. They have no __post_init__ checks to skip.
_new = object.__new__


def _system_constants(params: dynamics.SystemParams) -> tuple:
    """The kernels' constants of ``params`` (computed once, kept on the immutable params)."""
    cached = params.__dict__.get('_kernel_constants')
    if cached is None:
        c = params._c
        cached = (np.array(c['mass6']), np.array(c['J_all']), np.array(c['J_drone_inv']),
                  np.array(params.drone_mass), np.array(params.joint_offsets_payload),
                  float(params.link_length), float(params.gravity))
        params.__dict__['_kernel_constants'] = cached
    return cached


def accelerations_from_buffer(buf: np.ndarray) -> dynamics.Accelerations:
    """:class:`dynamics.Accelerations` as read-only views of a kernel buffer (N_ACC,)."""
    buf.flags.writeable = False
    dy, ex = buf[:90], buf[90:]
    acc = _new(dynamics.Accelerations)   # the frozen dataclass, its fields in one go
    acc.__dict__.update(
        acc_payload_world=dy[3:6], domega_payload=dy[75:78],
        dw_link_world=dy[18:30].reshape(N_DRONES, 3),
        domega_drone=dy[78:90].reshape(N_DRONES, 3),
        dq_link_world=dy[6:18].reshape(N_DRONES, 3),
        ddq_link_world=ex[0:12].reshape(N_DRONES, 3),
        pos_drone_world=ex[12:24].reshape(N_DRONES, 3),
        vel_drone_world=ex[24:36].reshape(N_DRONES, 3),
        acc_drone_world=ex[36:48].reshape(N_DRONES, 3),
        force_drone_world=ex[48:60].reshape(N_DRONES, 3), tension_link=ex[60:64],
        _buffer=buf)
    return acc


def _acc_buffer(acc: dynamics.Accelerations) -> np.ndarray:
    """The kernel buffer behind ``acc``; for reference accelerations, one built from the
    fields the sensors read (the others zero)."""
    buf = acc.__dict__.get('_buffer')
    if buf is None:
        buf = np.zeros(kernel_abi.N_ACC)
        buf[3:6] = acc.acc_payload_world
        buf[75:78] = acc.domega_payload
        buf[102:114] = acc.pos_drone_world.ravel()
        buf[126:138] = acc.acc_drone_world.ravel()
        buf.flags.writeable = False
        acc.__dict__['_buffer'] = buf
    return buf


def step(params: dynamics.SystemParams, state: dynamics.SystemState, thrust, torque_body,
         dt: float, substeps: int = 1) -> tuple:
    """:func:`payload_sim.dynamics.step` on :func:`payload_sim.kernels.rk4_step`.

    Same parameters, returns and errors: ``(SystemState, Accelerations)`` at ``t + dt``.
    """
    thrust, torque_body = dynamics._check_inputs(thrust, torque_body)
    dt = validate.check_dt(dt)
    substeps = validate.integer('substeps', substeps, 1)
    y = np.empty(90)
    buf = np.empty(kernel_abi.N_ACC)
    status = kernels.rk4_step(state._packed, np.array(thrust, dtype=float),
                              np.array(torque_body, dtype=float), dt, substeps,
                              *_system_constants(params), y, buf)
    if status != kernel_abi.OK:
        return dynamics.step(params, state, thrust, torque_body, dt, substeps)
    return dynamics._state_from_packed(y), accelerations_from_buffer(buf)


def _actuator_constants(cfg: actuators.ActuatorConfig) -> tuple:
    cached = cfg.__dict__.get('_kernel_constants')
    if cached is None:
        inv_cols = np.array([[list(col) for col in geo._inv_cols] for geo in cfg.geometry])
        eff = np.array([geo.effectiveness for geo in cfg.geometry])
        f_max = np.array([geo.thrust_max for geo in cfg.geometry])
        cached = (inv_cols, eff, f_max)
        cfg.__dict__['_kernel_constants'] = cached
    return cached


def actuator_step(cfg: actuators.ActuatorConfig, rotor_thrust: np.ndarray, thrust, torque_body,
                  dt: float) -> tuple:
    """:func:`payload_sim.actuators.step` on :func:`payload_sim.kernels.actuator_step`."""
    decay, mean_w = cfg.lag_factors(dt)
    inv_cols, eff, f_max = _actuator_constants(cfg)
    nxt = np.empty((N_DRONES, 4))
    t_app = np.empty(N_DRONES)
    tau_app = np.empty((N_DRONES, 3))
    sat = np.empty((N_DRONES, 4), dtype=np.bool_)
    kernels.actuator_step(inv_cols, eff, f_max, np.array(rotor_thrust, dtype=float),
                          np.array(thrust, dtype=float).reshape(N_DRONES),
                          np.array(torque_body, dtype=float).reshape(N_DRONES, 3),
                          float(decay), float(mean_w), nxt, t_app, tau_app, sat)
    return nxt, actuators.Applied(thrust=t_app, torque_body=tau_app, saturated=sat)


_NO_ROTORS = (np.zeros((N_DRONES, 4, 4)), np.zeros((N_DRONES, 4, 4)), np.zeros(N_DRONES),
              np.zeros((N_DRONES, 4)), 0.0, 0.0)


def advance(cfg, run, thrust, torque_body):
    """:func:`payload_sim.simulator.advance` on :func:`payload_sim.kernels.advance`.

    ``cfg`` a ``simulator.SimConfig``, ``run`` a ``simulator.SimRun``; returns ``(state,
    accelerations, rotor_thrust, applied)`` of the next step (the fields of the next
    ``SimRun``), or None where the reference must decide (a non-finite integration, the SVD
    re-projection, a matrix that is not SPD): the caller then runs the reference advance,
    which raises its error or takes its fallback. Non-finite or misshaped commands raise
    the reference's ValueError here.
    """
    thrust = np.ascontiguousarray(validate.finite_array('thrust', thrust, (N_DRONES,)))
    torque = np.ascontiguousarray(validate.finite_array('torque_body', torque_body,
                                                        (N_DRONES, 3)))
    act = cfg.actuators
    enabled = act.enabled
    if enabled:
        decay, mean_w = act.lag_factors(cfg.dt)
        rotors_in = _actuator_constants(act) + (np.ascontiguousarray(run.rotor_thrust),
                                                float(decay), float(mean_w))
    else:
        rotors_in = _NO_ROTORS
    y = np.empty(90)
    buf = np.empty(kernel_abi.N_ACC)
    rotor_out = np.empty((N_DRONES, 4))
    t_app = np.empty(N_DRONES)
    tau_app = np.empty((N_DRONES, 3))
    sat = np.zeros((N_DRONES, 4), dtype=np.bool_)
    status = kernels.advance(run.state._packed, thrust, torque, cfg.dt, cfg.substeps,
                             *_system_constants(cfg.system), enabled, *rotors_in, y, buf,
                             rotor_out, t_app, tau_app, sat)
    if status != kernel_abi.OK:
        return None
    if enabled:
        applied = actuators.Applied(thrust=t_app, torque_body=tau_app, saturated=sat)
    else:
        applied = actuators.Applied(thrust=thrust.copy(), torque_body=torque.copy(),
                                    saturated=sat)
        rotor_out = run.rotor_thrust
    return (dynamics._state_from_packed(y), accelerations_from_buffer(buf), rotor_out,
            applied)


def _sigmas(config: sensors.SensorConfig) -> np.ndarray:
    cached = config.__dict__.get('_kernel_sigmas')
    if cached is None:
        cached = np.array([config.sigma_rel_pos, config.sigma_rel_acc,
                           config.sigma_payload_pos, config.sigma_payload_vel,
                           config.sigma_payload_att, config.sigma_payload_acc,
                           config.sigma_payload_omega, config.sigma_payload_domega,
                           config.sigma_drone_att, config.sigma_drone_omega])
        config.__dict__['_kernel_sigmas'] = cached
    return cached


def measure(config: sensors.SensorConfig, params: dynamics.SystemParams,
            state: dynamics.SystemState, acc: dynamics.Accelerations,
            rng: np.random.Generator) -> sensors.Measurements:
    """:func:`payload_sim.sensors.measure` on :func:`payload_sim.kernels.sensor_maths`
    (the same ``N_NOISE`` normals drawn from ``rng``)."""
    del params
    z = rng.standard_normal(sensors.N_NOISE)
    out = np.empty(kernel_abi.N_SENSOR_OUT)
    kernels.sensor_maths(state._packed, _acc_buffer(acc), z, _sigmas(config), out)
    payload = _new(sensors.PayloadSensorReport)
    payload.__dict__.update(
        pos_world=out[24:27], vel_world=out[27:30], quat_world_payload=out[30:34],
        R_world_payload=out[34:43].reshape(3, 3), acc_world=out[43:46],
        omega_body=out[46:49], domega_body=out[49:52])
    drones = _new(sensors.DroneImu)
    drones.__dict__.update(quat_world_drone=out[52:68].reshape(N_DRONES, 4),
                           R_world_drone=out[68:104].reshape(N_DRONES, 3, 3),
                           omega_body=out[104:116].reshape(N_DRONES, 3))
    relative = _new(sensors.RelativeMeasurement)
    relative.__dict__.update(pos_rel_world=out[0:12].reshape(N_DRONES, 3),
                             acc_rel_world=out[12:24].reshape(N_DRONES, 3))
    meas = _new(sensors.Measurements)
    meas.__dict__.update(relative=relative, payload=payload, drones=drones)
    return meas
