"""world (ENU) -> world_ned: the static transform is the NED axes expressed in ENU."""
import numpy as np

from payload_common import frames, so3


def test_quaternion_matches_rotation():
    assert np.allclose(so3.quat_to_rot(frames.quat_enu_ned()), frames.R_ENU_NED, atol=1e-15)


def test_north_east_down_map_to_enu():
    assert np.allclose(frames.ned_to_enu([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0])  # north
    assert np.allclose(frames.ned_to_enu([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0])  # east
    assert np.allclose(frames.ned_to_enu([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0])  # down
    assert np.isclose(np.linalg.det(frames.R_ENU_NED), 1.0)


def test_drone_frames():
    assert frames.drone_frame(3) == 'drone_3/base_link_frd'
    import pytest
    with pytest.raises(ValueError):
        frames.drone_frame(5)
