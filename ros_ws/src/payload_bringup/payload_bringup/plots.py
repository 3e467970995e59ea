"""PNG figures equivalent to the paper's Figs. 4-10 (matplotlib, Agg; no ROS, no pyplot).

:func:`write_figures` takes the same :class:`payload_bringup.metrics.FlightSeries` (or a
mapping with its field names) as the metrics and writes:

- ``fig04_payload_position.png``: payload x, y, z vs reference [m] (Fig. 4);
- ``fig05_payload_euler.png``: payload roll, pitch, yaw (Z-Y-X) [rad] (Fig. 5);
- ``fig06_q1.png``: components of q_1, desired / actual / estimated (Fig. 6);
- ``fig07_dq1.png``: components of dq_1, actual / estimated [1/s] (Fig. 7);
- ``fig08_torques.png``: drone torques tau_i per body axis [N m] (Fig. 8): commanded (solid)
  and, where the bag has them, applied by the actuators (dashed);
- ``fig09_rel_pos_12.png``, ``fig10_rel_pos_34.png``: drone 1 w.r.t. 2 and 3 w.r.t. 4 in
  ``payload_frd`` [m] (Figs. 9-10);
- ``thrust.png``: drone thrusts [N] (not in the paper; useful for saturation checks).

A figure whose series are missing (None) is skipped. All frames are ``world_ned`` unless
the label says ``payload_frd`` or body.
"""
import pathlib
from typing import Mapping, Union

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np
from payload_common import so3

from payload_bringup.metrics import FlightSeries, relative_positions_payload

_AXES = ('x', 'y', 'z')
_DPI = 110


class _Page:
    """One figure of ``n_rows`` axes over a shared time axis, drawn again for every figure
    of that shape: its axes, ticks and texts are made once (most of matplotlib's cost), the
    curves, labels, title and legend are replaced per figure (a test checks that a figure
    drawn on a used page equals it drawn on a new one, pixel for pixel). Fixed margins
    (what ``tight_layout`` gave for these labels, without its extra draw of the figure)."""

    def __init__(self, n_rows: int) -> None:
        self.fig = Figure(figsize=(8.0, 2.3 * n_rows + 0.6), dpi=_DPI)
        FigureCanvasAgg(self.fig)
        self.title = self.fig.suptitle('')
        self.axes = list(self.fig.subplots(n_rows, 1, sharex=True, squeeze=False)[:, 0])
        for ax in self.axes:
            ax.grid(True, alpha=0.3)
        self.axes[-1].set_xlabel('time [s]')
        height = self.fig.get_figheight()
        self.fig.subplots_adjust(left=0.105, right=0.985, bottom=0.5 / height,
                                 top=1.0 - 0.45 / height,
                                 hspace=0.28 / (height / n_rows - 0.3))

    def draw(self, path: pathlib.Path, t: np.ndarray, title: str, rows: list) -> pathlib.Path:
        """``rows``: per axes ``(ylabel, [(y (N,), style, label, linewidth)])``; one legend
        (the first axes': every axes of a figure has the same curves); the PNG at zlib
        level 1 (a third of the encoding time, files ~1.1x)."""
        for ax, (ylabel, curves) in zip(self.axes, rows):
            for line in list(ax.lines):
                line.remove()
            if ax.get_legend() is not None:
                ax.get_legend().remove()
            for y, style, label, width in curves:
                ax.plot(t, y, style, label=label, linewidth=width)
            ax.set_ylabel(ylabel)
            ax.relim()
            ax.autoscale_view()
        if self.axes[0].get_legend_handles_labels()[0]:
            self.axes[0].legend(loc='upper right', fontsize='small')
        self.title.set_text(title)
        self.fig.savefig(path, pil_kwargs={'compress_level': 1})
        return path


def _components(title, curves, ylabels) -> tuple:
    """A figure of one axes per component; ``curves`` = [(label, (N, 3) array or None,
    style)]."""
    rows = [(ylabels[k], [(data[:, k], style, label, 1.2) for label, data, style in curves
                          if data is not None]) for k in range(3)]
    return title, rows


def figures(series: FlightSeries, r_x: float = None, r_y: float = None) -> list:
    """``[(file name, title, rows)]`` of the figures of ``series`` (:meth:`_Page.draw`
    rows; one axes per row), in figure order; a figure whose series are missing is left
    out."""
    out = [('fig04_payload_position.png', *_components(
        'Payload position (world_ned)',
        [('reference', series.pos_ref_world, 'k--'), ('actual', series.pos_world, 'C0-')],
        [f'{a}_o [m]' for a in _AXES]))]
    euler = so3.rot_to_euler_zyx(series.rot_world_payload())
    out.append(('fig05_payload_euler.png', *_components(
        'Payload orientation (Z-Y-X Euler angles)', [('payload', euler, 'C0-')],
        ['phi [rad]', 'theta [rad]', 'psi [rad]'])))
    if series.q1_world is not None:
        out.append(('fig06_q1.png', *_components(
            'Link 1 unit vector q_1 (world_ned)',
            [('desired', series.q1_des_world, 'k--'), ('actual', series.q1_world, 'C0-'),
             ('estimated', series.q1_est_world, 'C1:')],
            [f'q_1({k + 1}) [-]' for k in range(3)])))
    if series.dq1_world is not None:
        out.append(('fig07_dq1.png', *_components(
            'Link 1 rate dq_1 (world_ned)',
            [('actual', series.dq1_world, 'C0-'), ('estimated', series.dq1_est_world, 'C1:')],
            [f'dq_1({k + 1}) [1/s]' for k in range(3)])))
    if series.torque_body is not None:
        rows = []
        for k in range(3):
            curves = []
            for i in range(4):
                curves.append((series.torque_body[:, i, k], f'C{i}-',
                               f'drone {i + 1} commanded', 1.0))
                if series.torque_applied is not None:
                    curves.append((series.torque_applied[:, i, k], f'C{i}--',
                                   f'drone {i + 1} applied', 0.8))
            rows.append((f'tau_{_AXES[k]} [N m]', curves))
        out.append(('fig08_torques.png', 'Drone torques (each drone body FRD)', rows))
    d12, d34 = relative_positions_payload(series)
    for name, title, label, data, axis, target in (
            ('fig09_rel_pos_12.png', 'Drone 1 w.r.t. drone 2 (payload_frd)', 'p_1 - p_2',
             d12, 0, r_x),
            ('fig10_rel_pos_34.png', 'Drone 3 w.r.t. drone 4 (payload_frd)', 'p_3 - p_4',
             d34, 1, r_y)):
        curves = [(label, data, 'C0-')]
        if target is not None:
            ref = np.zeros_like(data)
            ref[:, axis] = float(target)
            curves.insert(0, ('target', ref, 'k--'))
        out.append((name, *_components(title, curves, [f'{a}_B [m]' for a in _AXES])))
    if series.thrust is not None:
        out.append(('thrust.png', 'Drone thrusts', [('T_i [N]', [
            (series.thrust[:, i], f'C{i}-', f'drone {i + 1}', 1.0) for i in range(4)])]))
    return out


def write_figures(series: Union[FlightSeries, Mapping], out_dir, r_x: float = None,
                  r_y: float = None, select: slice = slice(None)) -> list:
    """Write the PNG figures for ``series`` into ``out_dir`` (created if needed).

    Parameters
    ----------
    series : FlightSeries or mapping
        Flight time series (see :class:`payload_bringup.metrics.FlightSeries`).
    out_dir : str or pathlib.Path
        Output directory.
    r_x, r_y : float, optional
        Formation targets [m]; drawn as dashed lines in Figs. 9-10 when given.
    select : slice, optional
        Only these of :func:`figures` (two processes draw one part each).

    Returns
    -------
    list of pathlib.Path
        The files written, in figure order.
    """
    if not isinstance(series, FlightSeries):
        series = FlightSeries.from_mapping(series)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [_page(len(rows)).draw(out / name, series.t, title, rows)
            for name, title, rows in figures(series, r_x, r_y)[select]]


_PAGES: dict = {}


def _page(n_rows: int) -> _Page:
    """The :class:`_Page` of ``n_rows`` axes of this process (made on first use)."""
    if n_rows not in _PAGES:
        _PAGES[n_rows] = _Page(n_rows)
    return _PAGES[n_rows]


def warm() -> None:
    """Make and draw once the pages of the figures (3 axes and 1): fonts, tick labels and
    the PNG encoder loaded, so that the first real figure costs what the others do."""
    import io
    t = np.linspace(0.0, 60.0, 50)
    for n_rows in (3, 1):
        rows = [('warm', [(np.sin(t), 'C0-', 'warm', 1.0)])] * n_rows
        _page(n_rows).draw(io.BytesIO(), t, 'warm', rows)
