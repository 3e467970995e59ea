"""The flight in 3D for the report: an animated GIF and one overview figure (no ROS, no pyplot).

Made by :func:`payload_bringup.report.report` (``./fly`` and ``./fly analyze BAG``) from the
bag's ground truth, link set-points and reference, with the geometry of
:mod:`payload_common.scene` (the same payload box, joints, links, drones and rotors that
``/viz/scene`` carries), drawn in the ``world`` (ENU) frame so that up is up:

- ``flight.gif``: the formation seen from a fixed 3D viewpoint that follows the payload
  (a cube of ``GIF_VIEW_MARGIN_M`` around the formation), a time-lapse of the whole
  flight (``GIF_FRAMES`` frames at ``GIF_FPS``, 6 s), ``GIF_SIZE_PX`` pixels, an adaptive
  palette of ``GIF_COLOURS`` colours (about 1 MB): the payload box, its joints, the actual
  links (black) and the desired ones (orange, dashed; ``joint - l q_i^d``), each drone in
  its colour with its rotor discs, the payload's trail (blue, last ``viz.trail_s``) and
  the reference path (orange). A GIF plays in any Markdown viewer and browser.
- ``overview3d.png``: the whole flight in 3D: reference and payload paths, the drones'
  paths (thin, one colour each), and the formation drawn every ``OVERVIEW_SNAPSHOTS``-th
  of the flight.
"""
from __future__ import annotations

import math
import pathlib

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np
from payload_common import frames, scene, so3, validate

GIF_FRAMES = 60
GIF_FPS = 10
GIF_SIZE_PX = (560, 420)
GIF_COLOURS = 64
GIF_DPI = 80
OVERVIEW_SNAPSHOTS = 6
GIF_VIEW_MARGIN_M = 1.0     # [m] beyond the drones' largest distance from the payload
VIEW = (22.0, -60.0)        # matplotlib elevation, azimuth [deg]
ROTOR_POLY = 12             # segments of a drawn rotor disc
N_DRONES = 4
_BOX_EDGES = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7),
              (0, 4), (1, 5), (2, 6), (3, 7)]


def _rgb(colour) -> tuple:
    return tuple(float(c) for c in colour[:3])


def _enu(points_ned) -> np.ndarray:
    return frames.ned_to_enu(np.asarray(points_ned, dtype=float))


class FlightScene:
    """What is drawn at each step, from the bag's series (see :func:`from_series`).

    Attributes (world_ned, n steps): ``t`` (n,); ``pos`` (n, 3); ``quat`` (n, 4);
    ``drone_pos`` (n, 4, 3); ``drone_quat`` (n, 4, 4) (NaN: unknown, rotors drawn level);
    ``q_des`` (n, 4, 3) (NaN: no set-point); ``ref`` (n, 3); ``cfg`` the SceneConfig.
    """

    def __init__(self, cfg, t, pos, quat, drone_pos, drone_quat, q_des, ref) -> None:
        self.cfg = cfg
        self.t = np.asarray(t, dtype=float)
        self.pos = np.asarray(pos, dtype=float)
        self.quat = np.asarray(quat, dtype=float)
        self.drone_pos = np.asarray(drone_pos, dtype=float)
        self.drone_quat = np.asarray(drone_quat, dtype=float)
        self.q_des = np.asarray(q_des, dtype=float)
        self.ref = np.asarray(ref, dtype=float)

    def box_corners(self, k: int) -> np.ndarray:
        """(8, 3) corners of the payload box at step k (world_ned)."""
        half = 0.5 * np.asarray(self.cfg.payload_size)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return self.pos[k] + (signs * half) @ so3.quat_to_rot(self.quat[k]).T

    def markers(self, k: int) -> dict:
        """``{(ns, id): Marker}`` of step k: the ground-truth part of /viz/scene (no trail)
        and, when the set-points are there, the desired links."""
        dq = self.drone_quat[k]
        dq = np.where(validate.finite_mask(dq), dq, np.array([0.0, 0.0, 0.0, 1.0]))
        out = scene.actual_markers(self.cfg, self.pos[k], self.quat[k], self.drone_pos[k],
                                   dq, np.zeros((0, 3)))
        if np.all(validate.finite_mask(self.q_des[k])):
            out += scene.desired_markers(self.cfg, self.pos[k], self.quat[k], self.q_des[k],
                                         self.ref[k], np.zeros((0, 3)))
        return {(m.ns, m.id): m for m in out}


def from_series(series, info: dict) -> FlightScene:
    """A :class:`FlightScene` from :func:`payload_bringup.analyze.load_series` output."""
    flat = info['params']
    cfg = scene.SceneConfig.from_params(flat)
    extra = info.get('scene', {})
    n = series.t.size
    drone_quat = extra.get('drone_quat', np.full((n, N_DRONES, 4), np.nan))
    q_des = extra.get('q_des', np.full((n, N_DRONES, 3), np.nan))
    quat = series.att_payload
    if quat.ndim == 3:
        quat = np.array([so3.rot_to_quat(r) for r in quat])
    return FlightScene(cfg, series.t, series.pos_world, quat, series.pos_drone_world,
                       drone_quat, q_des, series.pos_ref_world)


def _limits(fs: FlightScene) -> tuple:
    pts = [fs.pos, fs.drone_pos.reshape(-1, 3)]
    if np.any(validate.finite_mask(fs.ref)):
        pts.append(fs.ref)
    allp = _enu(np.concatenate(pts))
    allp = allp[np.all(validate.finite_mask(allp), axis=1)]
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(max(hi - lo)) + 0.5
    return centre, half


def _axes(fig, fs: FlightScene, title: str):
    ax = fig.add_subplot(1, 1, 1, projection='3d')
    centre, half = _limits(fs)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.view_init(*VIEW)
    ax.set_xlabel('east [m]')
    ax.set_ylabel('north [m]')
    ax.set_zlabel('up [m]')
    ax.set_title(title, fontsize='medium')
    return ax


def _rotor_ring(cfg) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, ROTOR_POLY + 1)
    r = cfg.rotor_radius
    return np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)


class _Artists:
    """The lines of one drawn formation, updated in place frame by frame."""

    def __init__(self, ax, fs: FlightScene, alpha: float = 1.0) -> None:
        self.fs = fs
        self.ring = _rotor_ring(fs.cfg)
        line = ax.plot

        def mk(colour, width, style='-', a=alpha):
            return line([], [], [], style, color=_rgb(colour), linewidth=width, alpha=a)[0]

        self.box = mk(scene.ACTUAL_PAYLOAD, 1.2)
        self.links = mk(scene.ACTUAL_LINK, 1.6)
        self.desired = mk(scene.DESIRED, 1.6, '--')
        self.drones = [mk(scene.DRONE_COLOURS[i], 1.0) for i in range(N_DRONES)]
        self.joints = line([], [], [], 'o', color=_rgb(scene.ACTUAL_JOINT), markersize=3,
                           alpha=alpha)[0]
        self.bodies = [line([], [], [], 's', color=_rgb(scene.DRONE_COLOURS[i]), markersize=5,
                            alpha=alpha)[0] for i in range(N_DRONES)]

    @staticmethod
    def _set(artist, pts) -> None:
        p = _enu(pts) if len(pts) else np.zeros((0, 3))
        artist.set_data_3d(p[:, 0], p[:, 1], p[:, 2])

    @staticmethod
    def _broken(segments) -> np.ndarray:
        """Segments (m, 2, 3) as one polyline with NaN breaks."""
        seg = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
        nan = np.full((seg.shape[0], 1, 3), np.nan)
        return np.concatenate([seg, nan], axis=1).reshape(-1, 3)

    def update(self, k: int) -> None:
        fs = self.fs
        ms = fs.markers(k)
        corners = fs.box_corners(k)
        self._set(self.box, self._broken([[corners[a], corners[b]] for a, b in _BOX_EDGES]))
        self._set(self.links, self._broken(ms[('links', 0)].points))
        self._set(self.joints, ms[('payload_joints', 0)].points)
        desired = ms.get(('links_desired', 0))
        self._set(self.desired, self._broken(desired.points) if desired is not None else [])
        arms = ms[('drone_arms', 0)].points.reshape(N_DRONES, 4, 3)
        for i in range(N_DRONES):
            parts = [self._broken(arms[i])]
            for j in range(4):
                rotor = ms[('rotors', 4 * i + j + 1)]
                ring = rotor.position + self.ring @ so3.quat_to_rot(rotor.orientation).T
                parts += [ring, np.full((1, 3), np.nan)]
            self._set(self.drones[i], np.concatenate(parts))
            self._set(self.bodies[i], ms[('drones', i + 1)].position[None])


def _frame_steps(fs: FlightScene, n_frames: int) -> np.ndarray:
    n = fs.t.size
    return np.unique(np.linspace(0, n - 1, min(n_frames, n)).round().astype(int))


def write_gif(fs: FlightScene, path, n_frames: int = GIF_FRAMES, fps: int = GIF_FPS,
              size_px: tuple = GIF_SIZE_PX) -> pathlib.Path:
    """Write the time-lapse GIF (module doc); returns its path."""
    from PIL import Image
    path = pathlib.Path(path)
    fig = Figure(figsize=(size_px[0] / GIF_DPI, size_px[1] / GIF_DPI), dpi=GIF_DPI)
    canvas = FigureCanvasAgg(fig)
    ax = _axes(fig, fs, '')
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.93)
    if np.any(validate.finite_mask(fs.ref)):
        r = _enu(fs.ref)
        ax.plot(r[:, 0], r[:, 1], r[:, 2], color=_rgb(scene.DESIRED_PATH), linewidth=1.0,
                alpha=0.8, label='reference')
    trail = ax.plot([], [], [], color=_rgb(scene.ACTUAL_TRAIL), linewidth=1.4,
                    label='payload trail')[0]
    art = _Artists(ax, fs)
    art.desired.set_label('desired links')
    art.links.set_label('links')
    ax.legend(loc='upper left', fontsize='x-small', frameon=False)
    title = fig.suptitle('', fontsize='small')
    dt = float(np.median(np.diff(fs.t))) if fs.t.size > 1 else 1.0
    n_trail = max(1, int(round(fs.cfg.trail_s / dt)))
    spread = np.linalg.norm(fs.drone_pos - fs.pos[:, None], axis=2)
    seen = np.any(validate.finite_mask(spread))
    half = float(np.nanmax(spread)) + GIF_VIEW_MARGIN_M if seen else 5.0
    images = []
    for k in _frame_steps(fs, n_frames):
        art.update(k)
        c = _enu(fs.pos[k])
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
        ax.set_zlim(c[2] - half, c[2] + half)
        tr = _enu(fs.pos[max(0, k - n_trail):k + 1])
        trail.set_data_3d(tr[:, 0], tr[:, 1], tr[:, 2])
        title.set_text(f't = {fs.t[k]:5.1f} s')
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[:, :, :3].copy()))
    palette = images[len(images) // 2].quantize(colors=GIF_COLOURS, method=Image.MEDIANCUT)
    frames_p = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames_p[0].save(path, save_all=True, append_images=frames_p[1:],
                     duration=int(round(1000 / fps)), loop=0, optimize=True)
    return path


def write_overview(fs: FlightScene, path, snapshots: int = OVERVIEW_SNAPSHOTS) -> pathlib.Path:
    """Write the whole-flight 3D overview PNG (module doc); returns its path."""
    path = pathlib.Path(path)
    fig = Figure(figsize=(8.0, 7.0), dpi=110)
    FigureCanvasAgg(fig)
    ax = _axes(fig, fs, f'Whole flight in 3D (world, ENU), t = {fs.t[0]:.1f} .. '
                        f'{fs.t[-1]:.1f} s; formation every '
                        f'{(fs.t[-1] - fs.t[0]) / max(snapshots - 1, 1):.1f} s')
    if np.any(validate.finite_mask(fs.ref)):
        r = _enu(fs.ref)
        ax.plot(r[:, 0], r[:, 1], r[:, 2], '--', color=_rgb(scene.DESIRED_PATH),
                linewidth=1.2, label='reference')
    p = _enu(fs.pos)
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color=_rgb(scene.ACTUAL_TRAIL), linewidth=1.4,
            label='payload')
    for i in range(N_DRONES):
        d = _enu(fs.drone_pos[:, i])
        ax.plot(d[:, 0], d[:, 1], d[:, 2], color=_rgb(scene.DRONE_COLOURS[i]), linewidth=0.6,
                alpha=0.7, label=f'drone {i + 1}')
    for n, k in enumerate(_frame_steps(fs, snapshots)):
        art = _Artists(ax, fs, alpha=0.35 + 0.65 * n / max(snapshots - 1, 1))
        art.update(k)
    ax.legend(loc='upper left', fontsize='small')
    fig.tight_layout()
    fig.savefig(path)
    return path


def write_all(series, info: dict, out_dir) -> list:
    """``flight.gif`` and ``overview3d.png`` in ``out_dir``; returns their paths."""
    fs = from_series(series, info)
    out = pathlib.Path(out_dir)
    return [write_gif(fs, out / 'flight.gif'), write_overview(fs, out / 'overview3d.png')]
