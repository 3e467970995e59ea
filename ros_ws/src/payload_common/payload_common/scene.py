"""The flight as a viewer sees it: TF frames and scene markers as plain data (pure, no ROS).

Both the graph (simulator and controller nodes) and ``./fly --mode inprocess`` (the bag
writer) build ``/tf`` and ``/viz/scene`` with these functions, so every bag has the same
scene; :mod:`payload_common.scene_cdr` encodes it. Everything is in ``world_ned`` [m];
quaternions are [x, y, z, w].

A whole flight's scenes at once (the in-process bag writer): :func:`actual_marker_rows`,
:func:`desired_marker_rows`, :func:`truth_transform_rows` and :func:`reference_windows`,
the same values bit for bit as the per-step functions the nodes call (``tests/test_scene.py``).

Rate: every ``viz.period_steps`` control steps (10: 20 Hz of sim time at 200 Hz), stamped
with the sim time of the state drawn (step k, ``k % period == 0``).

``/tf`` (the simulator, ground truth): ``world_ned`` -> ``payload_frd`` and ``world_ned`` ->
``drone_<i>/base_link_frd`` (translation = the child's origin, rotation = its orientation).

``/viz/scene`` (visualization_msgs/MarkerArray) comes in two parts, each published by the
node that knows it (one topic, disjoint marker namespaces; each message is complete in
itself, so a viewer that jumps into a bag draws it at once):

- actual (the simulator, ground truth; :func:`actual_markers`): the payload as the uniform
  box of its mass and inertia (:func:`payload_box_size`), its four joints (rigid arms from
  its centre), the four links joint -> drone, each drone (body, two arms, four rotor discs
  of ``viz.rotor_radius`` where the rotor model puts them, ``actuators.arm_length`` in
  ``actuators.layout``, in its body FRD frame), and the payload's trail over the last
  ``viz.trail_s``;
- desired (the controller; :func:`desired_markers`): each desired link direction ``q_i^d``
  drawn from the joint where the controller measures it (payload state) to where the drone
  should be, ``joint - l q_i^d``; the reference position and the reference path over
  ``[t - viz.trail_s, t + viz.trail_s]`` (:func:`reference_window`, :class:`ReferenceWindow`).

Colours separate actual (blue payload and trail, dark links, one colour per drone) from
desired (orange, half transparent). Sizes come from the parameters (box from
``payload.mass`` and ``payload.inertia_diag``, joints from ``payload.joint_offset_x/_y``
(:func:`payload_common.geometry.joint_offsets`), links ``link.length``, rotors
``actuators.*``, discs and lines ``viz.*``), never from constants.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from payload_common import frames, geometry, rotors, so3, validate

N_DRONES = 4
# visualization_msgs/Marker types used here
CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST, SPHERE_LIST = 1, 2, 3, 4, 5, 7

ACTUAL_PAYLOAD = (0.20, 0.45, 0.90, 0.65)
ACTUAL_TRAIL = (0.20, 0.45, 0.90, 1.00)
ACTUAL_LINK = (0.10, 0.10, 0.10, 1.00)
ACTUAL_JOINT = (0.10, 0.10, 0.10, 1.00)
ROTOR = (0.35, 0.35, 0.35, 0.60)
DESIRED = (1.00, 0.50, 0.00, 0.60)
DESIRED_PATH = (1.00, 0.50, 0.00, 0.90)
# One colour per drone (matplotlib's tab10 C0..C3), so that drone i is found at a glance.
DRONE_COLOURS = ((0.12, 0.47, 0.71, 1.0), (1.00, 0.50, 0.05, 1.0), (0.17, 0.63, 0.17, 1.0),
                 (0.84, 0.15, 0.16, 1.0))
MIN_BOX_FRACTION = 0.01   # a box edge no smaller than this fraction of the largest one


@dataclass(frozen=True)
class Transform:
    """One TF transform: ``child`` in ``parent`` (translation [m], rotation [x, y, z, w])."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class Marker:
    """One visualization_msgs/Marker (action ADD, lifetime 0, frame ``world_ned``).

    ``points`` (n, 3) is used by the line and list types; ``position`` and
    ``orientation`` by the shapes (CUBE, SPHERE, CYLINDER); ``scale`` as in the message
    (line width in ``scale[0]`` for lines).
    """

    ns: str
    id: int
    type: int
    scale: tuple
    color: tuple
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    frame_id: str = frames.WORLD_NED


@dataclass(frozen=True, eq=False)
class MarkerRows:
    """One marker of ``m`` successive scenes (:func:`actual_marker_rows`,
    :func:`desired_marker_rows`; :func:`payload_common.scene_cdr.encode_marker_arrays`):
    the constant fields of :class:`Marker` and, per scene, ``position`` (m, 3),
    ``orientation`` (m, 4) and ``points`` (m, n, 3), or a list of m (n_j, 3) arrays where
    their count changes. A (3,) position, a (4,) orientation or (n, 3) points are the same
    in every scene. :meth:`row` is the marker of one scene."""

    ns: str
    id: int
    type: int
    scale: tuple
    color: tuple
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    points: object = field(default_factory=lambda: np.zeros((0, 3)))
    frame_id: str = frames.WORLD_NED

    def row(self, j: int) -> Marker:
        """The :class:`Marker` of scene ``j``."""
        pts = self.points
        pts = pts[j] if isinstance(pts, list) or pts.ndim == 3 else pts
        pos = self.position[j] if self.position.ndim == 2 else self.position
        quat = self.orientation[j] if self.orientation.ndim == 2 else self.orientation
        return Marker(self.ns, self.id, self.type, self.scale, self.color, position=pos,
                      orientation=quat, points=pts, frame_id=self.frame_id)


@dataclass(frozen=True, eq=False)
class SceneConfig:
    """Geometry and sizes of the scene (from parameters, :meth:`from_params`).

    Attributes
    ----------
    joint_offsets_payload : (4, 3) array
        ``rho_i`` in payload_frd [m].
    link_length : float
        ``l`` [m].
    payload_size : (3,) array
        Edges of the payload box along payload_frd x, y, z [m].
    rotor_offsets_body : (4, 3) array or None
        Rotor centres in a drone's body FRD frame [m] (:func:`payload_common.rotors.
        rotor_offsets`); None where the rotors are not known (the controller's role).
    rotor_radius, line_width : float
        [m].
    period_steps : int
        Publish every this many control steps.
    trail_s : float
        Length of the payload trail and half width of the reference window [s].
    """

    joint_offsets_payload: np.ndarray
    link_length: float
    payload_size: np.ndarray
    rotor_offsets_body: np.ndarray | None
    rotor_radius: float
    line_width: float
    period_steps: int
    trail_s: float

    @classmethod
    def from_params(cls, flat: dict) -> 'SceneConfig':
        """From resolved parameters (roles ``sim`` or ``controller``; the rotors only
        where ``actuators.layout`` and ``actuators.arm_length`` are known)."""
        rho = geometry.joint_offsets(flat['payload.joint_offset_x'],
                                     flat['payload.joint_offset_y'])
        size = payload_box_size(flat['payload.mass'], flat['payload.inertia_diag'])
        rotor = None
        if 'actuators.layout' in flat and 'actuators.arm_length' in flat:
            rotor = rotors.rotor_offsets(flat['actuators.layout'], flat['actuators.arm_length'])
        return cls(joint_offsets_payload=rho, link_length=float(flat['link.length']),
                   payload_size=size, rotor_offsets_body=rotor,
                   rotor_radius=float(flat['viz.rotor_radius']),
                   line_width=float(flat['viz.line_width']),
                   period_steps=int(flat['viz.period_steps']),
                   trail_s=float(flat['viz.trail_s']))

    def is_scene_step(self, k: int) -> bool:
        """True at the steps that are drawn (``k % period_steps == 0``)."""
        return k % self.period_steps == 0

    def window_samples(self, dt_ns: int) -> int:
        """Samples of the trail behind the payload (the current one included)."""
        period_s = self.period_steps * dt_ns * 1e-9
        return 1 + int(math.floor(self.trail_s / period_s + 1e-9))


def payload_box_size(mass: float, inertia_diag) -> np.ndarray:
    """Edges (a, b, c) [m] of the uniform box with this mass [kg] and principal inertia
    [kg m^2]: ``J_xx = m (b^2 + c^2) / 12`` and so on, so ``a^2 = 6 (J_yy + J_zz - J_xx) / m``.

    An inertia that no box has (one moment larger than the sum of the others) gives edges
    clipped to ``MIN_BOX_FRACTION`` of the largest one: a drawing, not a physics check.
    """
    m = validate.positive('payload.mass [kg]', mass)
    j = validate.finite_array('payload.inertia_diag [kg m^2]', inertia_diag, (3,),
                              positive=True)
    sq = 6.0 * (j.sum() - 2.0 * j) / m
    edges = np.sqrt(np.clip(sq, 0.0, None))
    return np.maximum(edges, MIN_BOX_FRACTION * max(edges.max(), math.sqrt(6.0 * j.max() / m)))


def joints_world(cfg: SceneConfig, pos_world, R_world_payload) -> np.ndarray:
    """Joint positions ``p_o + R_o rho_i`` (4, 3) [m]."""
    return np.asarray(pos_world, dtype=float) + geometry.joint_positions_rel(
        R_world_payload, cfg.joint_offsets_payload)


def truth_transforms(pos_world, quat_world_payload, drone_pos_world,
                     drone_quat_world) -> list:
    """The five moving frames of ``/tf`` (module doc), from ground truth."""
    out = [Transform(frames.WORLD_NED, frames.PAYLOAD_FRD, np.asarray(pos_world, dtype=float),
                     np.asarray(quat_world_payload, dtype=float))]
    for i in range(N_DRONES):
        out.append(Transform(frames.WORLD_NED, frames.drone_frame(i + 1),
                             np.asarray(drone_pos_world[i], dtype=float),
                             np.asarray(drone_quat_world[i], dtype=float)))
    return out


def truth_transform_rows(pos_world, quat_world_payload, drone_pos_world,
                         drone_quat_world) -> tuple:
    """:func:`truth_transforms` of ``m`` scenes (shapes as :func:`actual_marker_rows`):
    ``(frame pairs, translations (m, 5, 3), rotations (m, 5, 4))``, the same frames and
    values (for :func:`payload_common.scene_cdr.encode_tf_messages`)."""
    pos = np.asarray(pos_world, dtype=float).reshape(-1, 1, 3)
    m = pos.shape[0]
    pairs = [(frames.WORLD_NED, frames.PAYLOAD_FRD)] + [
        (frames.WORLD_NED, frames.drone_frame(i + 1)) for i in range(N_DRONES)]
    translations = np.concatenate(
        [pos, np.asarray(drone_pos_world, dtype=float).reshape(m, N_DRONES, 3)], axis=1)
    rotations = np.concatenate(
        [np.asarray(quat_world_payload, dtype=float).reshape(m, 1, 4),
         np.asarray(drone_quat_world, dtype=float).reshape(m, N_DRONES, 4)], axis=1)
    return pairs, translations, rotations


def _segments(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """LINE_LIST points: start_0, end_0, start_1, end_1, ..."""
    return np.stack([starts, ends], axis=1).reshape(-1, 3)


def actual_markers(cfg: SceneConfig, pos_world, quat_world_payload, drone_pos_world,
                   drone_quat_world, trail_world) -> list:
    """The ground-truth part of the scene (module doc), all in world_ned.

    ``trail_world`` (n, 3): past payload positions, oldest first (the current one last).
    """
    pos = np.asarray(pos_world, dtype=float)
    quat = np.asarray(quat_world_payload, dtype=float)
    r_o = so3.quat_to_rot(quat)
    joints = joints_world(cfg, pos, r_o)
    drones = np.asarray(drone_pos_world, dtype=float).reshape(N_DRONES, 3)
    w = cfg.line_width
    out = [
        Marker('payload', 0, CUBE, tuple(float(s) for s in cfg.payload_size), ACTUAL_PAYLOAD,
               position=pos, orientation=quat),
        Marker('payload_joints', 0, SPHERE_LIST, (3 * w, 3 * w, 3 * w), ACTUAL_JOINT,
               points=joints),
        Marker('payload_arms', 0, LINE_LIST, (w, 0.0, 0.0), ACTUAL_LINK,
               points=_segments(np.repeat(pos[None], N_DRONES, axis=0), joints)),
        Marker('links', 0, LINE_LIST, (w, 0.0, 0.0), ACTUAL_LINK,
               points=_segments(joints, drones)),
    ]
    if cfg.rotor_offsets_body is None:
        raise ValueError('scene: the rotor layout (actuators.layout, actuators.arm_length) '
                         'is needed to draw the drones')
    offsets = cfg.rotor_offsets_body
    a = float(np.linalg.norm(offsets[0]))
    arms = []
    for i in range(N_DRONES):
        q_i = np.asarray(drone_quat_world[i], dtype=float)
        r_i = so3.quat_to_rot(q_i)
        centres = drones[i] + offsets @ r_i.T
        arms.append(_segments(centres[[0, 2]], centres[[1, 3]]))
        out.append(Marker('drones', i + 1, CUBE, (0.5 * a, 0.5 * a, 0.25 * a),
                          DRONE_COLOURS[i], position=drones[i], orientation=q_i))
        for j in range(4):
            out.append(Marker('rotors', 4 * i + j + 1, CYLINDER,
                              (2.0 * cfg.rotor_radius, 2.0 * cfg.rotor_radius, w),
                              ROTOR, position=centres[j], orientation=q_i))
    out.append(Marker('drone_arms', 0, LINE_LIST, (w, 0.0, 0.0), ACTUAL_LINK,
                      points=np.concatenate(arms)))
    trail = np.asarray(trail_world, dtype=float).reshape(-1, 3)
    out.append(Marker('payload_trail', 0, LINE_STRIP, (w, 0.0, 0.0), ACTUAL_TRAIL,
                      points=trail))
    return out


def _segments_rows(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """:func:`_segments` of each scene: (m, k, 3) starts and ends -> (m, 2 k, 3)."""
    m = starts.shape[0]
    return np.stack([starts, ends], axis=2).reshape(m, -1, 3)


def actual_marker_rows(cfg: SceneConfig, pos_world, quat_world_payload, drone_pos_world,
                       drone_quat_world, trails) -> list:
    """:func:`actual_markers` of ``m`` scenes at once, as :class:`MarkerRows` in the same
    order: ``pos_world`` (m, 3), ``quat_world_payload`` (m, 4), ``drone_pos_world`` (m, 4,
    3), ``drone_quat_world`` (m, 4, 4), ``trails`` a list of m trails. The same values bit
    for bit (the per-pose operations of :func:`payload_common.so3.quat_to_rot_many` and
    :func:`payload_common.geometry.joint_positions_rel_poses`; ``tests/test_scene.py``)."""
    pos = np.asarray(pos_world, dtype=float).reshape(-1, 3)
    m = pos.shape[0]
    quat = np.asarray(quat_world_payload, dtype=float).reshape(m, 4)
    joints = pos[:, None, :] + geometry.joint_positions_rel_poses(
        so3.quat_to_rot_many(quat), cfg.joint_offsets_payload)
    drones = np.asarray(drone_pos_world, dtype=float).reshape(m, N_DRONES, 3)
    q_d = np.asarray(drone_quat_world, dtype=float).reshape(m, N_DRONES, 4)
    w = cfg.line_width
    out = [
        MarkerRows('payload', 0, CUBE, tuple(float(s) for s in cfg.payload_size),
                   ACTUAL_PAYLOAD, position=pos, orientation=quat),
        MarkerRows('payload_joints', 0, SPHERE_LIST, (3 * w, 3 * w, 3 * w), ACTUAL_JOINT,
                   points=joints),
        MarkerRows('payload_arms', 0, LINE_LIST, (w, 0.0, 0.0), ACTUAL_LINK,
                   points=_segments_rows(np.repeat(pos[:, None, :], N_DRONES, axis=1),
                                         joints)),
        MarkerRows('links', 0, LINE_LIST, (w, 0.0, 0.0), ACTUAL_LINK,
                   points=_segments_rows(joints, drones)),
    ]
    if cfg.rotor_offsets_body is None:
        raise ValueError('scene: the rotor layout (actuators.layout, actuators.arm_length) '
                         'is needed to draw the drones')
    offsets = cfg.rotor_offsets_body
    a = float(np.linalg.norm(offsets[0]))
    # rotor centres (m, 4 drones, 4 rotors, 3): drone + offsets @ R_i^T, per drone and scene
    centres = drones[:, :, None, :] + offsets @ np.swapaxes(so3.quat_to_rot_many(q_d), -1, -2)
    for i in range(N_DRONES):
        out.append(MarkerRows('drones', i + 1, CUBE, (0.5 * a, 0.5 * a, 0.25 * a),
                              DRONE_COLOURS[i], position=drones[:, i], orientation=q_d[:, i]))
        for j in range(4):
            out.append(MarkerRows('rotors', 4 * i + j + 1, CYLINDER,
                                  (2.0 * cfg.rotor_radius, 2.0 * cfg.rotor_radius, w),
                                  ROTOR, position=centres[:, i, j], orientation=q_d[:, i]))
    # each drone's arms are the segments rotor 0-1 and 2-3: its four centres in order
    out.append(MarkerRows('drone_arms', 0, LINE_LIST, (w, 0.0, 0.0), ACTUAL_LINK,
                          points=centres.reshape(m, 4 * N_DRONES, 3)))
    out.append(MarkerRows('payload_trail', 0, LINE_STRIP, (w, 0.0, 0.0), ACTUAL_TRAIL,
                          points=[np.asarray(t, dtype=float).reshape(-1, 3) for t in trails]))
    return out


def _window_steps(k: int, dt_ns: int, cfg: SceneConfig) -> list:
    n = cfg.window_samples(dt_ns) - 1
    p = cfg.period_steps
    return [k + j * p for j in range(-n, n + 1) if k + j * p >= 0]


def reference_window(reference_at, k: int, dt_ns: int, cfg: SceneConfig) -> np.ndarray:
    """Reference positions (n, 3) at the scene steps ``k + j period`` within
    ``[t_k - trail_s, t_k + trail_s]`` (not before t = 0), oldest first.

    ``reference_at(t)`` -> (3,) position [m] at time t [s] (e.g.
    ``lambda t: reference.sample(cfg, t).pos_world``); times are exact integer ns.
    """
    return np.array([reference_at(s * dt_ns * 1e-9) for s in _window_steps(k, dt_ns, cfg)],
                    dtype=float)


class ReferenceWindow:
    """:func:`reference_window` of successive scene steps, each sample computed once.

    The window slides by one scene step at a time, so all but its newest sample were
    computed before (a 10 s window at 20 Hz is 401 samples: sampling all of them at every
    scene step was most of the scene's cost). Same values as :func:`reference_window`.
    """

    def __init__(self, reference_at, dt_ns: int, cfg: SceneConfig) -> None:
        self._at, self._dt_ns, self._cfg = reference_at, int(dt_ns), cfg
        self._memo: dict = {}

    def __call__(self, k: int) -> np.ndarray:
        steps = _window_steps(k, self._dt_ns, self._cfg)
        memo = self._memo
        for s in steps:
            if s not in memo:
                memo[s] = np.asarray(self._at(s * self._dt_ns * 1e-9), dtype=float)
        for s in [s for s in memo if s < steps[0]]:
            del memo[s]
        return np.array([memo[s] for s in steps], dtype=float)


def desired_markers(cfg: SceneConfig, pos_world, quat_world_payload, q_des_world,
                    ref_pos_world, ref_path_world) -> list:
    """The controller's part of the scene (module doc), all in world_ned.

    ``pos_world``, ``quat_world_payload``: the payload as the controller measures it;
    ``q_des_world`` (4, 3) the desired link directions; ``ref_pos_world`` (3,) the
    reference now; ``ref_path_world`` (n, 3) the reference window.
    """
    r_o = so3.quat_to_rot(np.asarray(quat_world_payload, dtype=float))
    joints = joints_world(cfg, pos_world, r_o)
    q_des = np.asarray(q_des_world, dtype=float).reshape(N_DRONES, 3)
    drones_des = geometry.drone_positions(pos_world, r_o, cfg.joint_offsets_payload,
                                          cfg.link_length, q_des)
    w = cfg.line_width
    a = 2.0 * cfg.rotor_radius
    return [
        Marker('links_desired', 0, LINE_LIST, (w, 0.0, 0.0), DESIRED,
               points=_segments(joints, drones_des)),
        Marker('drones_desired', 0, SPHERE_LIST, (a, a, a), DESIRED, points=drones_des),
        Marker('reference', 0, SPHERE, (6 * w, 6 * w, 6 * w), DESIRED_PATH,
               position=np.asarray(ref_pos_world, dtype=float)),
        Marker('reference_path', 0, LINE_STRIP, (w, 0.0, 0.0), DESIRED_PATH,
               points=np.asarray(ref_path_world, dtype=float).reshape(-1, 3)),
    ]


def reference_windows(reference_at, n_scenes: int, dt_ns: int, cfg: SceneConfig) -> list:
    """:func:`reference_window` at the scene steps ``k = j period_steps``, ``j <
    n_scenes`` (each an (n, 3) view of one array of samples, each sample computed once):
    what :class:`ReferenceWindow` gives at these steps, the same values."""
    n = cfg.window_samples(dt_ns) - 1
    p = cfg.period_steps
    dt_ns = int(dt_ns)
    samples = np.array([np.asarray(reference_at(i * p * dt_ns * 1e-9), dtype=float)
                        for i in range(int(n_scenes) + n)], dtype=float).reshape(-1, 3)
    return [samples[max(0, j - n):j + n + 1] for j in range(int(n_scenes))]


def desired_marker_rows(cfg: SceneConfig, pos_world, quat_world_payload, q_des_world,
                        ref_pos_world, ref_paths_world) -> list:
    """:func:`desired_markers` of ``m`` scenes at once, as :class:`MarkerRows` in the same
    order (shapes as :func:`actual_marker_rows`; ``q_des_world`` (m, 4, 3),
    ``ref_pos_world`` (m, 3), ``ref_paths_world`` a list of m windows), bit for bit."""
    pos = np.asarray(pos_world, dtype=float).reshape(-1, 3)
    m = pos.shape[0]
    r_o = so3.quat_to_rot_many(np.asarray(quat_world_payload, dtype=float).reshape(m, 4))
    joints = pos[:, None, :] + geometry.joint_positions_rel_poses(r_o, cfg.joint_offsets_payload)
    q_des = np.asarray(q_des_world, dtype=float).reshape(m, N_DRONES, 3)
    drones_des = geometry.drone_positions_poses(pos, r_o, cfg.joint_offsets_payload,
                                                cfg.link_length, q_des)
    w = cfg.line_width
    a = 2.0 * cfg.rotor_radius
    return [
        MarkerRows('links_desired', 0, LINE_LIST, (w, 0.0, 0.0), DESIRED,
                   points=_segments_rows(joints, drones_des)),
        MarkerRows('drones_desired', 0, SPHERE_LIST, (a, a, a), DESIRED, points=drones_des),
        MarkerRows('reference', 0, SPHERE, (6 * w, 6 * w, 6 * w), DESIRED_PATH,
                   position=np.asarray(ref_pos_world, dtype=float).reshape(m, 3)),
        MarkerRows('reference_path', 0, LINE_STRIP, (w, 0.0, 0.0), DESIRED_PATH,
                   points=[np.asarray(p, dtype=float).reshape(-1, 3) for p in ref_paths_world]),
    ]


class Trail:
    """The payload trail of the simulator: positions at the scene steps, the last
    :meth:`SceneConfig.window_samples` of them (a step is added once, also when the
    simulator re-publishes it)."""

    def __init__(self, cfg: SceneConfig, dt_ns: int) -> None:
        self._n = cfg.window_samples(dt_ns)
        self._points: list = []
        self._last_k = None

    def add(self, k: int, pos_world) -> np.ndarray:
        """Add the position of step ``k`` (if new); return the trail (n, 3), oldest first."""
        if self._last_k is None or k > self._last_k:
            self._points.append(np.array(pos_world, dtype=float))
            del self._points[:-self._n]
            self._last_k = k
        return np.array(self._points)


def trail_from_positions(cfg: SceneConfig, dt_ns: int, scene_positions: np.ndarray,
                         j: int) -> np.ndarray:
    """The trail at the ``j``-th scene step from all scene-step positions (m, 3): what
    :class:`Trail` holds then (the in-process bag writer)."""
    n = cfg.window_samples(dt_ns)
    return np.asarray(scene_positions[max(0, j + 1 - n):j + 1], dtype=float)
