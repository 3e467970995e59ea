"""Flight metrics of the issue, from ground-truth time series (numpy only, no ROS).

All arrays are in ``world_ned`` unless stated; drones 1..4 of the paper are array indices
0..3; quaternions are ``[x, y, z, w]``. Metrics that look at the settled flight use samples
with ``t >= t_from`` (10 s by default); the actuator ranges and the payload's largest Euler
angle are also given over the whole run (start-up transient included, errata item 13).

Metrics (fields of :class:`FlightMetrics`, units in :data:`UNITS`):

- ``pos_err_rms``, ``pos_err_max``: RMS and max of ``|p_o - p_o^d|``, t >= t_from;
  ``pos_err_rms_axis``: per-axis RMS (x, y, z).
- ``euler_max_abs``: max over t >= t_from of ``|phi|, |theta|, |psi|`` of ``R_world_payload``
  (Z-Y-X), and ``euler_max_abs_all`` over the whole run.
- ``formation_err_x_max``: max over t >= t_from of ``| |x_B(p_1 - p_2)| - r_x^d |`` where
  ``x_B(.)`` is the x component in ``payload_frd`` (``R_o^T (p_1 - p_2)``);
  ``formation_err_y_max`` likewise for ``| |y_B(p_3 - p_4)| - r_y^d |``.
- ``drone_distance_min``: the smallest distance between any two drones ``min_{i<j}
  |p_i - p_j|`` over the whole run (start-up included: a collision is one whenever it
  happens), ``drone_distance_min_settled`` over t >= t_from. The formation keeps drones
  1-2 and 3-4 ``r^d`` apart; a scheme without a formation term may bring them closer.
- ``q1_err_rms``, ``dq1_err_rms``: RMS of ``|q_1 - q_1_est|`` and ``|dq_1 - dq_1_est|``,
  t >= t_from (None if the series are missing).
- ``thrust_min``, ``thrust_max``, ``torque_abs_max`` (whole run) and
  ``torque_abs_max_settled`` (t >= t_from) (None if missing).
- ``startup_sag``: max of ``|p_o - p_o^d|`` over t < t_from (the start-up transient,
  issue 12; None if the flight has no sample there).
- ``yaw_overshoot``, ``yaw_settling_time`` (``compute_metrics(..., yaw_set=psi_d)`` with a
  nonzero set point, else None): the largest excursion of the payload's yaw past the set
  point as a fraction of it, and the first time from which ``|psi - psi_d|`` stays within
  ``YAW_BAND`` (0.03 rad) to the end (None if it never does).

:func:`series_from_log` builds the series of an in-process flight's log.
:func:`actuator_metrics` gives the rotor model's figures from the commanded and applied
thrust and torque of an in-process flight (``FlightLog``): time saturated per drone and axis,
max commanded vs max applied per drone and axis.
"""
from dataclasses import asdict, dataclass, fields
from typing import Mapping, Optional

import numpy as np
from payload_common import so3
from payload_common.rotors import AXES

UNITS = {
    't_from': 's', 'duration': 's', 'n_samples': '-',
    'pos_err_rms': 'm', 'pos_err_max': 'm', 'pos_err_rms_axis': 'm',
    'euler_max_abs': 'rad', 'euler_max_abs_all': 'rad',
    'formation_err_x_max': 'm', 'formation_err_y_max': 'm',
    'drone_distance_min': 'm', 'drone_distance_min_settled': 'm',
    'q1_err_rms': '-', 'dq1_err_rms': '1/s',
    'thrust_min': 'N', 'thrust_max': 'N', 'torque_abs_max': 'N m',
    'torque_abs_max_settled': 'N m',
    'startup_sag': 'm', 'yaw_overshoot': '-', 'yaw_settling_time': 's',
}
YAW_BAND = 0.03  # [rad] settling band of the yaw set-point response (issue 12)


def _arr(name: str, value, shape_tail: tuple, n: Optional[int]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise ValueError(f'{name}: expected shape (N, {", ".join(map(str, shape_tail))}), '
                         f'got {arr.shape}')
    if n is not None and arr.shape[0] != n:
        raise ValueError(f'{name}: expected {n} samples, got {arr.shape[0]}')
    return arr


@dataclass(frozen=True, eq=False)
class FlightSeries:
    """Time series of one flight (ground truth plus optional estimates and inputs).

    Parameters
    ----------
    t : (N,) array
        Time [s], increasing.
    pos_world : (N, 3) array
        Payload position [m].
    att_payload : (N, 4) or (N, 3, 3) array
        Payload attitude: quaternion ``[x, y, z, w]`` or ``R_world_payload``.
    pos_ref_world : (N, 3) array
        Reference payload position ``p_o^d`` [m].
    pos_drone_world : (N, 4, 3) array
        Drone positions [m].
    q1_world, q1_est_world, q1_des_world : (N, 3) arrays, optional
        Link-1 unit vector: true, Kalman-filter estimate, PINV desired value.
    dq1_world, dq1_est_world : (N, 3) arrays, optional
        Its rate [1/s]: true and estimated.
    thrust : (N, 4) array, optional
        ``T_i`` [N].
    torque_body : (N, 4, 3) array, optional
        ``tau_i`` [N m], drone body FRD.
    thrust_applied, torque_applied : (N, 4), (N, 4, 3) arrays, optional
        What the actuators delivered (mean over each step; NaN where not recorded, e.g. the
        last step).
    """

    t: np.ndarray
    pos_world: np.ndarray
    att_payload: np.ndarray
    pos_ref_world: np.ndarray
    pos_drone_world: np.ndarray
    q1_world: Optional[np.ndarray] = None
    q1_est_world: Optional[np.ndarray] = None
    q1_des_world: Optional[np.ndarray] = None
    dq1_world: Optional[np.ndarray] = None
    dq1_est_world: Optional[np.ndarray] = None
    thrust: Optional[np.ndarray] = None
    torque_body: Optional[np.ndarray] = None
    thrust_applied: Optional[np.ndarray] = None
    torque_applied: Optional[np.ndarray] = None

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(f't: expected a non-empty (N,) array, got shape {t.shape}')
        if t.size > 1 and np.any(np.diff(t) <= 0.0):
            raise ValueError('t: must be strictly increasing')
        n = t.size
        object.__setattr__(self, 't', t)
        att = np.asarray(self.att_payload, dtype=float)
        att = _arr('att_payload', att, (4,) if att.ndim == 2 else (3, 3), n)
        object.__setattr__(self, 'att_payload', att)
        specs = {'pos_world': (3,), 'pos_ref_world': (3,), 'pos_drone_world': (4, 3),
                 'q1_world': (3,), 'q1_est_world': (3,), 'q1_des_world': (3,),
                 'dq1_world': (3,), 'dq1_est_world': (3,), 'thrust': (4,),
                 'torque_body': (4, 3), 'thrust_applied': (4,), 'torque_applied': (4, 3)}
        for name, tail in specs.items():
            val = getattr(self, name)
            if val is not None:
                object.__setattr__(self, name, _arr(name, val, tail, n))

    @classmethod
    def from_mapping(cls, data: Mapping) -> 'FlightSeries':
        """Build from a mapping with the field names as keys (extra keys are ignored)."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    def rot_world_payload(self) -> np.ndarray:
        """``R_world_payload`` (N, 3, 3) whatever the stored attitude form."""
        if self.att_payload.ndim == 2:
            return so3.quat_to_rot(self.att_payload)
        return self.att_payload


@dataclass(frozen=True)
class FlightMetrics:
    """Metrics of one flight; see the module docstring and :data:`UNITS`."""

    t_from: float
    duration: float
    n_samples: int
    pos_err_rms: float
    pos_err_max: float
    pos_err_rms_axis: tuple
    euler_max_abs: tuple
    euler_max_abs_all: tuple
    formation_err_x_max: float
    formation_err_y_max: float
    drone_distance_min: float
    drone_distance_min_settled: float
    q1_err_rms: Optional[float] = None
    dq1_err_rms: Optional[float] = None
    thrust_min: Optional[float] = None
    thrust_max: Optional[float] = None
    torque_abs_max: Optional[float] = None
    torque_abs_max_settled: Optional[float] = None
    startup_sag: Optional[float] = None
    yaw_overshoot: Optional[float] = None
    yaw_settling_time: Optional[float] = None

    def as_dict(self) -> dict:
        """Plain dict (tuples stay tuples) for JSON/YAML output."""
        return asdict(self)


def series_from_log(log) -> FlightSeries:
    """The :class:`FlightSeries` of an in-process flight (a
    :class:`payload_bringup.flightlog.FlightLog`): payload and drone truth, reference, link 1
    true / estimated (``q_hat``) / desired, thrust and torque commands."""
    return FlightSeries(
        t=log.t, pos_world=log.pos, att_payload=log.quat, pos_ref_world=log.ref_pos,
        pos_drone_world=log.drone_pos, q1_world=log.q[:, 0], q1_est_world=log.q_hat[:, 0],
        q1_des_world=log.q_des[:, 0], dq1_world=log.dq[:, 0], dq1_est_world=log.dq_hat[:, 0],
        thrust=log.thrust, torque_body=log.torque_body)


def relative_positions_payload(series: FlightSeries) -> tuple:
    """Drone 1 w.r.t. drone 2 and drone 3 w.r.t. drone 4 in ``payload_frd`` [m], (N, 3) each.

    ``R_o^T (p_1 - p_2)`` and ``R_o^T (p_3 - p_4)`` (Figs. 9-10).
    """
    rot = series.rot_world_payload()
    p = series.pos_drone_world
    d12 = np.einsum('nji,nj->ni', rot, p[:, 0] - p[:, 1])
    d34 = np.einsum('nji,nj->ni', rot, p[:, 2] - p[:, 3])
    return d12, d34


def drone_distance_min(pos_drone_world: np.ndarray) -> np.ndarray:
    """Per sample, the smallest distance between any two drones [m], (N,).

    ``pos_drone_world`` (N, 4, 3) [m]; the minimum over the six pairs ``i < j``.
    """
    p = np.asarray(pos_drone_world, dtype=float)
    n = p.shape[1]
    d = [np.linalg.norm(p[:, i] - p[:, j], axis=1) for i in range(n) for j in range(i + 1, n)]
    return np.min(np.stack(d, axis=1), axis=1)


def _rms_norm(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(err * err, axis=-1))))


def yaw_response(t: np.ndarray, yaw: np.ndarray, yaw_set: float,
                 band: float = YAW_BAND) -> tuple:
    """``(overshoot, settling_time)`` of the yaw ``yaw`` [rad] (N,) towards ``yaw_set``
    [rad] (nonzero): overshoot = max excursion past the set point / ``|yaw_set|`` (0 if it
    never passes it); settling time [s] = first ``t`` from which ``|yaw - yaw_set| <= band``
    holds to the end (None if the last sample is outside)."""
    yaw_set = float(yaw_set)
    if yaw_set == 0.0:
        raise ValueError('yaw_response: the set point must be nonzero')
    err = np.angle(np.exp(1j * (np.asarray(yaw, dtype=float) - yaw_set)))   # wrapped
    past = err * np.sign(yaw_set)
    overshoot = float(max(past.max(), 0.0) / abs(yaw_set))
    outside = np.nonzero(np.abs(err) > band)[0]
    if outside.size == 0:
        return overshoot, float(t[0])
    last = int(outside[-1])
    return overshoot, (float(t[last + 1]) if last + 1 < len(t) else None)


def actuator_metrics(t: np.ndarray, thrust_cmd: np.ndarray, torque_cmd: np.ndarray,
                     thrust_applied: np.ndarray, torque_applied: np.ndarray,
                     saturated: np.ndarray) -> dict:
    """Rotor-model figures of one flight (issue 12).

    Parameters: ``t`` (N,) [s] (uniform steps); ``thrust_*`` (N, 4) [N]; ``torque_*``
    (N, 4, 3) [N m] drone FRD; ``saturated`` (N, 4, 4) per drone and :data:`AXES` (NaN rows,
    steps without an applied value, count as not saturated), or None when not recorded
    (a bag): ``saturated_s`` is then NaN.

    Returns ``{'saturated_s': (4, 4) [s] time saturated per drone and axis, 'cmd_max': (4, 4),
    'applied_max': (4, 4)}``: max |commanded| and max |applied| per drone and axis (thrust
    [N], roll/pitch/yaw torque [N m]).
    """
    t = np.asarray(t, dtype=float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    if saturated is None:
        sat_s = np.full((np.shape(thrust_cmd)[1], len(AXES)), np.nan)
    else:
        sat = np.nan_to_num(np.asarray(saturated, dtype=float), nan=0.0) > 0.5
        sat_s = sat.sum(axis=0) * dt
    cmd = np.concatenate([np.asarray(thrust_cmd, dtype=float)[:, :, None],
                          np.asarray(torque_cmd, dtype=float)], axis=2)
    app = np.concatenate([np.asarray(thrust_applied, dtype=float)[:, :, None],
                          np.asarray(torque_applied, dtype=float)], axis=2)
    return {'saturated_s': sat_s, 'cmd_max': np.nanmax(np.abs(cmd), axis=0),
            'applied_max': np.nanmax(np.abs(app), axis=0)}


def actuator_table(fig: dict) -> str:
    """Markdown table of :func:`actuator_metrics` (one row per drone and axis)."""
    lines = ['| drone | axis | time saturated [s] | max commanded | max applied |',
             '|---|---|---|---|---|']
    for i in range(fig['saturated_s'].shape[0]):
        for j, axis in enumerate(AXES):
            unit = 'N' if j == 0 else 'N m'
            sat = fig['saturated_s'][i, j]
            sat = '-' if np.isnan(sat) else f'{sat:.3f}'
            lines.append(f'| {i + 1} | {axis} | {sat} | '
                         f'{fig["cmd_max"][i, j]:.4g} {unit} | '
                         f'{fig["applied_max"][i, j]:.4g} {unit} |')
    return '\n'.join(lines)


def compute_metrics(series: FlightSeries, r_x: float = 3.0, r_y: float = 3.0,
                    t_from: float = 10.0, yaw_set: Optional[float] = None) -> FlightMetrics:
    """Compute :class:`FlightMetrics` from ``series``.

    Parameters
    ----------
    series : FlightSeries or mapping
        The flight's time series.
    r_x, r_y : float
        Formation targets ``r_x^d``, ``r_y^d`` [m] (Sec. IV: 3 m).
    t_from : float
        Start [s] of the settled window.
    yaw_set : float, optional
        The yaw set point ``reference.yaw`` [rad]; nonzero: the yaw response metrics.

    Raises
    ------
    ValueError
        If no sample has ``t >= t_from``.
    """
    if not isinstance(series, FlightSeries):
        series = FlightSeries.from_mapping(series)
    sel = series.t >= t_from
    if not np.any(sel):
        raise ValueError(f't_from: no samples at t >= {t_from} s (last t = {series.t[-1]})')
    err = series.pos_world[sel] - series.pos_ref_world[sel]
    err_norm = np.linalg.norm(err, axis=1)
    euler = np.abs(so3.rot_to_euler_zyx(series.rot_world_payload()))
    d12, d34 = relative_positions_payload(series)
    form_x = np.abs(np.abs(d12[sel, 0]) - r_x)
    form_y = np.abs(np.abs(d34[sel, 1]) - r_y)
    dmin = drone_distance_min(series.pos_drone_world)
    out = dict(
        t_from=float(t_from), duration=float(series.t[-1] - series.t[0]),
        n_samples=int(sel.sum()),
        pos_err_rms=_rms_norm(err), pos_err_max=float(err_norm.max()),
        pos_err_rms_axis=tuple(float(v) for v in np.sqrt(np.mean(err * err, axis=0))),
        euler_max_abs=tuple(float(v) for v in euler[sel].max(axis=0)),
        euler_max_abs_all=tuple(float(v) for v in euler.max(axis=0)),
        formation_err_x_max=float(form_x.max()), formation_err_y_max=float(form_y.max()),
        drone_distance_min=float(dmin.min()), drone_distance_min_settled=float(dmin[sel].min()))
    if series.q1_world is not None and series.q1_est_world is not None:
        out['q1_err_rms'] = _rms_norm(series.q1_world[sel] - series.q1_est_world[sel])
    if series.dq1_world is not None and series.dq1_est_world is not None:
        out['dq1_err_rms'] = _rms_norm(series.dq1_world[sel] - series.dq1_est_world[sel])
    if series.thrust is not None:
        out['thrust_min'] = float(series.thrust.min())
        out['thrust_max'] = float(series.thrust.max())
    if series.torque_body is not None:
        out['torque_abs_max'] = float(np.abs(series.torque_body).max())
        out['torque_abs_max_settled'] = float(np.abs(series.torque_body[sel]).max())
    early = ~sel
    if np.any(early):
        out['startup_sag'] = float(np.linalg.norm(series.pos_world[early]
                                                  - series.pos_ref_world[early], axis=1).max())
    if yaw_set:
        yaw = so3.rot_to_euler_zyx(series.rot_world_payload())[:, 2]
        out['yaw_overshoot'], out['yaw_settling_time'] = yaw_response(series.t, yaw, yaw_set)
    return FlightMetrics(**out)


_LABELS = {
    't_from': 'settled window starts at', 'duration': 'flight duration',
    'n_samples': 'samples in settled window',
    'pos_err_rms': 'payload position error RMS', 'pos_err_max': 'payload position error max',
    'pos_err_rms_axis': 'position error RMS (x, y, z)',
    'euler_max_abs': 'max |Euler| (phi, theta, psi), settled',
    'euler_max_abs_all': 'max |Euler| (phi, theta, psi), whole run',
    'formation_err_x_max': 'formation error drones 1-2 (x_B) max',
    'formation_err_y_max': 'formation error drones 3-4 (y_B) max',
    'drone_distance_min': 'min distance between any two drones (whole run)',
    'drone_distance_min_settled': 'min distance between any two drones, settled',
    'q1_err_rms': 'KF error RMS of q_1', 'dq1_err_rms': 'KF error RMS of dq_1',
    'thrust_min': 'thrust min (whole run)', 'thrust_max': 'thrust max (whole run)',
    'torque_abs_max': 'max |torque| (whole run)',
    'torque_abs_max_settled': 'max |torque|, settled',
    'startup_sag': 'start-up sag (max position error before the settled window)',
    'yaw_overshoot': 'yaw overshoot (fraction of the set point)',
    'yaw_settling_time': f'yaw within {YAW_BAND} rad of the set point from',
}


def _fmt(value) -> str:
    if value is None:
        return 'n/a'
    if isinstance(value, tuple):
        return ', '.join(_fmt(v) for v in value)
    if isinstance(value, int):
        return str(value)
    return f'{value:.4g}'


def _rows(metrics: FlightMetrics) -> list:
    return [(_LABELS[f.name], _fmt(getattr(metrics, f.name)), UNITS[f.name])
            for f in fields(metrics)]


def format_table(metrics: FlightMetrics) -> str:
    """Plain-text table: one metric per line (label, value, unit)."""
    rows = _rows(metrics)
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    return '\n'.join(f'{a:<{w0}}  {b:>{w1}}  {c}' for a, b, c in rows) + '\n'


def format_markdown(metrics: FlightMetrics) -> str:
    """Markdown table with columns metric | value | unit."""
    lines = ['| metric | value | unit |', '|---|---:|---|']
    cells = [[str(x).replace('|', '\\|') for x in row] for row in _rows(metrics)]
    lines += [f'| {a} | {b} | {c} |' for a, b, c in cells]
    return '\n'.join(lines) + '\n'
