"""Append ready MCAP message records to rosbags' pending chunk (private rosbags internals).

Why: ``rosbags.rosbag2.Writer.write`` costs a few microseconds per message in Python; a
60 s in-process flight has 180 k messages. The bag writer encodes every record of a block
of steps into one array; this module appends them to the chunk that rosbags' MCAP storage
is filling (``storage.chunk.bio``), in slices that close a chunk exactly where
``McapWriter.write`` would (after the record that takes the chunk beyond 1 MiB), and fills
the chunk's message index, the channel statistics and the writer's counts and time range,
so ``Writer.close`` writes the summary, the indexes and metadata.yaml as usual; the
storage's ``close_chunk`` is replaced by :func:`_close_chunk`, rosbags' own with the
message index (two uint64 per message, written one at a time: 0.2 s of a 60 s flight's
bag) encoded by numpy. The bag is byte-identical to one written with ``Writer.write`` per
message and rosbags' ``close_chunk`` (a test compares them).

What it buys: measured side by side (docs/results.md, "Bags"). Its cost: it relies on
rosbags' internals, so :meth:`ChunkAppender.for_writer` uses it only with the rosbags
version it was verified with (:data:`VERIFIED_ROSBAGS`, the version pinned in
requirements.lock; a test keeps the two equal) and an uncompressed MCAP storage with the
expected attributes; otherwise the bag writer takes the public path.
"""
from __future__ import annotations

from importlib import metadata
import struct

import numpy as np

VERIFIED_ROSBAGS = '0.11.9'
MCAP_MESSAGE_OPCODE = 0x05
# opcode u8, record length u64, channel id u16, sequence u32, log time u64, publish time u64
RECORD_HEADER = np.dtype({'names': ['op', 'length', 'channel', 'sequence', 'log_time',
                                    'publish_time'],
                          'formats': ['u1', '<u8', '<u2', '<u4', '<u8', '<u8'],
                          'offsets': [0, 1, 9, 11, 15, 23], 'itemsize': 31})
_HEADER = struct.Struct('<BQHIQQ')   # RECORD_HEADER's fields, for one record at a time
assert _HEADER.size == RECORD_HEADER.itemsize
CHUNK_LIMIT = 2 ** 20      # rosbags' McapWriter closes a chunk once it exceeds this [bytes]


def record_header(channel: int, data_size: int) -> bytes:
    """The MCAP message record header of a message of ``data_size`` bytes (times zero)."""
    return _HEADER.pack(MCAP_MESSAGE_OPCODE, RECORD_HEADER.itemsize - 9 + data_size, channel,
                        0, 0, 0)


def message_records(messages: list, t_ns: int) -> tuple:
    """MCAP message records of ``messages`` (``[(channel id, CDR bytes)]``), all logged at
    ``t_ns``, as :meth:`ChunkAppender.append` takes them: ``(stream, ends, ts, cids)``.

    The recorder's batch of one poll (payload_bringup.recorder_node): one ``struct`` call
    per record and one join, instead of rosbags' ``Writer.write`` per message (about 10
    ``BytesIO`` writes and ``int.to_bytes`` calls each). The records are the bytes that
    ``McapWriter.write`` writes (sequence 0, log time = publish time).
    """
    extra = RECORD_HEADER.itemsize - 9
    pack = _HEADER.pack
    t = int(t_ns)
    parts, sizes = [], []
    for cid, data in messages:
        parts.append(pack(MCAP_MESSAGE_OPCODE, extra + len(data), cid, 0, t, t))
        parts.append(data)
        sizes.append(RECORD_HEADER.itemsize + len(data))
    stream = np.frombuffer(b''.join(parts), dtype=np.uint8)
    n = len(sizes)
    return (stream, np.cumsum(np.asarray(sizes, dtype=np.int64)),
            np.full(n, t, dtype=np.int64),
            np.fromiter((cid for cid, _d in messages), dtype=np.int64, count=n))


def write_messages(writer, appender, messages: list, t_ns: int) -> None:
    """``messages`` (``[(rosbags connection, CDR bytes)]``) logged at ``t_ns``, in order:
    appended by ``appender`` (a :class:`ChunkAppender`), or where that is None by
    ``writer.write`` of each (rosbags' public path; the same bytes)."""
    if appender is not None:
        appender.append_messages([(conn.id, data) for conn, data in messages], t_ns)
        return
    for conn, data in messages:
        writer.write(conn, t_ns, data)


def set_times(rows: np.ndarray, t_ns: np.ndarray) -> None:
    """Set log and publish time of records ``rows`` (n, itemsize) uint8 to ``t_ns``."""
    d = RECORD_HEADER
    view = np.dtype({'names': ['log_time', 'publish_time'],
                     'formats': [d.fields['log_time'][0], d.fields['publish_time'][0]],
                     'offsets': [d.fields['log_time'][1], d.fields['publish_time'][1]],
                     'itemsize': rows.shape[1]})
    rec = rows.view(view).reshape(rows.shape[0])
    rec['log_time'] = t_ns
    rec['publish_time'] = t_ns


def _usable(writer) -> bool:
    try:
        version = metadata.version('rosbags')
    except metadata.PackageNotFoundError:
        return False
    storage = writer.storage
    chunk = getattr(storage, 'chunk', None)
    return (version == VERIFIED_ROSBAGS and type(storage).__name__ == 'McapWriter'
            and chunk is not None and hasattr(chunk, 'bio')
            and isinstance(getattr(chunk, 'msgs', None), dict)
            and hasattr(storage, 'close_chunk') and hasattr(storage, 'channel_stats')
            and str(writer.compression_mode.name) == 'NONE')


class ChunkAppender:
    """Appends records to the open rosbags ``Writer``'s pending MCAP chunk (module doc)."""

    def __init__(self, writer) -> None:
        import types
        self._writer = writer
        self._storage = writer.storage
        self._storage.close_chunk = types.MethodType(_close_chunk, self._storage)

    @classmethod
    def for_writer(cls, writer):
        """An appender for ``writer``, or None where the private path is not verified."""
        return cls(writer) if _usable(writer) else None

    def append_messages(self, messages: list, t_ns: int) -> None:
        """``messages`` (``[(channel id, CDR bytes)]``) logged at ``t_ns``, in order: the
        same bytes as ``Writer.write(connection, t_ns, data)`` of each in turn
        (:func:`message_records`)."""
        if messages:
            self.append(*message_records(messages, t_ns))

    def append_block(self, block: np.ndarray, sizes: list, t_ns: np.ndarray,
                     channels: list) -> None:
        """``block`` (m, sum sizes): per step, one record per channel, back to back."""
        m = block.shape[0]
        ends = (np.arange(m)[:, None] * block.shape[1] + np.cumsum(sizes)[None, :]).reshape(-1)
        ts = np.repeat(np.asarray(t_ns, dtype=np.int64), len(sizes))
        cids = np.tile(np.array(channels, dtype=np.int64), m)
        self.append(block.reshape(-1), ends, ts, cids)

    def append(self, stream: np.ndarray, ends: np.ndarray, ts: np.ndarray,
               cids: np.ndarray) -> None:
        """``stream`` uint8 (records back to back); per record: end offset, time, channel."""
        start_rec = 0
        start_byte = 0
        n = ends.size
        while start_rec < n:
            st = self._storage
            room = CHUNK_LIMIT - st.chunk.bio.tell()
            # rosbags closes the chunk after the first record that ends beyond the limit
            last = int(np.searchsorted(ends, start_byte + room, side='right'))
            stop = min(last + 1, n)
            self._write(stream, ends, ts, cids, start_rec, stop, start_byte)
            start_byte = int(ends[stop - 1])
            start_rec = stop
            if st.chunk.bio.tell() > CHUNK_LIMIT:
                st.close_chunk()

    def _write(self, stream, ends, ts, cids, a: int, b: int, byte0: int) -> None:
        st = self._storage
        chunk = st.chunk
        base = chunk.bio.tell()
        rec_start = np.concatenate(([byte0], ends[a:b - 1])) - byte0 + base
        chunk.bio.write(stream[byte0:int(ends[b - 1])].data)
        t = ts[a:b]
        c = cids[a:b]
        t_min, t_max = int(t.min()), int(t.max())
        chunk.message_start_time = min(chunk.message_start_time, t_min)
        chunk.message_end_time = max(chunk.message_end_time, t_max)
        st.message_start_time = min(st.message_start_time, t_min)
        st.message_end_time = max(st.message_end_time, t_max)
        self._writer.min_timestamp = min(self._writer.min_timestamp, t_min)
        self._writer.max_timestamp = max(self._writer.max_timestamp, t_max)
        _, first = np.unique(c, return_index=True)
        for cid in c[np.sort(first)].tolist():
            sel = c == cid
            count = int(sel.sum())
            chunk.msgs[cid].extend(zip(t[sel].tolist(), rec_start[sel].tolist()))
            st.channel_stats[cid] += count
            self._writer.counts[cid] += count


def _close_chunk(self) -> None:
    """rosbags 0.11.9 ``McapWriter.close_chunk`` (``self``: the storage), its message index
    records encoded with numpy: the same bytes."""
    from io import BytesIO
    from rosbags.rosbag2.storage_mcap import (PendingChunk, write_record, write_string,
                                              write_uint16, write_uint32, write_uint64)
    from collections import defaultdict
    rec = BytesIO()
    write_uint64(rec, self.chunk.message_start_time)
    write_uint64(rec, self.chunk.message_end_time)
    write_uint64(rec, self.chunk.bio.tell())
    write_uint32(rec, 0)
    compressed = self.compressor(self.chunk.bio.getvalue())
    write_string(rec, self.compression)
    write_uint64(rec, len(compressed))
    rec.write(compressed)
    chunk_start = self.bio.tell()
    write_record(self.bio, 0x06, rec)
    chunk_end = self.bio.tell()
    offsets = []
    for cid, msgs in self.chunk.msgs.items():
        offsets.append((cid, self.bio.tell()))
        rec = BytesIO()
        write_uint16(rec, cid)
        write_uint32(rec, len(msgs) * 16)
        rec.write(np.asarray(msgs, dtype='<u8').reshape(-1).tobytes())
        write_record(self.bio, 0x07, rec)
    rec = BytesIO()
    write_uint64(rec, self.chunk.message_start_time)
    write_uint64(rec, self.chunk.message_end_time)
    write_uint64(rec, chunk_start)
    write_uint64(rec, chunk_end - chunk_start)
    write_uint32(rec, len(offsets) * 10)
    for cid, offset in offsets:
        write_uint16(rec, cid)
        write_uint64(rec, offset)
    write_uint64(rec, self.bio.tell() - chunk_end)
    write_string(rec, self.compression)
    write_uint64(rec, len(compressed))
    write_uint64(rec, self.chunk.bio.tell())
    self.chunks.append(rec)
    self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
