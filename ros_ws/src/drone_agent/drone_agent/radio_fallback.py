"""Onboard fallbacks of a drone agent by the age of its radio input (pure; no ROS).

The agent computes on each of its own onboard samples (relative measurement + IMU, stamped
``t``) with the newest radio message it holds: what the payload transmits (``R_o``,
``w_o``, ``dw_o``) and its link set-point (``q_i^d``, ``dq_i^d``, ``f_i^d``), computed from
the payload sample stamped ``t_r``. The radio's **age** is ``a = t - t_r`` in sim time
(both stamps come from the simulator's clock, so the age means the same in lockstep and in
real time). Each case is counted by the node:

``fresh`` (``a <= period``, lockstep always has ``a = 0``)
    The message is used as it is.
``extrapolated`` (``period < a <= max_input_age_s``)
    Payload state and set-point are carried forward by ``a`` with their own rates:
    ``w_o(a) = w_o + a dw_o``, ``dw_o`` held, ``R_o(a) = R_o exp((a w_o + a^2 dw_o / 2)^)``
    (exact for a fixed rotation axis, second order otherwise); the set-point moves on its
    great circle at constant rate: with ``s = |P dq_d|`` (``P = I - q_d q_d^T``,
    ``e = P dq_d / s``), ``q_d(a) = q_d cos(s a) + e sin(s a)`` and
    ``dq_d(a) = s (e cos(s a) - q_d sin(s a))``; ``f_d`` held; the payload's linear
    acceleration ``ddp_o`` held (its rate, the jerk, is not transmitted).
``hold`` (``a > max_input_age_s``)
    The documented hold: the payload attitude and the desired link direction stay where the
    extrapolation put them at ``a = max_input_age_s``, every rate is zero (``w_o = dw_o =
    0``, ``dq_d = 0``, and ``ddp_o = 0``: the payload is taken as at rest, the only
    consistent guess without its state) and ``f_d`` is the last one. The attitude loop
    (AMFC-4 on the drone's own IMU) keeps running, so the drone holds its last desired link
    direction and force.
``none`` (no radio message yet: an agent that just started, or joined mid-flight)
    The link Kalman filter runs on the onboard measurements with a level, non-rotating
    payload (``R_o = I``, ``w_o = dw_o = 0``: the payload's reference attitude), so it is
    converged when the first set-point arrives; no command is computed (the drone's own
    flight controller, modelled by the simulator, flies it meanwhile).

The link filter is therefore never stalled by the radio: it steps on every onboard sample.
A radio message newer than the onboard sample (``a < 0``, an agent behind its own input
queue) counts as ``fresh`` and is used as it is (never extrapolated backwards).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import math

from drone_agent import agent_control
from drone_agent import link_kf
import numpy as np
from payload_common import params as schema
from payload_common import so3
from payload_common.lockstep import dt_ns_from_rate
from payload_common.validate import positive

FRESH, EXTRAPOLATED, HOLD, NONE = 'fresh', 'extrapolated', 'hold', 'none'
CASES = (FRESH, EXTRAPOLATED, HOLD, NONE)
_LEVEL = np.eye(3)
_ZERO3 = np.zeros(3)


@dataclass(frozen=True)
class FallbackConfig:
    """Age thresholds of the radio input.

    Attributes
    ----------
    period_s : float
        Control period ``1 / rate_hz`` [s]: up to this age the input is fresh.
    max_input_age_s : float
        Extrapolate up to this age [s] (``agent.max_input_age_s``, >= ``period_s``); older
        inputs are held.
    """

    period_s: float
    max_input_age_s: float

    def __post_init__(self):
        object.__setattr__(self, 'period_s', positive('period_s', self.period_s))
        object.__setattr__(self, 'max_input_age_s',
                           positive('max_input_age_s', self.max_input_age_s))
        if self.max_input_age_s < self.period_s:
            raise ValueError(f'max_input_age_s ({self.max_input_age_s} s) must be at least '
                             f'one control period ({self.period_s} s)')


def build(flat: dict) -> FallbackConfig:
    """Resolved parameters (role ``agent``) -> :class:`FallbackConfig`."""
    flat = schema.resolve(flat, schema.AGENT, strict=False)
    return FallbackConfig(period_s=dt_ns_from_rate(flat['rate_hz']) * 1e-9,
                          max_input_age_s=flat['agent.max_input_age_s'])


@dataclass(frozen=True)
class RadioSample:
    """One decoded radio message (module doc), the fields the agent uses.

    Attributes
    ----------
    stamp_ns : int
        Sim time of the payload sample it was computed from [ns].
    R_world_payload : (3, 3) array
        ``R_o``.
    omega_payload_frd : (3,) array
        ``w_o``, ``payload_frd`` [rad/s].
    domega_payload_frd : (3,) array
        ``dw_o``, ``payload_frd`` [rad/s^2].
    q_des_world : (3,) array
        ``q_i^d``, ``world_ned`` [-] (non-zero; normalised here).
    dq_des_world : (3,) array
        ``dq_i^d/dt``, ``world_ned`` [1/s].
    force_des : float
        ``f_i^d`` [N].
    acc_payload_world : (3,) array
        ``ddp_o``, ``world_ned`` [m/s^2] (transmitted; the own-weight estimate and the
        baseline read it).
    """

    stamp_ns: int
    R_world_payload: np.ndarray
    omega_payload_frd: np.ndarray
    domega_payload_frd: np.ndarray
    q_des_world: np.ndarray
    dq_des_world: np.ndarray
    force_des: float
    acc_payload_world: np.ndarray


def classify(cfg: FallbackConfig, age_s: float | None) -> str:
    """The case of module doc for a radio age [s] (``None``: no message yet)."""
    if age_s is None:
        return NONE
    if age_s <= cfg.period_s:
        return FRESH
    if age_s <= cfg.max_input_age_s:
        return EXTRAPOLATED
    return HOLD


def extrapolate(sample: RadioSample, age_s: float) -> dict:
    """``sample`` carried forward by ``age_s`` [s] >= 0 with its rates (module doc).

    Returns the radio's share of :class:`drone_agent.agent_control.AgentInputs` fields.
    """
    a = float(age_s)
    w = sample.omega_payload_frd
    dw = sample.domega_payload_frd
    rot = so3.exp_so3(a * w + (0.5 * a * a) * dw)
    q_d = sample.q_des_world / math.sqrt(float(sample.q_des_world @ sample.q_des_world))
    dq_t = sample.dq_des_world - float(q_d @ sample.dq_des_world) * q_d
    s = math.sqrt(float(dq_t @ dq_t))
    if s * a > 0.0:
        e = dq_t / s
        c, sn = math.cos(s * a), math.sin(s * a)
        q_a = c * q_d + sn * e
        dq_a = s * (c * e - sn * q_d)
    else:
        q_a, dq_a = q_d, dq_t
    return {'R_world_payload': sample.R_world_payload @ rot,
            'omega_payload_frd': w + a * dw, 'domega_payload_frd': dw,
            'q_des_world': q_a, 'dq_des_world': dq_a, 'force_des': sample.force_des,
            'acc_payload_world': sample.acc_payload_world}


def as_is(sample: RadioSample) -> dict:
    """The radio's share of the agent's inputs from ``sample`` as it is (case ``fresh``)."""
    return {'R_world_payload': sample.R_world_payload,
            'omega_payload_frd': sample.omega_payload_frd,
            'domega_payload_frd': sample.domega_payload_frd,
            'q_des_world': sample.q_des_world, 'dq_des_world': sample.dq_des_world,
            'force_des': sample.force_des, 'acc_payload_world': sample.acc_payload_world}


def radio_fields(cfg: FallbackConfig, sample: RadioSample | None, now_ns: int) -> tuple:
    """The radio's share of the agent's inputs at onboard sample time ``now_ns``.

    Returns
    -------
    case : str
        One of :data:`CASES`.
    age_s : float or None
        ``(now_ns - sample.stamp_ns) * 1e-9`` [s] (None without a sample).
    fields : dict or None
        ``R_world_payload``, ``omega_payload_frd``, ``domega_payload_frd``,
        ``q_des_world``, ``dq_des_world``, ``force_des``, ``acc_payload_world`` (None for
        ``none``).
    """
    if sample is None:
        return NONE, None, None
    age_s = (int(now_ns) - int(sample.stamp_ns)) * 1e-9
    case = classify(cfg, age_s)
    if case == FRESH:
        return case, age_s, as_is(sample)
    if case == EXTRAPOLATED:
        return case, age_s, extrapolate(sample, age_s)
    held = extrapolate(sample, cfg.max_input_age_s)
    held.update(omega_payload_frd=_ZERO3, domega_payload_frd=_ZERO3, dq_des_world=_ZERO3,
                acc_payload_world=_ZERO3)
    return case, age_s, held


def filter_only_step(cfg: agent_control.AgentConfig, state: agent_control.AgentState,
                     rel_pos_world: np.ndarray, rel_acc_world: np.ndarray,
                     dt: float) -> agent_control.AgentState:
    """Case ``none``: step only the link Kalman filter, level non-rotating payload.

    Parameters
    ----------
    rel_pos_world, rel_acc_world : (3,) array
        The onboard relative position [m] and acceleration [m/s^2], ``world_ned``.
    dt : float
        Control period [s].

    Returns
    -------
    AgentState
        ``state`` with the filter advanced; the AMFCs and differentiators unchanged
        (they start from their initial values when the first set-point arrives).
    """
    if hasattr(type(state), 'to_reference'):   # a compiled state (drone_agent.agent_compiled,
        state = state.to_reference()           # whose step takes either kind)
    kf_state, _est = link_kf.step(cfg.kf, state.kf, rel_pos_world, rel_acc_world, _LEVEL,
                                  _ZERO3, _ZERO3, dt)
    return replace(state, kf=kf_state)
