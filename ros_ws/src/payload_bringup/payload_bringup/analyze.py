"""The analysis of a flight bag: its series and metrics (``fly analyze BAG`` reports them).

Reads a rosbag2 MCAP bag of the contract of :mod:`payload_bringup.bagcontract` (the graph's
recorder and ``./fly --mode inprocess`` both write it) with :mod:`payload_bringup.bagread`,
and builds a :class:`payload_bringup.metrics.FlightSeries` (all world_ned):

- payload truth from ``/sim/payload/odom`` (position, ``q_world_payload``; twist in
  ``payload_frd``), drones from ``/sim/drone_<i>/odom``, reference from ``/payload/reference``;
- true link 1 from the odometries (:func:`payload_bringup.kinematics.link_from_odometry`);
  geometry (``link.length``, ``payload.joint_offset_x/y``) and ``formation.r_x/r_y`` from
  ``/sim/params`` (the defaults of payload_common.params, with a warning, if absent);
- ``q_1`` and ``dq_1`` estimates from the diagnostics of ``/drone_1/cmd``, ``q_1`` desired from
  ``/drone_1/radio`` (``/drone_1/link_setpoint`` in bags before issue 10), thrust and torque
  from ``/drone_<i>/cmd``.

Series are aligned by header stamp (integer ns): a step is kept when it is present in every
ground-truth topic that the bag has (payload and drone odometries, reference); other series are
NaN where a step is missing, and their metrics use the steps they have. A missing topic gives a
warning (``no /sim/drone_3/odom: formation metrics of drones 3-4 skipped``) and the rest is
computed; a truncated bag is read up to its last complete chunk (:func:`bagread.read_raw`).
The report (markdown and figures) is :mod:`payload_bringup.report`.

:func:`log_series` gives the same series and info for an in-process flight log without
its bag (``./fly --mode inprocess``): the topics' fields are the values the bag writer
encodes, and both go through :func:`series_from_topics` (a test checks that they agree
on every field). A 60 s flight (232 k messages, 114 MB with the scene) loads from its bag
in 1.8-3.6 s (rosbags' reader is most of it), from its log in 0.2 s.
"""
from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
from payload_common import geometry
from payload_common import params as pparams

from payload_bringup import bagcontract, bagread, kinematics, metrics, timing_report
from payload_bringup.bagcontract import (drone_applied, drone_cmd, drone_odom, link_setpoint,
                                         N_DRONES, radio, PARAMS, PAYLOAD_ODOM, REFERENCE,
                                         STATUS)
from payload_bringup.bagread import BagError

T_FROM_S = 10.0


# --- series -------------------------------------------------------------------------------

def parse_params(text: str) -> dict:
    """Resolved parameters from the /sim/params YAML (a ``/**`` ROS 2 parameter file)."""
    values = pparams.parse_param_text(text, None, PARAMS)
    if not values:
        raise ValueError('no ros__parameters section')
    return pparams.resolve(values, strict=False)


def _unique_stamps(topic: str, dec: dict, warnings: list) -> dict:
    """Sort by stamp and keep the first message of a repeated stamp."""
    t = dec['t_ns']
    _, first = np.unique(t, return_index=True)
    if first.size != t.size:
        warnings.append(f'{topic}: {t.size - first.size} repeated stamps ignored')
    return {k: v[first] for k, v in dec.items()}


def _on_steps(t_common: np.ndarray, dec: dict | None, name: str) -> tuple:
    """``dec[name]`` on the steps ``t_common`` (NaN where missing) and the mask of present."""
    if dec is None:
        return None, np.zeros(t_common.size, dtype=bool)
    value = dec[name]
    out = np.full((t_common.size, *value.shape[1:]), np.nan)
    pos = np.searchsorted(t_common, dec['t_ns'])
    pos_c = np.minimum(pos, t_common.size - 1)
    hit = t_common[pos_c] == dec['t_ns']
    out[pos_c[hit]] = value[hit]
    present = np.zeros(t_common.size, dtype=bool)
    present[pos_c[hit]] = True
    return out, present


def load_series(bag) -> tuple:
    """Read ``bag`` and return ``(FlightSeries, info)``.

    ``info``: ``bag``, ``reader`` ('rosbag2' or 'mcap-stream'), ``recovery`` (for a stream
    read), ``params`` (resolved), ``params_from_bag``, ``topics`` ({topic: messages}),
    ``n_steps``, ``missing`` (topics), ``present`` ({series: (N,) bool mask of the steps
    it has}) and ``rows_present`` (their counts),
    ``status`` (last /sim/status as a dict, if any), ``timing``
    (:func:`payload_bringup.timing_report.from_bag`: the nodes' ``~/timing``, the drones'
    flight controllers, the command stamps) and ``warnings`` (list of str).

    Raises
    ------
    BagError
        If the bag cannot be read or has no payload ground truth (/sim/payload/odom).
    """
    bag = pathlib.Path(bag)
    raw, rinfo = bagread.read_raw(bag)
    warnings: list = []
    info = {'bag': str(bag), **rinfo, 'warnings': warnings,
            'topics': {t: len(d) for t, (_m, d) in raw.items()}}
    truncated = [r for r in rinfo.get('recovery', ()) if not r['complete']]
    from payload_bringup import bagio    # rosbags: not for log_series (./fly's start-up)
    store = bagio.typestore()

    flat = pparams.defaults()
    info['params_from_bag'] = False
    if raw.get(PARAMS, ('', []))[1]:
        try:
            msg = store.deserialize_cdr(raw[PARAMS][1][0], bagcontract.PARAMS_TYPE)
            flat = parse_params(msg.data)
            info['params_from_bag'] = True
        except Exception as exc:  # noqa: BLE001 - any bad text falls back to the defaults
            warnings.append(f'{PARAMS} unreadable ({type(exc).__name__}: {exc}): geometry and '
                            'formation targets are the defaults of payload_common.params')
    else:
        warnings.append(f'no {PARAMS}: geometry and formation targets are the defaults of '
                        'payload_common.params')
    info['params'] = flat

    if raw.get(STATUS, ('', []))[1]:
        try:
            st = store.deserialize_cdr(raw[STATUS][1][-1], bagcontract.STATUS_TYPE)
            info['status'] = {'step': int(st.step), 'finished': bool(st.finished),
                              'reason': st.reason, 'command_timeouts': int(st.command_timeouts),
                              'rejected_messages': int(st.rejected_messages)}
        except Exception as exc:  # noqa: BLE001
            warnings.append(f'{STATUS} unreadable: {type(exc).__name__}: {exc}')

    dec: dict = {}
    missing = []
    for topic, codec in bagcontract.analysed_topics().items():
        msgtype, datas = raw.get(topic, ('', []))
        if not datas:
            if topic not in bagcontract.LEGACY_TOPICS:
                missing.append(topic)
            continue
        if msgtype != codec.type_name:
            warnings.append(f'{topic} has type {msgtype}, expected {codec.type_name}: ignored')
            missing.append(topic)
            continue
        try:
            dec[topic] = _unique_stamps(topic, bagread.decode_topic(store, codec, datas),
                                        warnings)
        except Exception as exc:  # noqa: BLE001 - one bad topic must not stop the report
            warnings.append(f'{topic}: cannot decode ({type(exc).__name__}: {exc}): ignored')
            missing.append(topic)
    info['missing'] = missing
    try:   # ~/timing, /sim/command_status (payload_bringup.timing_report)
        info['timing'] = timing_report.from_bag(raw, store, {
            i: dec[drone_cmd(i)]['t_ns'] for i in range(1, N_DRONES + 1) if drone_cmd(i) in dec})
    except Exception as exc:  # noqa: BLE001 - a bad timing message must not stop the report
        info['timing'] = None
        warnings.append(f'timing topics unreadable ({type(exc).__name__}: {exc}): ignored')
    return series_from_topics(dec, info, truncated)


def log_series(log, flat: dict, bag) -> tuple:
    """``(FlightSeries, info)`` of an in-process flight ``log`` without reading its bag.

    What :func:`load_series` returns for the bag that
    ``payload_bringup.bagwrite.write_flight(bag, log, flat)`` writes: the topics' fields are
    the values that the writer encodes (:func:`payload_bringup.bagwrite.topic_fields`), the
    parameters are read back from the same /sim/params text, and the rest is
    :func:`series_from_topics`, the analysis of a bag (a test checks that the two agree on
    every field). ``info['reader']`` is ``'flight log'``.
    """
    from payload_bringup import bagwrite
    warnings: list = []
    dec = {}
    for t in bagcontract.step_topics():
        fields = bagwrite.topic_fields(log, t)
        if t.name != bagcontract.CLOCK and fields['t_ns'].size:
            dec[t.name] = _unique_stamps(t.name, fields, warnings)
    info = {'bag': str(bag), 'reader': 'flight log', 'warnings': warnings,
            'topics': bagwrite.message_counts(log, flat),
            'params': parse_params(pparams.params_file_text(flat)), 'params_from_bag': True,
            'missing': [t for t in bagcontract.analysed_topics()
                        if t not in dec and t not in bagcontract.LEGACY_TOPICS]}
    info['timing'] = timing_report.from_bag({}, None, {
        i: dec[drone_cmd(i)]['t_ns'] for i in range(1, N_DRONES + 1) if drone_cmd(i) in dec})
    return series_from_topics(dec, info, [])


def series_from_topics(dec: dict, info: dict, truncated: list) -> tuple:
    """``(FlightSeries, info)`` from the decoded topics ``dec`` (``{topic: {'t_ns': (n,),
    field: (n, ...)}}``, as :func:`payload_bringup.bagread.decode_topic`) and ``info`` with
    ``bag``, ``params``, ``missing`` and ``warnings`` (appended to); ``truncated``: the
    recovery records of the incomplete MCAP files (their warnings). The one analysis of
    :func:`load_series` and :func:`log_series`.
    """
    bag = info['bag']
    flat = info['params']
    warnings = info['warnings']
    if PAYLOAD_ODOM not in dec:
        note = (f'; truncated bag, {sum(r["messages"] for r in truncated)} messages '
                'recovered' if truncated else '')
        raise BagError(f'{bag}: no {PAYLOAD_ODOM} messages: no payload ground truth to '
                       f'analyse (topics: {", ".join(sorted(info["topics"])) or "none"}{note})')

    truth = [PAYLOAD_ODOM, REFERENCE] + [drone_odom(i) for i in range(1, N_DRONES + 1)]
    truth = [t for t in truth if t in dec]
    t_common = dec[PAYLOAD_ODOM]['t_ns']
    for topic in truth[1:]:
        t_common = np.intersect1d(t_common, dec[topic]['t_ns'], assume_unique=True)
    if t_common.size == 0:
        raise BagError(f'{bag}: no step is present in all of {", ".join(truth)}')
    for rec in truncated:
        warnings.append(
            f'truncated bag ({info["first_error"] or "no MCAP summary"}): recovered '
            f'{rec["messages"]} messages in {rec["chunks"]} complete chunks of '
            f'{pathlib.Path(rec["file"]).name} ({rec["file_size"]} bytes), sim time up to '
            f't = {t_common[-1] * 1e-9:.3f} s; the rest is lost ({rec["error"] or "no footer"})')
    longest = max(dec[t]['t_ns'].size for t in truth)
    if t_common.size < longest:
        warnings.append(f'kept {t_common.size} steps present in all ground-truth topics '
                        f'({", ".join(truth)}); dropped {longest - t_common.size} step(s)')
    info['n_steps'] = int(t_common.size)

    def get(topic, name):
        return _on_steps(t_common, dec.get(topic), name)

    pos, _ = get(PAYLOAD_ODOM, 'position')
    quat, _ = get(PAYLOAD_ODOM, 'orientation')
    vel_o = kinematics.world_velocity(quat, get(PAYLOAD_ODOM, 'linear')[0])
    omega_o, _ = get(PAYLOAD_ODOM, 'angular')
    if REFERENCE in dec:
        ref, _ = get(REFERENCE, 'position')
    else:
        ref = np.full_like(pos, np.nan)
        warnings.append(f'no {REFERENCE}: position-error metrics skipped')
    drones = np.full((t_common.size, N_DRONES, 3), np.nan)
    drone_vel = np.full((t_common.size, N_DRONES, 3), np.nan)
    # for the 3D figures (payload_bringup.animation): drone attitudes, desired links
    info['scene'] = {'drone_quat': np.full((t_common.size, N_DRONES, 4), np.nan),
                     'q_des': np.full((t_common.size, N_DRONES, 3), np.nan)}

    def setpoints(i):  # the radio; a bag from before issue 10 has link_setpoint
        return radio(i) if radio(i) in dec or link_setpoint(i) not in dec else link_setpoint(i)

    for i in range(1, N_DRONES + 1):
        if setpoints(i) in dec:
            info['scene']['q_des'][:, i - 1], _ = get(setpoints(i), 'q_des_world')
        topic = drone_odom(i)
        if topic in dec:
            drones[:, i - 1], _ = get(topic, 'position')
            q_d, _ = get(topic, 'orientation')
            info['scene']['drone_quat'][:, i - 1] = q_d
            drone_vel[:, i - 1] = kinematics.world_velocity(q_d, get(topic, 'linear')[0])
    for pair, axis in (((1, 2), 'x'), ((3, 4), 'y')):
        gone = [i for i in pair if drone_odom(i) not in dec]
        if gone:
            warnings.append(f'no {", ".join(drone_odom(i) for i in gone)}: formation metrics '
                            f'of drones {pair[0]}-{pair[1]} ({axis}_B) skipped')

    data = {'t': t_common * 1e-9, 'pos_world': pos, 'att_payload': quat,
            'pos_ref_world': ref, 'pos_drone_world': drones}
    rows = {}
    if drone_odom(1) in dec:
        rho1 = geometry.joint_offset(flat['payload.joint_offset_x'],
                                     flat['payload.joint_offset_y'], 1)
        data['q1_world'], data['dq1_world'] = kinematics.link_from_odometry(
            pos, quat, vel_o, omega_o, drones[:, 0], drone_vel[:, 0], rho1,
            float(flat['link.length']))
    else:
        warnings.append(f'no {drone_odom(1)}: true q_1, dq_1 and the KF metrics skipped')
    cmd1 = drone_cmd(1)
    if cmd1 in dec:
        data['q1_est_world'], rows['q1_est_world'] = get(cmd1, 'q_hat_world')
        data['dq1_est_world'], rows['dq1_est_world'] = get(cmd1, 'dq_hat_world')
    else:
        warnings.append(f'no {cmd1}: KF estimates of q_1, dq_1 skipped')
    if setpoints(1) in dec:
        data['q1_des_world'], rows['q1_des_world'] = get(setpoints(1), 'q_des_world')
    else:
        warnings.append(f'no {radio(1)}: desired q_1 not shown')
    cmds = [drone_cmd(i) for i in range(1, N_DRONES + 1)]
    if any(c in dec for c in cmds):
        thrust = np.full((t_common.size, N_DRONES), np.nan)
        torque = np.full((t_common.size, N_DRONES, 3), np.nan)
        present = np.ones(t_common.size, dtype=bool)
        for i, c in enumerate(cmds):
            thrust[:, i], ok = get(c, 'thrust')
            torque[:, i], _ = get(c, 'torque_body')
            present &= ok
        data['thrust'], data['torque_body'] = thrust, torque
        rows['thrust'] = rows['torque_body'] = present
        gone = [c for c in cmds if c not in dec]
        if gone:
            warnings.append(f'no {", ".join(gone)}: thrust and torque metrics skipped '
                            '(figures show the other drones)')
    else:
        warnings.append('no /drone_<i>/cmd: thrust and torque skipped')
    applied = [drone_applied(i) for i in range(1, N_DRONES + 1)]
    if all(a in dec for a in applied):        # what the actuators delivered (NaN: last step)
        data['thrust_applied'] = np.full((t_common.size, N_DRONES), np.nan)
        data['torque_applied'] = np.full((t_common.size, N_DRONES, 3), np.nan)
        for i, a in enumerate(applied):
            data['thrust_applied'][:, i], _ = get(a, 'thrust')
            data['torque_applied'][:, i], _ = get(a, 'torque_body')
    for name, ok in rows.items():
        if 0 < ok.sum() < ok.size and name in ('q1_est_world', 'thrust', 'q1_des_world'):
            warnings.append(f'{name}: present on {int(ok.sum())} of {ok.size} steps '
                            '(NaN elsewhere; metrics use the steps present)')
    info['rows_present'] = {k: int(v.sum()) for k, v in rows.items()}
    info['present'] = rows
    return metrics.FlightSeries.from_mapping(data), info


# --- metrics ------------------------------------------------------------------------------

def settled_from(t: np.ndarray) -> float:
    """Start of the settled window: 10 s, or the middle of the flight if that is earlier."""
    return float(min(T_FROM_S, 0.5 * (t[0] + t[-1])))


def _subset(series: metrics.FlightSeries, mask: np.ndarray) -> metrics.FlightSeries:
    data = {f.name: getattr(series, f.name) for f in dataclasses.fields(series)}
    return metrics.FlightSeries.from_mapping(
        {k: (None if v is None else np.asarray(v)[mask]) for k, v in data.items()})


def flight_metrics(series: metrics.FlightSeries, info: dict, t_from: float | None = None):
    """:func:`metrics.compute_metrics` with the gaps of ``info`` handled (module doc).

    Metrics whose inputs are missing are None; series present on only some steps are
    evaluated on those steps.
    """
    flat = info['params']
    r_x, r_y = float(flat['formation.r_x']), float(flat['formation.r_y'])
    t_from = settled_from(series.t) if t_from is None else t_from
    m = metrics.compute_metrics(series, r_x=r_x, r_y=r_y, t_from=t_from,
                                yaw_set=float(flat.get('reference.yaw', 0.0)))
    fix: dict = {}
    missing = set(info.get('missing', ()))
    if REFERENCE in missing:
        fix.update(pos_err_rms=None, pos_err_max=None, pos_err_rms_axis=None,
                   startup_sag=None)
    if missing & {drone_odom(1), drone_odom(2)}:
        fix['formation_err_x_max'] = None
    if missing & {drone_odom(3), drone_odom(4)}:
        fix['formation_err_y_max'] = None
    if missing & {drone_odom(i) for i in range(1, N_DRONES + 1)}:
        fix.update(drone_distance_min=None, drone_distance_min_settled=None)
    rows = info.get('present', {})
    groups = (('q1_est_world', ('q1_err_rms', 'dq1_err_rms')),
              ('thrust', ('thrust_min', 'thrust_max', 'torque_abs_max',
                          'torque_abs_max_settled')))
    for key, names in groups:
        ok = rows.get(key)
        if ok is None or ok.all():
            continue
        if key == 'thrust' and any(drone_cmd(i) in missing for i in range(1, N_DRONES + 1)):
            ok = np.zeros_like(ok)
        sub = None
        if ok.any():
            try:
                sub = metrics.compute_metrics(_subset(series, ok), r_x=r_x, r_y=r_y,
                                              t_from=t_from)
            except ValueError:
                sub = None
        fix.update({n: (getattr(sub, n) if sub is not None else None) for n in names})
    return dataclasses.replace(m, **fix) if fix else m
