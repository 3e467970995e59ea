"""Two independent readers agree on the reference bag, and ``fly analyze`` reads it.

rosbags (its rosbag2 reader and CDR deserializer) and the MCAP project's own libraries
(``mcap.reader.make_reader`` with ``mcap_ros2.decoder.DecoderFactory``) read every message of
every topic of ``bags/reference``; both decode with the message definitions stored in the bag
(so the test stays valid after a .msg file changes), and the decoded messages are equal field
by field, in the same order, with the same log times.
"""
import dataclasses
import math
import pathlib
import subprocess
import sys

import pytest
import yaml

from msg_utils import to_tree

ROOT = pathlib.Path(__file__).resolve().parents[1]
REFERENCE = ROOT / 'bags' / 'reference'


def _tree(msg):
    """to_tree, extended to mcap_ros2's dynamic messages (SimpleNamespace with __slots__),
    without rosbags' constants and ``__msgtype__`` (string-annotated ClassVar fields)."""
    if type(msg).__module__ == 'mcap_ros2._dynamic':
        return {n: _tree(getattr(msg, n)) for n in msg.__slots__}
    if dataclasses.is_dataclass(msg):   # rosbags: constants are 'ClassVar[...]' fields
        return {f.name: _tree(getattr(msg, f.name)) for f in dataclasses.fields(msg)
                if not str(f.type).startswith('ClassVar')}
    if isinstance(msg, (list, tuple)) and not isinstance(msg, (bytes, bytearray)):
        return [_tree(v) for v in msg]
    return to_tree(msg)


def _same(a, b, path='') -> str:
    """'' when equal (NaN equals NaN, floats bit for bit otherwise), else where they differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        if list(a) != list(b):
            return f'{path}: fields {list(a)} != {list(b)}'
        for k in a:
            d = _same(a[k], b[k], f'{path}.{k}')
            if d:
                return d
        return ''
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f'{path}: {len(a)} != {len(b)} elements'
        for i, (x, y) in enumerate(zip(a, b)):
            d = _same(x, y, f'{path}[{i}]')
            if d:
                return d
        return ''
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return ''
    return '' if a == b and type(a) is type(b) else f'{path}: {a!r} != {b!r}'


def _read_rosbags(bag: pathlib.Path) -> dict:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    out: dict = {}
    with Reader(bag) as reader:
        store = get_typestore(Stores.EMPTY)
        types = {}
        for conn in reader.connections:
            types.update(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        store.register(types)
        for conn, ts, data in reader.messages():
            out.setdefault(conn.topic, []).append(
                (ts, _tree(store.deserialize_cdr(data, conn.msgtype))))
    return out


def _read_mcap(bag: pathlib.Path) -> dict:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out: dict = {}
    for path in sorted(bag.glob('*.mcap')):
        with path.open('rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                out.setdefault(channel.topic, []).append((message.log_time, _tree(decoded)))
    return out


def test_rosbags_and_mcap_ros2_read_identical_content():
    meta = yaml.safe_load((REFERENCE / 'metadata.yaml').read_text())
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['rosbag2_bagfile_information']['topics_with_message_count']}
    a, b = _read_rosbags(REFERENCE), _read_mcap(REFERENCE)
    assert set(a) == set(b) == {t for t, n in counts.items() if n}
    for topic in sorted(a):
        assert len(a[topic]) == len(b[topic]) == counts[topic], topic
        # rosbags yields in log-time order, the MCAP reader in file order: the recorder
        # writes in arrival order, which is log-time order per topic except for equal stamps.
        ra = sorted(a[topic], key=lambda m: m[0])
        rb = sorted(b[topic], key=lambda m: m[0])
        for k, ((ta, ma), (tb, mb)) in enumerate(zip(ra, rb)):
            assert ta == tb, f'{topic}[{k}]: log time {ta} != {tb}'
            diff = _same(ma, mb, f'{topic}[{k}]')
            assert not diff, diff
    assert sum(counts.values()) > 10_000


def test_the_readers_see_the_projects_types():
    """The bag's stored definitions decode the project's messages to the fields of the
    installed payload_msgs (a sanity check on what the comparison above compares)."""
    a = _read_rosbags(REFERENCE)
    (_, cmd) = a['/drone_1/cmd'][0]
    assert {'thrust', 'torque_body', 'q_hat_world', 'dq_hat_world'} <= set(cmd)
    assert cmd['header']['frame_id'] == 'drone_1/base_link_frd'


def _run(argv, tmp_path):
    return subprocess.run(argv, capture_output=True, text=True, timeout=120, cwd=tmp_path)


@pytest.mark.ros
def test_fly_analyze_and_the_analyze_console_script_read_the_reference_bag(tmp_path):
    from payload_bringup.processes import resolve_executable
    for name, argv in (
            ('fly', [sys.executable, '-m', 'payload_bringup.fly', 'analyze']),
            ('analyze', [str(resolve_executable('payload_bringup', 'analyze'))])):
        out = tmp_path / name
        proc = _run([*argv, str(REFERENCE), '--no-figures', '--out', str(out)], tmp_path)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert 'payload position error RMS' in proc.stdout
        text = (out / 'report.md').read_text()
        assert 'read with rosbag2' in text and 'controller: tracking' in text
    proc = _run([sys.executable, '-m', 'payload_bringup.fly', 'analyze', str(tmp_path / 'no')],
                tmp_path)
    assert proc.returncode == 2 and 'no such file' in proc.stderr
