"""rosbag2 MCAP I/O with rosbags: a type store that knows this project's messages.

No rclpy here: bags are written and read with ``rosbags`` (rosbag2_py is not available as a
wheel). Project types are registered from the installed ``payload_msgs`` .msg files (found
through the ament index, as rosidl installed them), so the RIHS01 hashes match rosidl's.
"""
from __future__ import annotations

import os
import pathlib

from rosbags.typesys import get_types_from_msg, get_typestore, Stores

MSG_PACKAGE = 'payload_msgs'


def msg_dir(env: dict | None = None) -> pathlib.Path:
    """The ``share/payload_msgs/msg`` folder of the first prefix of AMENT_PREFIX_PATH."""
    env = os.environ if env is None else env
    for prefix in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        path = pathlib.Path(prefix, 'share', MSG_PACKAGE, 'msg')
        if path.is_dir():
            return path
    src = pathlib.Path(__file__).resolve().parents[2] / MSG_PACKAGE / 'msg'
    if src.is_dir():
        return src
    raise FileNotFoundError(f'no share/{MSG_PACKAGE}/msg in AMENT_PREFIX_PATH and no source tree')


def project_msg_types(directory: pathlib.Path | None = None) -> dict:
    """``{'payload_msgs/msg/Name': definition}`` parsed from the .msg files."""
    directory = msg_dir() if directory is None else directory
    types = {}
    for path in sorted(directory.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{MSG_PACKAGE}/msg/{path.stem}'))
    return types


def typestore():
    """A ROS 2 Jazzy type store with the project's types registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(project_msg_types())
    return store
