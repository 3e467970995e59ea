"""The report of a flight bag: metrics printed, ``report.md`` and the PNG figures.

:func:`report` reads the bag (:func:`payload_bringup.analyze.load_series`), computes the
metrics (:func:`payload_bringup.analyze.flight_metrics`), prints them, and writes the
figures (:mod:`payload_bringup.plots`, equivalents of the paper's Figs. 4-10), the flight
in 3D (:mod:`payload_bringup.animation`: ``flight.gif`` and ``overview3d.png``) and a
markdown report to ``<bag>_report/`` (or ``out_dir``). Its command line is ``fly analyze
BAG`` (and the ``analyze`` console script), in :mod:`payload_bringup.fly`.
``./fly --mode inprocess`` reports from the flight log in memory instead (:func:`report_log`,
:func:`payload_bringup.analyze.log_series`: the series and info the bag would give) while
the bag is being written, its figures drawn by a worker it forked before the flight.
"""
from __future__ import annotations

import contextlib
import pathlib
import sys

from payload_bringup import analyze, metrics, timing_report
from payload_bringup.analyze import BagError
from payload_bringup.bagcontract import PARAMS
from payload_bringup.forked import Forked


def report_dir(bag) -> pathlib.Path:
    """``<bag>_report`` beside the bag folder (or beside the .mcap file, without suffix)."""
    bag = pathlib.Path(bag)
    base = bag.with_suffix('') if bag.is_file() else bag
    return base.parent / f'{base.name}_report'


def _fmt_list(value) -> str:
    if isinstance(value, (list, tuple)):
        return ', '.join(f'{float(v):g}' for v in value)
    return f'{value:g}' if isinstance(value, float) else str(value)


def _summary_lines(series, info: dict, t_from: float) -> list:
    flat = info['params']
    src = PARAMS if info['params_from_bag'] else f'defaults (no {PARAMS})'
    t = series.t
    lines = [
        f'- bag: `{info["bag"]}` (read with {info["reader"]})',
        f'- parameters from: {src}',
        f'- controller: {flat.get("controller")}, seed: {flat.get("seed")}, '
        f'rate: {_fmt_list(flat.get("rate_hz"))} Hz',
        f'- duration: {t[-1] - t[0]:.3f} s recorded (t = {t[0]:.3f} .. {t[-1]:.3f} s, '
        f'{t.size} steps); planned duration_s = {_fmt_list(flat.get("duration_s"))} s',
        f'- masses: payload {_fmt_list(flat.get("payload.mass"))} kg, drones '
        f'{_fmt_list(flat.get("drones.mass"))} kg',
        f'- geometry: link length {_fmt_list(flat.get("link.length"))} m, joint offsets '
        f'd1 = {_fmt_list(flat.get("payload.joint_offset_x"))} m, '
        f'd2 = {_fmt_list(flat.get("payload.joint_offset_y"))} m; formation targets '
        f'r_x = {_fmt_list(flat.get("formation.r_x"))} m, '
        f'r_y = {_fmt_list(flat.get("formation.r_y"))} m',
        f'- settled window: t >= {t_from:g} s ({analyze.T_FROM_S:g} s, or half the flight if '
        'that is shorter)',
    ]
    st = info.get('status')
    if st:
        lines.append(f'- simulator status (last /sim/status): step {st["step"]}, finished '
                     f'{st["finished"]}, reason "{st["reason"]}", command timeouts '
                     f'{st["command_timeouts"]}, rejected messages {st["rejected_messages"]}')
    return lines


def write_markdown(path: pathlib.Path, series, info: dict, m, t_from: float,
                   figures: list) -> pathlib.Path:
    name = pathlib.Path(info['bag']).name
    lines = [f'# Flight report: {name}', '', *_summary_lines(series, info, t_from), '']
    shown = [p for p in figures if p.name in ('flight.gif', 'overview3d.png')]
    if shown:   # payload_bringup.animation: the flight in 3D
        lines += ['## The flight in 3D', '']
        lines += [f'![{p.stem}]({p.name})' for p in shown] + ['']
    lines += ['## Metrics', '', metrics.format_markdown(m).rstrip('\n'), '']
    if series.thrust is not None and series.thrust_applied is not None:
        lines += ['## Actuators: commanded and applied', '',
                  'Max |commanded| (`/drone_<i>/cmd`) and max |applied| (what the rotors '
                  'delivered, `/sim/drone_<i>/applied`) per drone and axis; the time '
                  'saturated is not in the bag (`./fly --mode inprocess` prints it).', '',
                  metrics.actuator_table(metrics.actuator_metrics(
                      series.t, series.thrust, series.torque_body, series.thrust_applied,
                      series.torque_applied, None)), '']
    lines += info.get('timing_lines') or []
    lines += ['## Figures', '']
    lines += [f'- [{p.name}]({p.name})' for p in figures] or ['- none']
    lines += ['', '## Warnings', '']
    lines += [f'- {w}' for w in info['warnings']] or ['- none']
    path.write_text('\n'.join(lines) + '\n')
    return path


def report(bag, figures: bool = True, out_dir=None):
    """Print the metrics of ``bag``, write figures and ``report.md``; return the metrics.

    Output goes to ``out_dir`` (default :func:`report_dir`). Returns None (after a message on
    stderr) when the bag has no usable ground truth. Never raises for a bad bag.
    """
    return report_series(lambda: analyze.load_series(bag), bag, figures, out_dir)


def report_log(log, flat: dict, bag, figures: bool = True, out_dir=None, worker=None):
    """:func:`report` of the bag that ``bagwrite.write_flight(bag, log, flat)`` writes, from
    the flight log in memory (:func:`payload_bringup.analyze.log_series`: the same series
    and info); ``./fly --mode inprocess`` while the bag is being written. ``worker``: see
    :func:`report_series`."""
    return report_series(lambda: analyze.log_series(log, flat, bag), bag, figures, out_dir,
                         worker)


def report_series(load, bag, figures: bool = True, out_dir=None, worker=None):
    """:func:`report` with the ``(series, info)`` of ``load()`` (which may raise BagError);
    ``worker``: a :class:`payload_bringup.forked.Forked` worker warmed by
    :func:`warm_figures` that draws the matplotlib figures (:func:`_figures`)."""
    try:
        series, info = load()
    except (BagError, OSError) as exc:
        _err(f'error: {exc}')
        return None
    t_from = analyze.settled_from(series.t)
    try:
        m = analyze.flight_metrics(series, info, t_from)
    except ValueError as exc:
        _err(f'error: cannot compute metrics: {exc}')
        return None
    for w in info['warnings']:
        _err(f'warning: {w}')
    print(f'analyze: {bag}: {series.t.size} steps, t = {series.t[0]:.3f} .. '
          f'{series.t[-1]:.3f} s; settled window t >= {t_from:g} s')
    print(metrics.format_table(m), end='')
    out = pathlib.Path(out_dir) if out_dir is not None else report_dir(bag)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _err(f'error: cannot create {out}: {exc}')
        return m
    written = _figures(series, info, out, worker) if figures else []
    try:   # the Timing section and the outage figure (payload_bringup.timing_report)
        flat = info['params']
        info['timing_lines'], fig = timing_report.section(
            series, info.get('timing'), float(flat['formation.r_x']),
            float(flat['formation.r_y']), out if figures else None)
        written += [fig] if fig is not None else []
    except Exception as exc:  # noqa: BLE001 - the timing section must not lose the report
        info['warnings'].append(f'timing section failed: {type(exc).__name__}: {exc}')
    path = write_markdown(out / 'report.md', series, info, m, t_from, written)
    _append_radio(path, bag)
    print(f'analyze: report {path}' + (f', {len(written)} figures' if written else ''))
    return m


def _append_radio(path: pathlib.Path, bag) -> None:
    """The radio section (``<bag>_run/radio.json`` of ``./fly --hosts netns``), if any."""
    radio = pathlib.Path(str(bag) + '_run') / 'radio.json'
    if radio.is_file():
        import json
        from payload_bringup import faults
        with open(path, 'a') as f:
            f.write('\n' + '\n'.join(faults.report_lines(json.loads(radio.read_text()))))


# The matplotlib figures in two parts of about equal cost, drawn at once by two processes
# (_write_mpl_parts): the first five 2D figures, then the others and the 3D overview.
MPL_PARTS = (slice(0, 5), slice(5, None))


def _figures(series, info: dict, out, worker=None) -> list:
    """The figures on two cores, their paths: the matplotlib ones (the 2D plots and the 3D
    overview) in ``worker`` (a warm forked child: :func:`_write_mpl_parts`, ``./fly --mode
    inprocess``) or here (:func:`_write_mpl`), and ``flight.gif`` (PIL, :func:`_write_gif`)
    here, or in a forked child (:class:`FigureWorker`) when there is no worker. A failure
    is a warning, never the report's loss."""
    if worker is not None and _call(worker.submit, _write_mpl_parts, series, info,
                                    out)[1] is not None:
        worker = None                    # it has ended: all here (and the GIF in a child)
    if worker is not None:
        gif, gif_error = _call(_write_gif, series, info, out)
        value, error = worker.result()
        parts = list(value) if value is not None else [(None, error)]
    else:
        with FigureWorker(_write_gif, series, info, out) as child:
            parts = [_call(_write_mpl, series, info, out)]
            gif, gif_error = child.result()
    mpl = [p for paths, _e in parts for p in paths or ()]
    errors = [('figures', e) for _p, e in parts] + [('flight.gif', gif_error)]
    for what, error in (pair for pair in errors if pair[1]):
        info['warnings'].append(f'{what} failed: {error}')
        _err(f'warning: {what} failed: {error}')
    return [pathlib.Path(p) for p in mpl + (gif or [])]


def _write_mpl_parts(series, info: dict, out) -> list:
    """``[(paths, error)]`` of each part of :data:`MPL_PARTS`: the last ones in children
    forked here (from the warm worker: its matplotlib and its reused figures, and the
    series, are theirs without a second import or a pickle), the first in this process."""
    with contextlib.ExitStack() as stack:
        others = [stack.enter_context(FigureWorker(_write_mpl, series, info, out, part))
                  for part in MPL_PARTS[1:]]
        first = _call(_write_mpl, series, info, out, MPL_PARTS[0])
        return [first] + [w.result() for w in others]


def _call(fn, *args) -> tuple:
    try:
        return fn(*args), None
    except Exception as exc:  # noqa: BLE001 - a figure failure must not lose the report
        return None, f'{type(exc).__name__}: {exc}'


def _write_mpl(series, info: dict, out, part: slice = slice(None)) -> list:
    """The matplotlib figures: :func:`plots_write` of ``part`` of the 2D figures, and
    ``overview3d.png`` with the last part."""
    flat = info['params']
    paths = plots_write(series, out, float(flat['formation.r_x']),
                        float(flat['formation.r_y']), part)
    if part.stop is None:
        from payload_bringup import animation
        paths.append(animation.write_overview(animation.from_series(series, info),
                                              pathlib.Path(out) / 'overview3d.png'))
    return paths


def _write_gif(series, info: dict, out) -> list:
    from payload_bringup import animation
    return [animation.write_gif(animation.from_series(series, info),
                                pathlib.Path(out) / 'flight.gif')]


def warm_figures() -> None:
    """Import matplotlib and draw once what :func:`_write_mpl` draws (fonts, the reused
    figures of :mod:`payload_bringup.plots`, the 3D axes): the work a forked worker does
    before it is given the figures of a flight."""
    from payload_bringup import animation, plots
    plots.warm()
    animation.warm_overview()


class FigureWorker(Forked):
    """``fn(*args)`` (a list of paths) in a forked child while the caller draws the other
    figures (:class:`payload_bringup.forked.Forked`): the 3D figures and the 2D ones then
    take the longer of the two instead of their sum on two cores.

    ``with FigureWorker(fn, *args) as w: ...; paths, error = w.result()``: ``error`` is None
    or the text of the child's exception (or of its death); leaving the block early (an
    exception, Ctrl-C) ends the child.
    """

    def result(self) -> tuple:
        paths, error = super().result()
        return [pathlib.Path(p) for p in paths or ()], error


def plots_write(series, out_dir, r_x: float, r_y: float, select: slice = slice(None)) -> list:
    """:func:`payload_bringup.plots.write_figures` (imported late: matplotlib is slow)."""
    from payload_bringup import plots
    return plots.write_figures(series, out_dir, r_x=r_x, r_y=r_y, select=select)


def _err(text: str) -> None:
    print(f'analyze: {text}', file=sys.stderr)
