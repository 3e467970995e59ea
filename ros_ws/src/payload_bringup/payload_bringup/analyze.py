"""``analyze BAG`` (and ``./fly analyze BAG``): metrics, figures and a report of a flight bag.

Reads a rosbag2 MCAP bag of the graph's contract (see :mod:`payload_bringup.bagwrite`; the
graph's recorder and ``./fly --mode inprocess`` both write it) with ``rosbags``, and builds a
:class:`payload_bringup.metrics.FlightSeries` (all world_ned):

- payload truth from ``/sim/payload/odom`` (position, ``q_world_payload``; twist in
  ``payload_frd``), drones from ``/sim/drone_<i>/odom``, reference from ``/payload/reference``;
- true link 1: ``q_1 = (p_o + R_o rho_1 - p_1) / l`` and
  ``dq_1 = (v_o + R_o (w_o x rho_1) - v_1) / l`` with ``v = R_world_child twist.linear``;
  geometry (``link.length``, ``payload.joint_offset_x/y``) and ``formation.r_x/r_y`` from
  ``/sim/params`` (the defaults of payload_common.params, with a warning, if absent);
- ``q_1`` and ``dq_1`` estimates from the diagnostics of ``/drone_1/cmd``, ``q_1`` desired from
  ``/drone_1/link_setpoint``, thrust and torque from ``/drone_<i>/cmd``.

Series are aligned by header stamp (integer ns): a step is kept when it is present in every
ground-truth topic that the bag has (payload and drone odometries, reference); other series are
NaN where a step is missing, and their metrics use the steps they have. A missing topic gives a
warning (``no /sim/drone_3/odom: formation metrics of drones 3-4 skipped``) and the rest is
computed. A bag that cannot be opened with rosbags (a recorder killed by SIGKILL leaves an
MCAP file without summary and no metadata.yaml) is read with the ``mcap`` library's stream
reader up to its last complete chunk, and the report says how much was recovered.

Decoding is vectorised (:func:`payload_bringup.bagwrite.decode`; the layout of each topic is
found from its first message and checked against rosbags' ``deserialize_cdr``). A 60 s flight
(180 k messages, 68 MB) loads in 1.2 s (150 k msg/s; rosbags' reader is 1.0 s of it); the
stream-reader fallback runs at about 140 k msg/s; the report with figures takes about 4 s.
Exit codes of :func:`main`: 0 report written, 1 no usable ground truth (or unreadable bag),
2 usage error (bad option, no such path).
"""
from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys

import numpy as np
from payload_common import geometry
from payload_common import params as pparams
from payload_common import so3

from payload_bringup import bagio, bagwrite, metrics

N_DRONES = 4
PAYLOAD_ODOM = '/sim/payload/odom'
REFERENCE = '/payload/reference'
PARAMS = '/sim/params'
STATUS = '/sim/status'
T_FROM_S = 10.0
EXIT_OK, EXIT_NO_DATA, EXIT_USAGE = 0, 1, 2


def drone_odom(i: int) -> str:
    return f'/sim/drone_{i}/odom'


def drone_cmd(i: int) -> str:
    return f'/drone_{i}/cmd'


def link_setpoint(i: int) -> str:
    return f'/drone_{i}/link_setpoint'


EXPECTED = {PAYLOAD_ODOM: bagwrite.ODOMETRY, REFERENCE: bagwrite.POSE_STAMPED}
for _i in range(1, N_DRONES + 1):
    EXPECTED[drone_odom(_i)] = bagwrite.ODOMETRY
    EXPECTED[drone_cmd(_i)] = bagwrite.DRONE_COMMAND
    EXPECTED[link_setpoint(_i)] = bagwrite.LINK_SETPOINT


class BagError(ValueError):
    """The bag cannot be read or has no usable ground truth."""


# --- reading raw messages ----------------------------------------------------------------

def _mcap_files(bag: pathlib.Path) -> list:
    if bag.is_file():
        return [bag]
    return sorted(bag.glob('*.mcap'))


def _read_rosbag2(bag: pathlib.Path) -> dict:
    """``{topic: (msgtype, [raw bytes])}`` with rosbags' rosbag2 reader."""
    from rosbags.rosbag2 import Reader
    raw: dict = {}
    with Reader(bag) as reader:
        for conn in reader.connections:
            raw.setdefault(conn.topic, (conn.msgtype, []))
        for conn, _ts, data in reader.messages():
            raw[conn.topic][1].append(bytes(data))
    return raw


def _read_mcap_stream(path: pathlib.Path) -> tuple:
    """Read an MCAP file front to back, stopping at the first incomplete record.

    Returns ``(raw, recovery)``: raw as :func:`_read_rosbag2`; recovery has ``complete``
    (the footer was reached), ``chunks`` (complete chunks read), ``messages``, ``error``.
    """
    from mcap import records as mr
    from mcap.stream_reader import breakup_chunk, StreamReader
    raw: dict = {}
    schemas: dict = {}
    channels: dict = {}
    rec = {'complete': False, 'chunks': 0, 'messages': 0, 'error': '',
           'file_size': path.stat().st_size}

    def handle(r) -> None:
        if isinstance(r, mr.Schema):
            schemas[r.id] = r.name
        elif isinstance(r, mr.Channel):
            channels[r.id] = (r.topic, schemas.get(r.schema_id, ''))
            raw.setdefault(r.topic, (schemas.get(r.schema_id, ''), []))
        elif isinstance(r, mr.Message) and r.channel_id in channels:
            raw[channels[r.channel_id][0]][1].append(bytes(r.data))
            rec['messages'] += 1

    with path.open('rb') as f:
        reader = StreamReader(f, emit_chunks=True)
        try:
            for r in reader.records:
                if isinstance(r, mr.Chunk):
                    for inner in breakup_chunk(r):
                        handle(inner)
                    rec['chunks'] += 1
                else:
                    handle(r)
                if isinstance(r, mr.Footer):
                    rec['complete'] = True
        except Exception as exc:  # noqa: BLE001 - any decoding error ends the recovery
            rec['error'] = f'{type(exc).__name__}: {exc}' if str(exc) else type(exc).__name__
    return raw, rec


def read_raw(bag) -> tuple:
    """``(raw, reader_info)``: every message's bytes per topic, and how they were read."""
    bag = pathlib.Path(bag)
    if not bag.exists():
        raise BagError(f'{bag}: no such file or folder')
    files = _mcap_files(bag)
    if bag.is_dir() and (bag / 'metadata.yaml').is_file():
        try:
            return _read_rosbag2(bag), {'reader': 'rosbag2', 'files': [str(f) for f in files]}
        except Exception as exc:  # noqa: BLE001 - fall back to the stream reader below
            first_error = f'rosbags could not read the bag ({type(exc).__name__}: {exc})'
    else:
        first_error = 'no metadata.yaml' if bag.is_dir() else ''
    if not files:
        raise BagError(f'{bag}: not a rosbag2 MCAP bag (no metadata.yaml and no .mcap file)')
    raw: dict = {}
    recs = []
    for path in files:
        part, rec = _read_mcap_stream(path)
        rec['file'] = str(path)
        recs.append(rec)
        for topic, (msgtype, datas) in part.items():
            raw.setdefault(topic, (msgtype, []))[1].extend(datas)
    if not any(r['messages'] for r in recs) and all(r['error'] for r in recs):
        raise BagError(f'{bag}: no readable MCAP data ({recs[0]["error"]})')
    return raw, {'reader': 'mcap-stream', 'files': [str(f) for f in files],
                 'first_error': first_error, 'recovery': recs}


# --- decoding -----------------------------------------------------------------------------

def _decode_slow(store, spec, datas: list) -> dict:
    msgs = [store.deserialize_cdr(d, spec.msgtype) for d in datas]
    sec, nsec = spec.stamp
    out = {'t_ns': np.array([int(bagwrite._get(m, sec)) * bagwrite.NS_PER_S
                             + int(bagwrite._get(m, nsec)) for m in msgs], dtype=np.int64)}
    for name, paths in spec.floats.items():
        cols = np.array([[float(bagwrite._get(m, p)) for p in paths] for m in msgs],
                        dtype=np.float64).reshape(len(msgs), len(paths))
        out[name] = cols[:, 0] if len(paths) == 1 else cols
    for name, (path, _dt) in spec.uints.items():
        out[name] = np.array([int(bagwrite._get(m, path)) for m in msgs], dtype=np.int64)
    return out


def _check_against_rosbags(store, spec, data: bytes, decoded: dict, row: int) -> None:
    ref = _decode_slow(store, spec, [data])
    for name, value in ref.items():
        if not np.array_equal(np.asarray(decoded[name][row]), value[0], equal_nan=True):
            raise ValueError(f'{spec.msgtype}: fast decoding of {name} disagrees with rosbags')


def decode_topic(store, spec, datas: list) -> dict:
    """Decode CDR messages of one topic to arrays (message order kept); see module doc."""
    n = len(datas)
    if n == 0:
        return {}
    try:
        return _decode_fast(store, spec, datas)
    except (ValueError, IndexError, KeyError, TypeError):
        return _decode_slow(store, spec, datas)


def _decode_fast(store, spec, datas: list) -> dict:
    n = len(datas)
    lengths = np.fromiter(map(len, datas), dtype=np.int64, count=n)
    out: dict = {}
    for size in np.unique(lengths):
        idx = np.flatnonzero(lengths == size)
        raw = np.frombuffer(b''.join(datas[i] for i in idx), dtype=np.uint8)
        raw = raw.reshape(idx.size, int(size))
        if np.any(raw[:, 1] != 1):      # encapsulation CDR_LE is 00 01 00 00
            raise ValueError('not little-endian CDR')
        keys = bagwrite.layout_key(raw, spec)
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        for g in range(uniq.shape[0]):
            sel = np.flatnonzero(inverse.reshape(-1) == g)
            first, last = int(idx[sel[0]]), int(idx[sel[-1]])
            proto = store.deserialize_cdr(datas[first], spec.msgtype)
            lay = bagwrite.find_layout(store, spec, proto)
            if lay.size != size:
                raise ValueError('layout size mismatch')
            dec = bagwrite.decode(lay, raw[sel])
            _check_against_rosbags(store, spec, datas[last], dec, sel.size - 1)
            _check_against_rosbags(store, spec, datas[first], dec, 0)
            for name, value in dec.items():
                if name not in out:
                    out[name] = np.empty((n, *value.shape[1:]), dtype=value.dtype)
                out[name][idx[sel]] = value
    return out


# --- series -------------------------------------------------------------------------------

def parse_params(text: str) -> dict:
    """Resolved parameters from the /sim/params YAML (a ``/**`` ROS 2 parameter file)."""
    values = pparams.parse_param_text(text, None, '/sim/params')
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


def _rot(quat: np.ndarray) -> np.ndarray:
    return so3.quat_to_rot(quat)


def load_series(bag) -> tuple:
    """Read ``bag`` and return ``(FlightSeries, info)``.

    ``info``: ``bag``, ``reader`` ('rosbag2' or 'mcap-stream'), ``recovery`` (for a stream
    read), ``params`` (resolved), ``params_from_bag``, ``topics`` ({topic: messages}),
    ``n_steps``, ``missing`` (topics), ``present`` ({series: (N,) bool mask of the steps
    it has}) and ``rows_present`` (their counts),
    ``status`` (last /sim/status as a dict, if any) and ``warnings`` (list of str).

    Raises
    ------
    BagError
        If the bag cannot be read or has no payload ground truth (/sim/payload/odom).
    """
    bag = pathlib.Path(bag)
    raw, rinfo = read_raw(bag)
    warnings: list = []
    info = {'bag': str(bag), **rinfo, 'warnings': warnings,
            'topics': {t: len(d) for t, (_m, d) in raw.items()}}
    truncated = [r for r in rinfo.get('recovery', ()) if not r['complete']]
    store = bagio.typestore()

    flat = pparams.defaults()
    info['params_from_bag'] = False
    if raw.get(PARAMS, ('', []))[1]:
        try:
            msg = store.deserialize_cdr(raw[PARAMS][1][0], 'std_msgs/msg/String')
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
            st = store.deserialize_cdr(raw[STATUS][1][-1], 'payload_msgs/msg/SimStatus')
            info['status'] = {'step': int(st.step), 'finished': bool(st.finished),
                              'reason': st.reason, 'command_timeouts': int(st.command_timeouts),
                              'rejected_messages': int(st.rejected_messages)}
        except Exception as exc:  # noqa: BLE001
            warnings.append(f'{STATUS} unreadable: {type(exc).__name__}: {exc}')

    dec: dict = {}
    missing = []
    for topic, spec in EXPECTED.items():
        msgtype, datas = raw.get(topic, ('', []))
        if not datas:
            missing.append(topic)
            continue
        if msgtype != spec.msgtype:
            warnings.append(f'{topic} has type {msgtype}, expected {spec.msgtype}: ignored')
            missing.append(topic)
            continue
        try:
            dec[topic] = _unique_stamps(topic, decode_topic(store, spec, datas), warnings)
        except Exception as exc:  # noqa: BLE001 - one bad topic must not stop the report
            warnings.append(f'{topic}: cannot decode ({type(exc).__name__}: {exc}): ignored')
            missing.append(topic)
    info['missing'] = missing
    if PAYLOAD_ODOM not in dec:
        note = (f'; truncated bag, {sum(r["messages"] for r in truncated)} messages '
                'recovered' if truncated else '')
        raise BagError(f'{bag}: no {PAYLOAD_ODOM} messages: no payload ground truth to '
                       f'analyse (topics: {", ".join(sorted(raw)) or "none"}{note})')

    truth = [PAYLOAD_ODOM, REFERENCE] + [drone_odom(i) for i in range(1, N_DRONES + 1)]
    truth = [t for t in truth if t in dec]
    t_common = dec[PAYLOAD_ODOM]['t_ns']
    for topic in truth[1:]:
        t_common = np.intersect1d(t_common, dec[topic]['t_ns'], assume_unique=True)
    if t_common.size == 0:
        raise BagError(f'{bag}: no step is present in all of {", ".join(truth)}')
    for rec in truncated:
        warnings.append(
            f'truncated bag ({rinfo["first_error"] or "no MCAP summary"}): recovered '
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
    rot_o = _rot(quat)
    vel_o = np.einsum('nij,nj->ni', rot_o, get(PAYLOAD_ODOM, 'linear')[0])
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
    for i in range(1, N_DRONES + 1):
        if link_setpoint(i) in dec:
            info['scene']['q_des'][:, i - 1], _ = get(link_setpoint(i), 'q_des')
        topic = drone_odom(i)
        if topic in dec:
            drones[:, i - 1], _ = get(topic, 'position')
            q_d, _ = get(topic, 'orientation')
            info['scene']['drone_quat'][:, i - 1] = q_d
            drone_vel[:, i - 1] = np.einsum('nij,nj->ni', _rot(q_d), get(topic, 'linear')[0])
    for pair, axis in (((1, 2), 'x'), ((3, 4), 'y')):
        gone = [i for i in pair if drone_odom(i) not in dec]
        if gone:
            warnings.append(f'no {", ".join(drone_odom(i) for i in gone)}: formation metrics '
                            f'of drones {pair[0]}-{pair[1]} ({axis}_B) skipped')

    data = {'t': t_common * 1e-9, 'pos_world': pos, 'att_payload': quat,
            'pos_ref_world': ref, 'pos_drone_world': drones}
    rows = {}
    if drone_odom(1) in dec:
        length = float(flat['link.length'])
        rho1 = geometry.joint_offset(flat['payload.joint_offset_x'],
                                     flat['payload.joint_offset_y'], 1)
        data['q1_world'] = geometry.link_directions(pos, rot_o, rho1, length, drones[:, 0])
        data['dq1_world'] = geometry.link_rates(vel_o, rot_o, omega_o, rho1, length,
                                                drone_vel[:, 0])
    else:
        warnings.append(f'no {drone_odom(1)}: true q_1, dq_1 and the KF metrics skipped')
    cmd1 = drone_cmd(1)
    if cmd1 in dec:
        data['q1_est_world'], rows['q1_est_world'] = get(cmd1, 'q_hat')
        data['dq1_est_world'], rows['dq1_est_world'] = get(cmd1, 'dq_hat')
    else:
        warnings.append(f'no {cmd1}: KF estimates of q_1, dq_1 skipped')
    if link_setpoint(1) in dec:
        data['q1_des_world'], rows['q1_des_world'] = get(link_setpoint(1), 'q_des')
    else:
        warnings.append(f'no {link_setpoint(1)}: desired q_1 not shown')
    cmds = [drone_cmd(i) for i in range(1, N_DRONES + 1)]
    if any(c in dec for c in cmds):
        thrust = np.full((t_common.size, N_DRONES), np.nan)
        torque = np.full((t_common.size, N_DRONES, 3), np.nan)
        present = np.ones(t_common.size, dtype=bool)
        for i, c in enumerate(cmds):
            thrust[:, i], ok = get(c, 'thrust')
            torque[:, i], _ = get(c, 'torque')
            present &= ok
        data['thrust'], data['torque_body'] = thrust, torque
        rows['thrust'] = rows['torque_body'] = present
        gone = [c for c in cmds if c not in dec]
        if gone:
            warnings.append(f'no {", ".join(gone)}: thrust and torque metrics skipped '
                            '(figures show the other drones)')
    else:
        warnings.append('no /drone_<i>/cmd: thrust and torque skipped')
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
    m = metrics.compute_metrics(series, r_x=r_x, r_y=r_y, t_from=t_from)
    fix: dict = {}
    missing = set(info.get('missing', ()))
    if REFERENCE in missing:
        fix.update(pos_err_rms=None, pos_err_max=None, pos_err_rms_axis=None)
    if missing & {drone_odom(1), drone_odom(2)}:
        fix['formation_err_x_max'] = None
    if missing & {drone_odom(3), drone_odom(4)}:
        fix['formation_err_y_max'] = None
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


# --- report -------------------------------------------------------------------------------

def report_dir(bag) -> pathlib.Path:
    """``<bag>_report`` beside the bag folder (or beside the .mcap file, without suffix)."""
    bag = pathlib.Path(bag)
    base = bag.with_suffix('') if bag.is_file() else bag
    return base.parent / f'{base.name}_report'


def _fmt_list(value) -> str:
    if isinstance(value, (list, tuple)):
        return ', '.join(f'{float(v):g}' for v in value)
    return f'{value:g}' if isinstance(value, float) else str(value)


def _summary_lines(series, info: dict, t_from: float) -> list:
    flat = info['params']
    src = '/sim/params' if info['params_from_bag'] else 'defaults (no /sim/params)'
    t = series.t
    lines = [
        f'- bag: `{info["bag"]}` (read with {info["reader"]})',
        f'- parameters from: {src}',
        f'- controller: {flat.get("controller")}, seed: {flat.get("seed")}, '
        f'rate: {_fmt_list(flat.get("rate_hz"))} Hz',
        f'- duration: {t[-1] - t[0]:.3f} s recorded (t = {t[0]:.3f} .. {t[-1]:.3f} s, '
        f'{t.size} steps); planned duration_s = {_fmt_list(flat.get("duration_s"))} s',
        f'- masses: payload {_fmt_list(flat.get("payload.mass"))} kg, drones '
        f'{_fmt_list(flat.get("drones.mass"))} kg',
        f'- geometry: link length {_fmt_list(flat.get("link.length"))} m, joint offsets '
        f'd1 = {_fmt_list(flat.get("payload.joint_offset_x"))} m, '
        f'd2 = {_fmt_list(flat.get("payload.joint_offset_y"))} m; formation targets '
        f'r_x = {_fmt_list(flat.get("formation.r_x"))} m, '
        f'r_y = {_fmt_list(flat.get("formation.r_y"))} m',
        f'- settled window: t >= {t_from:g} s ({T_FROM_S:g} s, or half the flight if that '
        'is shorter)',
    ]
    st = info.get('status')
    if st:
        lines.append(f'- simulator status (last /sim/status): step {st["step"]}, finished '
                     f'{st["finished"]}, reason "{st["reason"]}", command timeouts '
                     f'{st["command_timeouts"]}, rejected messages {st["rejected_messages"]}')
    return lines


def write_markdown(path: pathlib.Path, series, info: dict, m, t_from: float,
                   figures: list) -> pathlib.Path:
    name = pathlib.Path(info['bag']).name
    lines = [f'# Flight report: {name}', '', *_summary_lines(series, info, t_from), '']
    shown = [p for p in figures if p.name in ('flight.gif', 'overview3d.png')]
    if shown:   # payload_bringup.animation: the flight in 3D
        lines += ['## The flight in 3D', '']
        lines += [f'![{p.stem}]({p.name})' for p in shown] + ['']
    lines += ['## Metrics', '', metrics.format_markdown(m).rstrip('\n'), '', '## Figures', '']
    lines += [f'- [{p.name}]({p.name})' for p in figures] or ['- none']
    lines += ['', '## Warnings', '']
    lines += [f'- {w}' for w in info['warnings']] or ['- none']
    path.write_text('\n'.join(lines) + '\n')
    return path


def _err(text: str) -> None:
    print(f'analyze: {text}', file=sys.stderr)


def report(bag, figures: bool = True, out_dir=None):
    """Print the metrics of ``bag``, write figures and ``report.md``; return the metrics.

    Output goes to ``out_dir`` (default :func:`report_dir`). Returns None (after a message on
    stderr) when the bag has no usable ground truth. Never raises for a bad bag.
    """
    try:
        series, info = load_series(bag)
    except (BagError, OSError) as exc:
        _err(f'error: {exc}')
        return None
    t_from = settled_from(series.t)
    try:
        m = flight_metrics(series, info, t_from)
    except ValueError as exc:
        _err(f'error: cannot compute metrics: {exc}')
        return None
    for w in info['warnings']:
        _err(f'warning: {w}')
    print(f'analyze: {bag}: {series.t.size} steps, t = {series.t[0]:.3f} .. '
          f'{series.t[-1]:.3f} s; settled window t >= {t_from:g} s')
    print(metrics.format_table(m), end='')
    out = pathlib.Path(out_dir) if out_dir is not None else report_dir(bag)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _err(f'error: cannot create {out}: {exc}')
        return m
    written = []
    if figures:
        flat = info['params']
        try:
            written = plots_write(series, out, float(flat['formation.r_x']),
                                  float(flat['formation.r_y']))
        except Exception as exc:  # noqa: BLE001 - a plotting failure must not lose the report
            info['warnings'].append(f'figures failed: {type(exc).__name__}: {exc}')
            _err(f'warning: figures failed: {type(exc).__name__}: {exc}')
        try:
            from payload_bringup import animation
            written += animation.write_all(series, info, out)
        except Exception as exc:  # noqa: BLE001 - the same for the 3D figures
            info['warnings'].append(f'3D figures failed: {type(exc).__name__}: {exc}')
            _err(f'warning: 3D figures failed: {type(exc).__name__}: {exc}')
    path = write_markdown(out / 'report.md', series, info, m, t_from, written)
    _append_radio(path, bag)
    print(f'analyze: report {path}' + (f', {len(written)} figures' if written else ''))
    return m


def _append_radio(path: pathlib.Path, bag) -> None:
    """The radio section (``<bag>_run/radio.json`` of ``./fly --hosts netns``), if any."""
    radio = pathlib.Path(str(bag) + '_run') / 'radio.json'
    if radio.is_file():
        import json
        from payload_bringup import faults
        with open(path, 'a') as f:
            f.write('\n' + '\n'.join(faults.report_lines(json.loads(radio.read_text()))))


def plots_write(series, out_dir, r_x: float, r_y: float) -> list:
    """:func:`payload_bringup.plots.write_figures` (imported late: matplotlib is slow)."""
    from payload_bringup import plots
    return plots.write_figures(series, out_dir, r_x=r_x, r_y=r_y)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='analyze', description='Metrics, figures (Figs. 4-10) and a markdown report of a '
        'flight bag (rosbag2 MCAP of the graph contract, also truncated ones).')
    parser.add_argument('bag', help='rosbag2 folder (or its .mcap file)')
    parser.add_argument('--out', default=None, metavar='DIR',
                        help='output folder (default: <bag>_report beside the bag)')
    parser.add_argument('--no-figures', action='store_true', help='skip the PNG figures')
    return parser


def main(argv=None) -> int:
    """CLI entry point; returns the exit code (0 ok, 1 no usable data, 2 usage)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:   # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0)
    if not pathlib.Path(args.bag).exists():
        _err(f'error: {args.bag}: no such file or folder')
        return EXIT_USAGE
    m = report(args.bag, figures=not args.no_figures, out_dir=args.out)
    return EXIT_OK if m is not None else EXIT_NO_DATA


if __name__ == '__main__':
    sys.exit(main())
