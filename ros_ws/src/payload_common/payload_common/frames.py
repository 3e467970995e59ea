"""Frame names of the project and the one ENU object: ``world`` (ENU) -> ``world_ned``.

The cores work in the paper's NED frame (``world_ned``) and body FRD frames; the static TF
``world`` -> ``world_ned`` (REP-103 allows a ``_ned`` secondary frame) lets RViz and
Foxglove draw everything right. No other module converts between ENU and NED.
"""
import math

import numpy as np

WORLD_ENU = 'world'
WORLD_NED = 'world_ned'
PAYLOAD_FRD = 'payload_frd'

# R_world_worldned: the NED axes (north, east, down) expressed in ENU (east, north, up).
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
R_ENU_NED.setflags(write=False)


def drone_frame(index: int) -> str:
    """Body frame of drone ``index`` (1..4): ``drone_<i>/base_link_frd``."""
    if not 1 <= int(index) <= 4:
        raise ValueError(f'drone index must be 1..4, got {index}')
    return f'drone_{int(index)}/base_link_frd'


def quat_enu_ned() -> np.ndarray:
    """Quaternion [x, y, z, w] of ``R_ENU_NED`` (180 deg about (1, 1, 0)/sqrt(2))."""
    s = math.sqrt(0.5)
    return np.array([s, s, 0.0, 0.0])


def ned_to_enu(v_ned: np.ndarray) -> np.ndarray:
    """A vector (..., 3) in world_ned to world (ENU)."""
    return np.asarray(v_ned, dtype=float) @ R_ENU_NED.T
