"""The flight in 3D for the report: an animated GIF and one overview figure (no ROS, no pyplot).

Made by :func:`payload_bringup.report.report` (``./fly`` and ``./fly analyze BAG``) from the
bag's ground truth, link set-points and reference, with the geometry of
:mod:`payload_common.scene` (the same payload box, joints, links, drones and rotors that
``/viz/scene`` carries), drawn in the ``world`` (ENU) frame so that up is up:

- ``flight.gif``: the formation seen from a fixed 3D viewpoint that follows the payload
  (a cube of ``GIF_VIEW_MARGIN_M`` around the formation), a time-lapse of the whole
  flight (``GIF_FRAMES`` frames at ``GIF_FPS``, 6 s), ``GIF_SIZE_PX`` pixels, an adaptive
  palette of ``GIF_COLOURS`` colours (about 0.5 MB): the payload box, its joints, the
  actual links (black) and the desired ones (orange, dashed; ``joint - l q_i^d``), each
  drone in its colour with its rotor discs, the payload's trail (blue, last ``viz.trail_s``)
  and the reference path (orange), over the cube's back panes with a metre grid and
  labelled ticks. Drawn with PIL from the projected points (:func:`write_gif`; matplotlib
  took 5 s for the 60 frames, PIL under 1 s). A GIF plays in any Markdown viewer and
  browser.
- ``overview3d.png``: the whole flight in 3D: reference and payload paths, the drones'
  paths (thin, one colour each), and the formation drawn every ``OVERVIEW_SNAPSHOTS``-th
  of the flight (matplotlib, imported only here).
"""
from __future__ import annotations

import math
import pathlib

import numpy as np
from payload_common import frames, scene, so3, validate

GIF_FRAMES = 60
GIF_FPS = 10
GIF_SIZE_PX = (560, 420)
GIF_COLOURS = 64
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

    def update(self, k: int) -> None:
        lines = formation(self.fs, k, self.ring)
        for name in ('box', 'links', 'joints', 'desired'):
            self._set(getattr(self, name), lines[name])
        for i in range(N_DRONES):
            self._set(self.drones[i], lines['drones'][i])
            self._set(self.bodies[i], lines['bodies'][i])


def _broken(segments) -> np.ndarray:
    """Segments (m, 2, 3) as one polyline with NaN breaks."""
    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
    nan = np.full((seg.shape[0], 1, 3), np.nan)
    return np.concatenate([seg, nan], axis=1).reshape(-1, 3)


def formation(fs: FlightScene, k: int, ring: np.ndarray) -> dict:
    """What is drawn of the formation at step k, as world_ned polylines (NaN: a break)
    and point lists: ``box``, ``links``, ``desired`` (empty without set-points), ``joints``
    (points), ``drones`` (per drone: arms and rotor discs of ``ring``, :func:`_rotor_ring`)
    and ``bodies`` (per drone: its position, (1, 3)). Both renderers draw these."""
    ms = fs.markers(k)
    corners = fs.box_corners(k)
    desired = ms.get(('links_desired', 0))
    out = {'box': _broken([[corners[a], corners[b]] for a, b in _BOX_EDGES]),
           'links': _broken(ms[('links', 0)].points),
           'joints': np.asarray(ms[('payload_joints', 0)].points, dtype=float),
           'desired': _broken(desired.points) if desired is not None else np.zeros((0, 3)),
           'drones': [], 'bodies': []}
    arms = ms[('drone_arms', 0)].points.reshape(N_DRONES, 4, 3)
    for i in range(N_DRONES):
        parts = [_broken(arms[i])]
        for j in range(4):
            rotor = ms[('rotors', 4 * i + j + 1)]
            parts += [rotor.position + ring @ so3.quat_to_rot(rotor.orientation).T,
                      np.full((1, 3), np.nan)]
        out['drones'].append(np.concatenate(parts))
        out['bodies'].append(np.asarray(ms[('drones', i + 1)].position, dtype=float)[None])
    return out


def _frame_steps(fs: FlightScene, n_frames: int) -> np.ndarray:
    n = fs.t.size
    return np.unique(np.linspace(0, n - 1, min(n_frames, n)).round().astype(int))


def _shade(colour, alpha: float = None) -> tuple:
    """An RGB colour of :mod:`payload_common.scene` (0..1, with its alpha, or ``alpha``)
    blended over white, as 0..255 integers (the GIF is opaque)."""
    a = float(colour[3] if alpha is None else alpha) if len(colour) > 3 or alpha else 1.0
    return tuple(int(round(255 * (1.0 - a + a * float(c)))) for c in colour[:3])


def _nice_step(span: float, most: int = 7) -> float:
    """A 1-2-5 tick step giving at most ``most`` ticks over ``span``."""
    raw = span / most
    mag = 10.0 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw)


class _View:
    """Orthographic projection of the cube ``centre +- half`` (ENU) seen from ``VIEW``
    (elevation, azimuth as matplotlib's) onto ``size_px`` pixels, y down."""

    def __init__(self, size_px: tuple, view=VIEW) -> None:
        el, az = (math.radians(v) for v in view)
        self.right = np.array([-math.sin(az), math.cos(az), 0.0])
        self.up = np.array([-math.sin(el) * math.cos(az), -math.sin(el) * math.sin(az),
                            math.cos(el)])
        self.eye = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                             math.sin(el)])
        w, h = size_px
        reach_x = float(np.abs(self.right).sum())
        reach_y = float(np.abs(self.up).sum())
        self.scale = min((w - 120) / (2 * reach_x), (h - 100) / (2 * reach_y))
        self.origin = np.array([0.5 * w - 10, 0.5 * h + 2])
        self.centre, self.half = np.zeros(3), 1.0

    def unit(self, s) -> np.ndarray:
        """Pixels (..., 2) of cube coordinates ``s`` (..., 3) in [-1, 1]."""
        s = np.asarray(s, dtype=float)
        return self.origin + self.scale * np.stack([s @ self.right, -(s @ self.up)], axis=-1)

    def pixels(self, enu) -> np.ndarray:
        """Pixels (..., 2) of ENU points; NaN for points outside the cube (clipped)."""
        s = (np.asarray(enu, dtype=float) - self.centre) / self.half
        s = np.where(np.all(np.abs(s) <= 1.0, axis=-1, keepdims=True), s, np.nan)
        return self.unit(s)


def _runs(px: np.ndarray) -> list:
    """The NaN-free runs of a polyline of pixels (n, 2), each a flat [x0, y0, x1, ...]."""
    ok = np.concatenate(([False], np.all(validate.finite_mask(px), axis=1), [False]))
    edges = np.flatnonzero(ok[1:] != ok[:-1]).reshape(-1, 2)
    return [px[a:b].ravel().tolist() for a, b in edges.tolist()]


def _polyline(draw, px, fill, width: int = 1, dash: float = 0.0) -> None:
    for run in _runs(px):
        if dash and len(run) > 2:
            for j in range(0, len(run) - 2, 2):
                _dashed(draw, run[j:j + 2], run[j + 2:j + 4], fill, width, dash)
        elif len(run) > 2:
            draw.line(run, fill=fill, width=width, joint='curve' if width > 1 else None)


def _dashed(draw, a, b, fill, width: int, dash: float) -> None:
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    for f0 in np.arange(0.0, length, 2 * dash) / max(length, 1e-9):
        f1 = min(f0 + dash / max(length, 1e-9), 1.0)
        draw.line([(a[0] + f0 * (b[0] - a[0]), a[1] + f0 * (b[1] - a[1])),
                   (a[0] + f1 * (b[0] - a[0]), a[1] + f1 * (b[1] - a[1]))],
                  fill=fill, width=width)


def _dots(draw, px, fill, radius: float, square: bool = False) -> None:
    for x, y in px[np.all(validate.finite_mask(px), axis=1)].tolist():
        box = [x - radius, y - radius, x + radius, y + radius]
        (draw.rectangle if square else draw.ellipse)(box, fill=fill)


class _Axes:
    """The cube's three back panes with grid lines and labelled ticks every
    :func:`_nice_step` metres, and the axis names (what matplotlib's 3D axes show). The
    panes are one image (the cube's projection does not move); the grid and the labels
    follow the view's centre; label bitmaps are rendered once each."""

    GREY, GRID, INK = (236, 236, 236), (205, 205, 205), (40, 40, 40)
    NAMES = ('east [m]', 'north [m]', 'up [m]')

    def __init__(self, view: _View, size_px: tuple, font) -> None:
        from PIL import Image, ImageDraw
        self.view, self.font, self.masks = view, font, {}
        self.back = -np.sign(view.eye)                 # the far side of each axis
        self.base = Image.new('RGB', size_px, (255, 255, 255))
        draw = ImageDraw.Draw(self.base)
        for axis in range(3):                          # the pane perpendicular to ``axis``
            j, k = [i for i in range(3) if i != axis]
            quad = np.zeros((4, 3))
            quad[:, axis] = self.back[axis]
            quad[:, j], quad[:, k] = [-1, 1, 1, -1], [-1, -1, 1, 1]
            draw.polygon(view.unit(quad).ravel().tolist(), fill=self.GREY, outline=self.GRID)
        # tick labels on the near-bottom edges (east, north) and the right vertical edge (up)
        self.edges = {0: (1, -self.back[1], 2, self.back[2]),
                      1: (0, -self.back[0], 2, self.back[2]),
                      2: (0, -self.back[0], 1, self.back[1])}

    def _ticks(self, axis: int) -> np.ndarray:
        v = self.view
        step = _nice_step(2 * v.half)
        lo = v.centre[axis] - v.half
        return np.arange(math.ceil(lo / step) * step, lo + 2 * v.half, step)

    def _text(self, im, xy, text: str) -> None:
        if text not in self.masks:
            self.masks[text] = self.font.getmask(text)
        mask = self.masks[text]
        w, h = mask.size
        x, y = int(round(xy[0] - w / 2)), int(round(xy[1] - h / 2))
        im.im.paste(self.INK, (x, y, x + w, y + h), mask)

    def draw(self):
        """A new frame (RGB image) with the axes of the view's current centre."""
        v = self.view
        im = self.base.copy()
        segs = []
        for axis in range(3):
            for along in (i for i in range(3) if i != axis):
                other = 3 - axis - along
                ticks = (self._ticks(along) - v.centre[along]) / v.half
                seg = np.zeros((ticks.size, 2, 3))
                seg[:, :, axis] = self.back[axis]
                seg[:, :, along] = ticks[:, None]
                seg[:, :, other] = [-1.0, 1.0]
                segs.append(seg)
        from PIL import ImageDraw
        draw = ImageDraw.Draw(im)
        for line in v.unit(np.concatenate(segs)).reshape(-1, 4).tolist():
            draw.line(line, fill=self.GRID)
        for axis, (j1, v1, j2, v2) in self.edges.items():
            edge = np.zeros(3)
            edge[j1], edge[j2] = v1, v2
            push = v.unit(edge * 1.18) - v.unit(edge)
            ticks = self._ticks(axis)
            pts = np.repeat(edge[None], ticks.size, axis=0)
            pts[:, axis] = (ticks - v.centre[axis]) / v.half
            for text, xy in zip((f'{t:g}' for t in ticks), (v.unit(pts) + push).tolist()):
                self._text(im, xy, text)
            self._text(im, v.unit(edge) + 2.1 * push, self.NAMES[axis])
        return im, draw


def gif_view(fs: FlightScene, size_px: tuple = GIF_SIZE_PX) -> _View:
    """The GIF's view: a cube of half the drones' largest distance from the payload plus
    ``GIF_VIEW_MARGIN_M`` (its ``centre`` is set per frame: the payload's position)."""
    view = _View(size_px)
    spread = np.linalg.norm(fs.drone_pos - fs.pos[:, None], axis=2)
    seen = np.any(validate.finite_mask(spread))
    view.half = float(np.nanmax(spread)) + GIF_VIEW_MARGIN_M if seen else 5.0
    return view


def write_gif(fs: FlightScene, path, n_frames: int = GIF_FRAMES, fps: int = GIF_FPS,
              size_px: tuple = GIF_SIZE_PX) -> pathlib.Path:
    """Write the time-lapse GIF (module doc); returns its path.

    Drawn with PIL's ImageDraw from the projected points (:class:`_View`, orthographic,
    the matplotlib view angles of :data:`VIEW`), not with matplotlib: the same objects,
    colours and axes (panes, 1-2-5 grid, ticks) in ~5 ms a frame instead of ~80 ms.
    Colours with an alpha are blended over white; the palette is that of the first frame
    (every frame has the same colours), so the frames need no quantization of their own.
    """
    from PIL import Image, ImageFont
    path = pathlib.Path(path)
    font = ImageFont.load_default(size=11)
    view = gif_view(fs, size_px)
    ring = _rotor_ring(fs.cfg)
    ref = _enu(fs.ref) if np.any(validate.finite_mask(fs.ref)) else None
    dt = float(np.median(np.diff(fs.t))) if fs.t.size > 1 else 1.0
    n_trail = max(1, int(round(fs.cfg.trail_s / dt)))
    axes = _Axes(view, size_px, font)
    c_ref, c_trail = _shade(scene.DESIRED_PATH, 0.8), _shade(scene.ACTUAL_TRAIL)
    c_box, c_link = _shade(scene.ACTUAL_PAYLOAD, 1.0), _shade(scene.ACTUAL_LINK)
    c_des, c_joint = _shade(scene.DESIRED, 1.0), _shade(scene.ACTUAL_JOINT)
    c_drone = [_shade(c) for c in scene.DRONE_COLOURS]
    legend = [('reference', c_ref), ('payload trail', c_trail), ('links', c_link),
              ('desired links', c_des)]
    images = []
    for k in _frame_steps(fs, n_frames):
        view.centre = _enu(fs.pos[k])
        im, draw = axes.draw()
        if ref is not None:
            _polyline(draw, view.pixels(ref), c_ref)
        _polyline(draw, view.pixels(_enu(fs.pos[max(0, k - n_trail):k + 1])), c_trail, 2)
        lines = formation(fs, k, ring)
        _polyline(draw, view.pixels(_enu(lines['box'])), c_box)
        _polyline(draw, view.pixels(_enu(lines['links'])), c_link, 2)
        if len(lines['desired']):
            _polyline(draw, view.pixels(_enu(lines['desired'])), c_des, 2, dash=5.0)
        _dots(draw, view.pixels(_enu(lines['joints'])), c_joint, 2.0)
        for i in range(N_DRONES):
            _polyline(draw, view.pixels(_enu(lines['drones'][i])), c_drone[i])
            _dots(draw, view.pixels(_enu(lines['bodies'][i])), c_drone[i], 3.0, square=True)
        for j, (label, colour) in enumerate(legend):
            y = 14 + 13 * j
            if label == 'desired links':
                _dashed(draw, (8, y), (30, y), colour, 2, 4.0)
            else:
                draw.line([(8, y), (30, y)], fill=colour, width=2)
            draw.text((36, y), label, fill=(40, 40, 40), font=font, anchor='lm')
        draw.text((size_px[0] // 2, 10), f't = {fs.t[k]:5.1f} s', fill=(0, 0, 0), font=font,
                  anchor='mm')
        images.append(im)
    palette = images[0].quantize(colors=GIF_COLOURS, method=Image.Quantize.MEDIANCUT)
    frames_p = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames_p[0].save(path, save_all=True, append_images=frames_p[1:],
                     duration=int(round(1000 / fps)), loop=0, optimize=True)
    return path


def write_overview(fs: FlightScene, path, snapshots: int = OVERVIEW_SNAPSHOTS) -> pathlib.Path:
    """Write the whole-flight 3D overview PNG (module doc); returns its path."""
    path = pathlib.Path(path)
    from matplotlib.backends.backend_agg import FigureCanvasAgg   # late: matplotlib is slow
    from matplotlib.figure import Figure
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


def warm_overview() -> None:
    """Import matplotlib's 3D axes and draw an empty one (what :func:`write_overview` pays
    on its first use; a forked worker does it before the flight's figures are ready)."""
    import io
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(2.0, 2.0), dpi=50)
    FigureCanvasAgg(fig)
    fig.add_subplot(1, 1, 1, projection='3d').plot([0, 1], [0, 1], [0, 1])
    fig.savefig(io.BytesIO(), format='png')
