"""Read a flight bag: every message's bytes per topic, and the fixed-layout ones decoded.

:func:`read_raw` reads a rosbag2 MCAP bag with rosbags' reader; a bag that rosbags cannot
open (a recorder killed by SIGKILL leaves an MCAP file without summary and no
metadata.yaml) is read with the ``mcap`` library's stream reader up to its last complete
chunk, and the returned info says how much was recovered.

:func:`decode_topic` decodes one topic's messages to arrays with the wire codec
(:meth:`payload_common.wire.Codec.decode_array`, vectorised) and checks the first and the
last message of each layout (size and string lengths) against rosbags' ``deserialize_cdr``
(every numeric field, in definition order), so a bag whose type differs from the codec's is
refused, not misread.
CDR that the codec does not read (big-endian) is decoded through rosbags, message by message.
"""
from __future__ import annotations

import pathlib

import numpy as np
from payload_common import wire


class BagError(ValueError):
    """The bag cannot be read or has no usable ground truth."""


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


def numbers_of(msg) -> list:
    """Every numeric value of a rosbags message object, in definition order (no strings)."""
    out = []
    for name in msg.__dataclass_fields__:
        if name == '__msgtype__':
            continue
        value = getattr(msg, name)
        if isinstance(value, str):
            continue
        if isinstance(value, np.ndarray):
            out += value.ravel().tolist()
        elif hasattr(value, '__dataclass_fields__'):
            out += numbers_of(value)
        elif isinstance(value, (list, tuple)):
            for item in value:
                out += numbers_of(item) if hasattr(item, '__dataclass_fields__') else [item]
        else:
            out.append(value)
    return out


def decoded_row(codec: wire.Codec, dec: dict, row: int) -> list:
    """Row ``row`` of :meth:`wire.Codec.decode_array` output, flattened in field order."""
    out = []
    for name in codec.numeric_fields():
        if name == 'sec':
            out += list(divmod(int(dec['t_ns'][row]), 1_000_000_000))
        elif name != 'nanosec':
            out += np.ravel(dec[name][row]).tolist()
    return out


def check_against_rosbags(store, codec: wire.Codec, data: bytes, dec: dict, row: int) -> None:
    """Raise ValueError unless row ``row`` of ``dec`` equals rosbags' reading of ``data``."""
    ref = np.asarray(numbers_of(store.deserialize_cdr(data, codec.type_name)), dtype=float)
    got = np.asarray(decoded_row(codec, dec, row), dtype=float)
    if ref.shape != got.shape or not np.array_equal(ref, got, equal_nan=True):
        raise ValueError(f'{codec.type_name}: the wire codec disagrees with rosbags')


def decode_with_rosbags(store, codec: wire.Codec, datas: list) -> dict:
    """:func:`decode_topic` through rosbags' ``deserialize_cdr`` per message (slow path).

    For CDR that the wire codec does not read (big-endian); the numbers of each message are
    split by the codec's fields (the field list equals the definition, a test checks it).
    """
    rows = np.array([numbers_of(store.deserialize_cdr(d, codec.type_name)) for d in datas],
                    dtype=np.float64).reshape(len(datas), -1)
    dtype = codec.array_dtype(tuple(1 for _ in codec.string_fields()))
    out, col = {}, 0
    for name in dtype.names:
        sub = dtype.fields[name][0]
        count = int(np.prod(sub.shape)) if sub.shape else 1
        value = rows[:, col:col + count]
        col += count
        value = value if sub.shape else value[:, 0]
        out[name] = value if sub.base.kind == 'f' else value.astype(np.int64)
    if col != rows.shape[1]:
        raise ValueError(f'{codec.type_name}: {rows.shape[1]} numbers per message, the codec '
                         f'has {col}')
    if 'sec' in out:
        out['t_ns'] = out.pop('sec') * 1_000_000_000 + out.pop('nanosec')
    return out


def decode_topic(store, codec: wire.Codec, datas: list) -> dict:
    """``{'t_ns': (n,), field: (n,) or (n, k)}`` of one topic's messages (order kept)."""
    if not datas:
        return {}
    try:
        dec = codec.decode_array(datas)
    except wire.WireError:
        return decode_with_rosbags(store, codec, datas)
    lengths = np.fromiter(map(len, datas), dtype=np.int64, count=len(datas))
    for size in np.unique(lengths).tolist():
        idx = np.flatnonzero(lengths == size)
        raw = np.frombuffer(b''.join(datas[i] for i in idx), dtype=np.uint8)
        keys = codec.string_lengths_array(raw.reshape(idx.size, size))
        _, inverse = np.unique(keys, axis=0, return_inverse=True)
        for g in np.unique(inverse):
            sel = idx[inverse.reshape(-1) == g]
            for row in {int(sel[0]), int(sel[-1])}:
                check_against_rosbags(store, codec, datas[row], dec, row)
    return dec
