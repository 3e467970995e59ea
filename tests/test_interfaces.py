"""payload_msgs: every custom message round-trips through rclpy serialization and through
rosbags (types registered from the installed .msg files) with identical content."""
import pathlib

import numpy as np
import pytest

from msg_utils import CUSTOM_TYPES, fill, msg_class, to_tree

pytestmark = pytest.mark.ros
serialization = pytest.importorskip('rclpy.serialization')


@pytest.fixture(scope='module')
def store():
    from payload_bringup.bagio import typestore
    return typestore()


@pytest.mark.parametrize('name', CUSTOM_TYPES)
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_rclpy_round_trip(name, seed):
    cls = msg_class(name)
    msg = fill(cls(), np.random.default_rng(seed))
    back = serialization.deserialize_message(serialization.serialize_message(msg), cls)
    assert to_tree(back) == to_tree(msg)
    assert back == msg


@pytest.mark.parametrize('name', CUSTOM_TYPES)
@pytest.mark.parametrize('seed', [3, 4])
def test_rclpy_and_rosbags_agree(name, seed, store):
    cls = msg_class(name)
    msg = fill(cls(), np.random.default_rng(seed))
    typename = f'payload_msgs/msg/{name}'
    raw = serialization.serialize_message(msg)
    decoded = store.deserialize_cdr(raw, typename)
    assert to_tree(decoded) == to_tree(msg)
    # And back: rosbags' CDR (padding may differ) is read by rclpy with the same content.
    again = serialization.deserialize_message(bytes(store.serialize_cdr(decoded, typename)), cls)
    assert again == msg


def test_type_hashes_match_rosidl(store):
    """rosbags' RIHS01 hash of each type equals the one rosidl generated (json files)."""
    import json
    from payload_bringup.bagio import msg_dir
    for name in CUSTOM_TYPES:
        info = json.loads((msg_dir() / f'{name}.json').read_text())
        rosidl_hash = info['type_hashes'][0]['hash_string']
        assert store.hash_rihs01(f'payload_msgs/msg/{name}') == rosidl_hash, name


def test_every_field_is_documented():
    """Each field of each .msg file is preceded by a comment (frame and unit live there)."""
    from payload_bringup.bagio import msg_dir
    for name in CUSTOM_TYPES:
        lines = (msg_dir() / f'{name}.msg').read_text().splitlines()
        for i, line in enumerate(lines):
            if line.strip() and not line.startswith(('#', 'std_msgs/Header')):
                assert any(prev.startswith('#') for prev in lines[max(0, i - 3):i]), \
                    f'{name}.msg: field {line!r} has no comment'


def test_vendored_tf2_msgs_matches_upstream(store):
    """The workspace's tf2_msgs/TFMessage has upstream's RIHS01 hash (rosbags knows it)."""
    import json
    from ament_index_python.packages import get_package_share_directory
    info = json.loads((pathlib.Path(get_package_share_directory('tf2_msgs'))
                       / 'msg' / 'TFMessage.json').read_text())
    assert store.hash_rihs01('tf2_msgs/msg/TFMessage') == info['type_hashes'][0]['hash_string']
