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


def _new_figure(n_rows: int, title: str) -> Figure:
    fig = Figure(figsize=(8.0, 2.3 * n_rows + 0.6), dpi=_DPI)
    FigureCanvasAgg(fig)
    fig.suptitle(title)
    return fig


def _finish(fig: Figure, axes, path: pathlib.Path) -> pathlib.Path:
    axes[-1].set_xlabel('time [s]')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc='upper right', fontsize='small')
    fig.tight_layout()
    fig.savefig(path)
    return path


def _components(series: FlightSeries, path, title, curves, ylabels):
    """One subplot per component; ``curves`` = [(label, (N, 3) array or None, style)]."""
    fig = _new_figure(3, title)
    axes = fig.subplots(3, 1, sharex=True)
    for k, ax in enumerate(axes):
        for label, data, style in curves:
            if data is not None:
                ax.plot(series.t, data[:, k], style, label=label, linewidth=1.2)
        ax.set_ylabel(ylabels[k])
    return _finish(fig, axes, path)


def write_figures(series: Union[FlightSeries, Mapping], out_dir, r_x: float = None,
                  r_y: float = None) -> list:
    """Write the PNG figures for ``series`` into ``out_dir`` (created if needed).

    Parameters
    ----------
    series : FlightSeries or mapping
        Flight time series (see :class:`payload_bringup.metrics.FlightSeries`).
    out_dir : str or pathlib.Path
        Output directory.
    r_x, r_y : float, optional
        Formation targets [m]; drawn as dashed lines in Figs. 9-10 when given.

    Returns
    -------
    list of pathlib.Path
        The files written, in figure order.
    """
    if not isinstance(series, FlightSeries):
        series = FlightSeries.from_mapping(series)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []

    paths.append(_components(
        series, out / 'fig04_payload_position.png', 'Payload position (world_ned)',
        [('reference', series.pos_ref_world, 'k--'), ('actual', series.pos_world, 'C0-')],
        [f'{a}_o [m]' for a in _AXES]))

    euler = so3.rot_to_euler_zyx(series.rot_world_payload())
    paths.append(_components(
        series, out / 'fig05_payload_euler.png', 'Payload orientation (Z-Y-X Euler angles)',
        [('payload', euler, 'C0-')], ['phi [rad]', 'theta [rad]', 'psi [rad]']))

    if series.q1_world is not None:
        paths.append(_components(
            series, out / 'fig06_q1.png', 'Link 1 unit vector q_1 (world_ned)',
            [('desired', series.q1_des_world, 'k--'), ('actual', series.q1_world, 'C0-'),
             ('estimated', series.q1_est_world, 'C1:')],
            [f'q_1({k + 1}) [-]' for k in range(3)]))

    if series.dq1_world is not None:
        paths.append(_components(
            series, out / 'fig07_dq1.png', 'Link 1 rate dq_1 (world_ned)',
            [('actual', series.dq1_world, 'C0-'), ('estimated', series.dq1_est_world, 'C1:')],
            [f'dq_1({k + 1}) [1/s]' for k in range(3)]))

    if series.torque_body is not None:
        fig = _new_figure(3, 'Drone torques (each drone body FRD)')
        axes = fig.subplots(3, 1, sharex=True)
        for k, ax in enumerate(axes):
            for i in range(4):
                ax.plot(series.t, series.torque_body[:, i, k], f'C{i}-', linewidth=1.0,
                        label=f'drone {i + 1} commanded')
                if series.torque_applied is not None:
                    ax.plot(series.t, series.torque_applied[:, i, k], f'C{i}--',
                            linewidth=0.8, label=f'drone {i + 1} applied')
            ax.set_ylabel(f'tau_{_AXES[k]} [N m]')
        paths.append(_finish(fig, axes, out / 'fig08_torques.png'))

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
        paths.append(_components(series, out / name, title, curves,
                                 [f'{a}_B [m]' for a in _AXES]))

    if series.thrust is not None:
        fig = _new_figure(1, 'Drone thrusts')
        ax = fig.subplots(1, 1)
        for i in range(4):
            ax.plot(series.t, series.thrust[:, i], f'C{i}-', linewidth=1.0,
                    label=f'drone {i + 1}')
        ax.set_ylabel('T_i [N]')
        paths.append(_finish(fig, [ax], out / 'thrust.png'))
    return paths
