"""``./fly sweep FILE``: many in-process flights from one YAML file, one table, figures.

No ROS here: the file is parsed into :class:`Case` objects (every case's parameters resolved
and checked against :data:`payload_common.params.SCHEMA` before anything flies), each case is
flown by :func:`fly_case` (:func:`payload_bringup.inprocess.run`, then the ground-truth
metrics of ``fly analyze``, :func:`payload_bringup.analyze.flight_metrics`), and the rows
become a CSV and a Markdown table (:func:`write_csv`, :func:`markdown`) and figures
(:func:`figures`). The flights run on a local process pool (``--workers N``) or, with
``--scheduler ADDRESS``, on a Dask distributed cluster (one task per case). A case's row
depends only on its parameters (the noise seed is one of them): the same file gives the same
numbers on either runner, in any order.

The sweep file (YAML; every key optional except that there must be something to fly)::

    name: robustness_matrix          # names the output folder (default: the file's stem)
    params: [extra.yaml]             # ROS 2 parameter files overlaid on payload_transport.yaml
                                     # (paths relative to the sweep file)
    base: {duration_s: 60, seed: 0}  # parameters of every case
    t_from: 10                       # settled window [s] (default: fly analyze's rule,
                                     # 10 s or half the flight if shorter)
    grid:                            # cartesian product (the first key varies slowest)
      controller: [paper, tracking]
    zip:                             # equal-length lists flown side by side (zipped)
      payload.mass: [3.0, 7.0]
      payload.inertia_diag: [0.498, 1.162]
    cases:                           # explicit cases: overrides per case, optional label
      - {label: nominal}
      - {drones.mass: 0.7, drones.inertia_scale: 2.0}
    blocks:                          # alternatives, each a grid / zip / cases (+ label):
      - grid: {drones.mass: [0.7, 1.3]}   # their cases are concatenated
      - cases: [{payload.mass: 8.0}]
    table: [pos_err_rms, formation_err_max]   # metrics of the Markdown table
    figures:                         # one PNG each: metric y against parameter x
      - {x: drones.mass, y: formation_err_max, by: controller}

The cases are the product ``grid x zip x cases x blocks`` (each part that is absent counts
as one empty case; blocks are concatenated), in that order. A parameter may be set by only
one of these parts (within a block too); a case's own value wins over ``base`` and over
``./fly sweep --set`` / ``--duration``. A number given for a list parameter stands for that
number in every element (``drones.mass: 0.7`` is ``[0.7, 0.7, 0.7, 0.7]``).

Errors are :class:`SweepError` and name the place in the file: an unknown parameter lists
the close matches, a bad value gives the schema's own message (type, length, range), a
key given twice in one mapping names its line.

Table columns (:func:`table_rows`): ``case`` (index in the file's order), ``label``, the
value of every swept parameter, ``flew`` (yes: the whole duration), ``t_end_s`` (last step
flown), ``failure`` (why it stopped early, ``FlightLog.failure``), then the metrics
(:func:`metric_columns`: the fields of :class:`payload_bringup.metrics.FlightMetrics`,
tuples split per axis, plus ``formation_err_max`` = the larger of the two formation errors
and ``euler_max`` = the largest settled Euler angle). Empty cells: not computable (e.g. a
flight that stopped before ``t_from``; ``metrics_error`` says why).
"""
from __future__ import annotations

import dataclasses
import functools
import itertools
import pathlib
import time

import yaml
from payload_common import params as pparams

TOP_KEYS = ('name', 'params', 'base', 't_from', 'grid', 'zip', 'cases', 'blocks', 'table',
            'figures')
BLOCK_KEYS = ('label', 'grid', 'zip', 'cases')
FIGURE_KEYS = ('x', 'y', 'by')
AXES_XYZ = ('x', 'y', 'z')
AXES_EULER = ('phi', 'theta', 'psi')
# FlightMetrics fields that are tuples, and the suffixes of their columns
_TUPLE_FIELDS = {'pos_err_rms_axis': AXES_XYZ, 'euler_max_abs': AXES_EULER,
                 'euler_max_abs_all': AXES_EULER}
TABLE_DEFAULT = ('pos_err_rms', 'pos_err_max', 'euler_max', 'formation_err_max', 'q1_err_rms',
                 'torque_abs_max', 'startup_sag')
FIGURE_Y_DEFAULT = 'pos_err_rms'


class SweepError(ValueError):
    """A bad sweep file (the message names the key or value)."""


@functools.lru_cache(maxsize=None)
def metric_columns() -> tuple:
    """The metric columns of the table (module doc; imports numpy, so not at start-up)."""
    from payload_bringup.metrics import FlightMetrics
    cols = []
    for f in dataclasses.fields(FlightMetrics):
        if f.name in _TUPLE_FIELDS:
            cols += [f'{f.name}_{a}' for a in _TUPLE_FIELDS[f.name]]
        else:
            cols.append(f.name)
    return tuple(cols) + ('formation_err_max', 'euler_max')


def metric_unit(column: str) -> str:
    """Unit of a :func:`metric_columns` entry (payload_bringup.metrics.UNITS)."""
    from payload_bringup.metrics import UNITS
    base = {'formation_err_max': 'formation_err_x_max', 'euler_max': 'euler_max_abs'}
    name = base.get(column, column)
    for field, axes in _TUPLE_FIELDS.items():
        if any(name == f'{field}_{a}' for a in axes):
            name = field
    return UNITS[name]


@dataclasses.dataclass(frozen=True)
class Case:
    """One flight: ``index`` in the file's order, ``label``, ``overrides`` (the swept values
    as the schema converted them) and ``flat`` (every parameter, resolved and checked)."""

    index: int
    label: str
    overrides: dict
    flat: dict


@dataclasses.dataclass(frozen=True)
class Figure:
    """Metric column ``y`` against parameter ``x``, one series per value of ``by``."""

    x: str
    y: str
    by: str | None = None


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A parsed sweep file: its cases, the swept parameters (first-appearance order), the
    settled window (None: fly analyze's rule), table metrics and figures."""

    name: str
    cases: tuple
    swept: tuple
    t_from: float | None
    table: tuple
    figures: tuple

    def jobs(self) -> list:
        """The picklable job of every case (:func:`fly_case`)."""
        return [{'index': c.index, 'label': c.label, 'flat': c.flat, 't_from': self.t_from}
                for c in self.cases]


# --- parsing ------------------------------------------------------------------------------

def _close(word: str, options) -> str:
    import difflib      # here: fly imports this module to build its parser
    options = list(options)
    near = difflib.get_close_matches(word, options, n=5, cutoff=0.6)
    last = word.rsplit('.', 1)[-1]
    near += [o for o in options if o.rsplit('.', 1)[-1] == last and o not in near]
    return f'; close matches: {", ".join(near[:6])}' if near else ''


def _check_keys(mapping: dict, allowed, where: str) -> None:
    for key in mapping:
        if key not in allowed:
            raise SweepError(f'{where}: unknown key {key!r}{_close(str(key), allowed)} '
                             f'(allowed: {", ".join(allowed)})')


def check_value(name, value, where: str):
    """``value`` of parameter ``name`` as the schema converts it (a number for a list
    parameter: that number in every element); SweepError naming ``where`` otherwise."""
    if not isinstance(name, str):
        raise SweepError(f'{where}: parameter names are strings, got {name!r}')
    spec = pparams.SCHEMA.get(name)
    if spec is None:
        raise SweepError(f'{where}: unknown parameter {name!r}'
                         f'{_close(name, pparams.SCHEMA)} (see payload_common.params)')
    if isinstance(value, dict):
        raise SweepError(f'{where}: {name!r} expects a value, got a mapping {value!r}')
    if (isinstance(spec.default, list) and spec.default and isinstance(value, (int, float))
            and not isinstance(value, bool)):
        value = [value] * len(spec.default)
    try:
        return spec.check(value)
    except ValueError as exc:
        raise SweepError(f'{where}: {exc}') from None


def _values_list(name, values, where: str) -> list:
    if not isinstance(values, list) or not values:
        raise SweepError(f'{where}: {name!r} must be a non-empty list of values, got '
                         f'{values!r}')
    return [check_value(name, v, f'{where}[{k}]') for k, v in enumerate(values)]


def _mapping(doc, where: str) -> dict:
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise SweepError(f'{where}: expected a mapping, got {doc!r}')
    return doc


def _fmt_value(value) -> str:
    """Short text of a parameter value (labels, Markdown): equal list elements once."""
    if isinstance(value, list):
        if value and all(v == value[0] for v in value):
            return f'{value[0]:g} x{len(value)}'
        return '[' + ', '.join(f'{v:g}' for v in value) + ']'
    if isinstance(value, float):
        return f'{value:g}'
    return str(value)


def _auto_label(over: dict) -> str:
    return ', '.join(f'{k}={_fmt_value(v)}' for k, v in over.items())


def _part(over: dict, label: str | None = None) -> tuple:
    """(label, overrides) of one factor's entry."""
    return (label if label is not None else _auto_label(over)), over


def _grid(doc, where: str) -> list:
    doc = _mapping(doc, where)
    axes = [[(n, v) for v in _values_list(n, vals, f'{where}.{n}')] for n, vals in doc.items()]
    return [_part(dict(combo)) for combo in itertools.product(*axes)]


def _zip(doc, where: str) -> list:
    doc = _mapping(doc, where)
    if not doc:
        return [_part({})]
    cols = {n: _values_list(n, vals, f'{where}.{n}') for n, vals in doc.items()}
    lengths = {n: len(v) for n, v in cols.items()}
    if len(set(lengths.values())) != 1:
        raise SweepError(f'{where}: the lists must have one length, got '
                         + ', '.join(f'{n}: {k}' for n, k in lengths.items()))
    n = next(iter(lengths.values()))
    return [_part({name: cols[name][k] for name in cols}) for k in range(n)]


def _cases(doc, where: str) -> list:
    if doc is None:
        return [_part({})]
    if not isinstance(doc, list) or not doc:
        raise SweepError(f'{where}: expected a non-empty list of cases, got {doc!r}')
    out = []
    for k, entry in enumerate(doc):
        entry = _mapping(entry, f'{where}[{k}]')
        label = entry.get('label')
        if label is not None and not isinstance(label, str):
            raise SweepError(f'{where}[{k}].label: expected a string, got {label!r}')
        over = {n: check_value(n, v, f'{where}[{k}].{n}') for n, v in entry.items()
                if n != 'label'}
        out.append(_part(over, label))
    return out


def _product(factors: list, where: str) -> list:
    """Cases of factors [(name, [(label, over), ...]), ...]; a parameter in one factor only."""
    owner: dict = {}
    for fname, entries in factors:
        for _label, over in entries:
            for key in over:
                if owner.setdefault(key, fname) != fname:
                    raise SweepError(f'{where}: parameter {key!r} is set both in '
                                     f'{owner[key]} and in {fname}')
    out = []
    for combo in itertools.product(*(entries for _f, entries in factors)):
        over, labels = {}, []
        for label, part in combo:
            over.update(part)
            if label:
                labels.append(label)
        out.append((', '.join(labels), over))
    return out


def _block(doc: dict, where: str, allowed=BLOCK_KEYS) -> list:
    _check_keys(doc, allowed, where)
    factors = [(_join(where, 'grid'), _grid(doc.get('grid'), _join(where, 'grid'))),
               (_join(where, 'zip'), _zip(doc.get('zip'), _join(where, 'zip'))),
               (_join(where, 'cases'), _cases(doc.get('cases'), _join(where, 'cases')))]
    out = _product(factors, where or 'sweep')
    label = doc.get('label')
    if label is not None:
        if not isinstance(label, str):
            raise SweepError(f'{_join(where, "label")}: expected a string, got {label!r}')
        out = [(', '.join(x for x in (label, lab) if x), over) for lab, over in out]
    return out


def _join(where: str, key: str) -> str:
    return f'{where}.{key}' if where else key


def _blocks(doc, where: str) -> list:
    if doc is None:
        return [_part({})]
    if not isinstance(doc, list) or not doc:
        raise SweepError(f'{where}: expected a non-empty list of blocks, got {doc!r}')
    out = []
    for k, block in enumerate(doc):
        out += _block(_mapping(block, f'{where}[{k}]'), f'{where}[{k}]')
    return out


def _figures(doc, swept: tuple, where: str = 'figures') -> tuple:
    if doc is None:     # default: the default metric against every swept numeric parameter
        return tuple(Figure(x, FIGURE_Y_DEFAULT, 'controller' if 'controller' in swept
                            and x != 'controller' else None)
                     for x in swept if not isinstance(pparams.SCHEMA[x].default, (str, bool)))
    if not isinstance(doc, list):
        raise SweepError(f'{where}: expected a list of {{x, y, by}} mappings, got {doc!r}')
    out = []
    for k, fig in enumerate(doc):
        w = f'{where}[{k}]'
        fig = _mapping(fig, w)
        _check_keys(fig, FIGURE_KEYS, w)
        for key in ('x', 'by'):
            name = fig.get(key)
            if name is None and key == 'by':
                continue
            if name not in pparams.SCHEMA:
                raise SweepError(f'{w}.{key}: unknown parameter {name!r}'
                                 f'{_close(str(name), pparams.SCHEMA)}')
        y = fig.get('y', FIGURE_Y_DEFAULT)
        if y not in metric_columns():
            raise SweepError(f'{w}.y: unknown metric {y!r}{_close(str(y), metric_columns())} '
                             f'(metrics: {", ".join(metric_columns())})')
        out.append(Figure(fig['x'], y, fig.get('by')))
    return tuple(out)


def parse(doc, param_files=(), extra: dict | None = None, name: str = 'sweep',
          base_dir: pathlib.Path | None = None) -> Sweep:
    """A :class:`Sweep` from the loaded YAML document ``doc`` (module doc).

    ``param_files``: parameter files under the file's own ``params`` (the default
    payload_transport.yaml first); ``extra``: base overrides of the command line
    (``--set``, ``--duration``); ``base_dir``: where the file's ``params`` paths start.
    """
    doc = _mapping(doc, 'sweep file')
    _check_keys(doc, TOP_KEYS, 'sweep file')
    files = list(param_files)
    own = doc.get('params') or []
    if not isinstance(own, list):
        own = [own]
    files += [(base_dir or pathlib.Path('.')) / str(p) for p in own]
    try:
        values: dict = {}
        for path in files:
            values.update(pparams.read_param_file(path))
    except ValueError as exc:
        raise SweepError(f'params: {exc}') from None
    base = {n: check_value(n, v, f'base.{n}')
            for n, v in _mapping(doc.get('base'), 'base').items()}
    base.update({n: check_value(n, v, f'--set {n}') for n, v in (extra or {}).items()})
    t_from = doc.get('t_from')
    if t_from is not None and (isinstance(t_from, bool) or not isinstance(t_from, (int, float))
                               or t_from < 0):
        raise SweepError(f't_from: expected a number of seconds >= 0, got {t_from!r}')
    top = _block({k: doc.get(k) for k in ('grid', 'zip', 'cases')}, '')
    alts = _blocks(doc.get('blocks'), 'blocks')
    rows = _product([('grid/zip/cases', top), ('blocks', alts)], 'sweep file')
    cases, swept = [], {}
    for index, (label, over) in enumerate(rows):
        try:
            flat = pparams.resolve({**values, **base, **over})
        except ValueError as exc:
            raise SweepError(f'case {index} ({label or "base"}): {exc}') from None
        cases.append(Case(index, label or 'base', over, flat))
        swept.update(dict.fromkeys(over))
    swept_t = tuple(swept)
    table = doc.get('table', list(TABLE_DEFAULT))
    if not isinstance(table, list):
        raise SweepError(f'table: expected a list of metric names, got {table!r}')
    for k, col in enumerate(table):
        if col not in metric_columns():
            raise SweepError(f'table[{k}]: unknown metric {col!r}'
                             f'{_close(str(col), metric_columns())}')
    name = doc.get('name', name)
    if not isinstance(name, str) or not name or '/' in name:
        raise SweepError(f'name: expected a file-name-safe string, got {name!r}')
    return Sweep(name, tuple(cases), swept_t, None if t_from is None else float(t_from),
                 tuple(table), _figures(doc.get('figures'), swept_t))


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml's safe loader, except that a key given twice in one mapping is an error (plain
    YAML keeps the last value silently)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _value in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                twice = key in seen
            except TypeError:
                continue    # unhashable: yaml's own error follows
            if twice:
                raise SweepError(f'line {key_node.start_mark.line + 1}: key {key!r} is given '
                                 'twice in one mapping')
            seen.add(key)
        return super().construct_mapping(node, deep)


def load(path, param_files=(), extra: dict | None = None) -> Sweep:
    """:func:`parse` of the YAML file ``path`` (SweepError if unreadable; a key given twice
    in one mapping is an error)."""
    path = pathlib.Path(path)
    try:
        doc = yaml.load(path.read_text(), Loader=_UniqueKeyLoader)
    except (OSError, yaml.YAMLError) as exc:
        raise SweepError(f'cannot read sweep file {path}: {exc}') from None
    except SweepError as exc:
        raise SweepError(f'{path}: {exc}') from None
    return parse(doc, param_files, extra, name=path.stem, base_dir=path.parent)


# --- one flight ---------------------------------------------------------------------------

def metric_values(m) -> dict:
    """``{column: value}`` of :func:`metric_columns` from a FlightMetrics."""
    out = {}
    for field, value in m.as_dict().items():
        if field in _TUPLE_FIELDS:
            for axis, v in zip(_TUPLE_FIELDS[field], value or (None,) * 3):
                out[f'{field}_{axis}'] = v
        else:
            out[field] = value
    form = [v for v in (m.formation_err_x_max, m.formation_err_y_max) if v is not None]
    out['formation_err_max'] = max(form) if form else None
    out['euler_max'] = max(m.euler_max_abs) if m.euler_max_abs else None
    return out


def fly_case(job: dict) -> dict:
    """Fly one case and return its row: ``index``, ``label``, ``steps``, ``t_end_s``,
    ``failure``, ``metrics`` ({column: value}, {} if not computable), ``metrics_error``,
    ``wall_s``. Depends only on ``job`` (no state, no clock in the results but ``wall_s``)."""
    from payload_bringup import analyze, inprocess, metrics
    t0 = time.perf_counter()
    row = {'index': job['index'], 'label': job['label'], 'metrics': {}, 'metrics_error': ''}
    try:
        log = inprocess.run(job['flat'])
    except Exception as exc:  # noqa: BLE001 - one broken case must not end a long sweep
        row.update(steps=0, t_end_s=None, failure=f'crashed: {type(exc).__name__}: {exc}',
                   wall_s=time.perf_counter() - t0)
        return row
    row.update(steps=log.steps, t_end_s=float(log.t[-1]) if log.steps else None,
               failure=log.failure)
    if log.steps:
        try:
            m = analyze.flight_metrics(metrics.series_from_log(log), {'params': job['flat']},
                                       job['t_from'])
            row['metrics'] = metric_values(m)
        except ValueError as exc:
            row['metrics_error'] = str(exc)
    row['wall_s'] = time.perf_counter() - t0
    return row


# --- runners ------------------------------------------------------------------------------

def run_local(jobs: list, workers: int):
    """Rows of ``jobs`` from a pool of ``workers`` spawned processes, as they finish.

    The workers are spawned: a script that calls this must do so under
    ``if __name__ == '__main__':`` (each worker imports the script's main module)."""
    import multiprocessing as mp
    with mp.get_context('spawn').Pool(max(1, min(workers, len(jobs)))) as pool:
        yield from pool.imap_unordered(fly_case, jobs)


def run_dask(jobs: list, address):
    """Rows of ``jobs`` from the Dask distributed scheduler at ``address`` (or a Client's
    ``cluster``), one task per case, as they finish. Needs payload_bringup importable on the
    workers (the same environment)."""
    from dask.distributed import Client, as_completed
    with Client(address) as client:
        futures = [client.submit(fly_case, job, pure=False) for job in jobs]
        for fut in as_completed(futures):
            yield fut.result()


def run(sweep: Sweep, workers: int = 2, scheduler=None, progress: bool = True,
        order=None) -> list:
    """Fly every case (``order``: the indices to submit, default file order) and return the
    rows sorted by case index."""
    from payload_bringup import progress as bar
    jobs = sweep.jobs()
    if order is not None:
        jobs = [jobs[i] for i in order]
    rows = run_dask(jobs, scheduler) if scheduler is not None else run_local(jobs, workers)
    out = []
    for row in bar.items(rows, total=len(jobs), desc='flights', enabled=progress):
        out.append(row)
        if progress:
            end = '-' if row['t_end_s'] is None else f"{row['t_end_s']:.2f}"
            bar.write(f"  case {row['index']:3d} {row['label'][:50]:50s} t_end {end} s "
                      f"({row['wall_s']:.1f} s wall) {row['failure']}")
    return sorted(out, key=lambda r: r['index'])


# --- outputs ------------------------------------------------------------------------------

def table_rows(sweep: Sweep, rows: list) -> list:
    """One dict per case (columns of the module doc), in case order."""
    by_index = {r['index']: r for r in rows}
    out = []
    for case in sweep.cases:
        r = by_index[case.index]
        full = r['t_end_s'] is not None and not r['failure']
        rec = {'case': case.index, 'label': case.label}
        rec.update({n: case.flat[n] for n in sweep.swept})
        rec.update(flew='yes' if full else 'no', t_end_s=r['t_end_s'], failure=r['failure'],
                   metrics_error=r['metrics_error'])
        rec.update({c: r['metrics'].get(c) for c in metric_columns()})
        out.append(rec)
    return out


def _csv_cell(value) -> str:
    if value is None:
        return ''
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return ' '.join(repr(v) for v in value)
    return str(value)


def csv_text(sweep: Sweep, rows: list) -> str:
    """The results as CSV (every column; floats in full precision, lists space-separated)."""
    import csv
    import io
    recs = table_rows(sweep, rows)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator='\n')
    cols = list(recs[0]) if recs else []
    writer.writerow(cols)
    for rec in recs:
        writer.writerow([_csv_cell(rec[c]) for c in cols])
    return buf.getvalue()


def markdown(sweep: Sweep, rows: list) -> str:
    """Markdown table: case, label, swept parameters, flew, t_end, the table metrics, note."""
    recs = table_rows(sweep, rows)
    head = (['case', 'label'] + list(sweep.swept) + ['flew?', 't_end [s]']
            + [f'{c} [{metric_unit(c)}]' for c in sweep.table] + ['note'])
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for rec in recs:
        note = rec['failure'] or rec['metrics_error']
        end = '-' if rec['t_end_s'] is None else f"{rec['t_end_s']:.2f}"
        cells = ([str(rec['case']), rec['label']] + [_fmt_value(rec[n]) for n in sweep.swept]
                 + [rec['flew'], end]
                 + ['-' if rec[c] is None else f'{rec[c]:.4g}' for c in sweep.table] + [note])
        lines.append('| ' + ' | '.join(c.replace('|', '\\|') for c in cells) + ' |')
    return '\n'.join(lines) + '\n'


def _x_value(value):
    """A number to plot for a parameter value (equal list elements: that element)."""
    if isinstance(value, list):
        return value[0] if value and all(v == value[0] for v in value) else None
    return value


def figures(sweep: Sweep, rows: list, out_dir) -> list:
    """One PNG per :class:`Figure` in ``out_dir``; returns the paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    recs = table_rows(sweep, rows)
    paths = []
    for fig in sweep.figures:
        groups: dict = {}
        skipped = 0
        for case, rec in zip(sweep.cases, recs):
            x, y = _x_value(case.flat[fig.x]), rec[fig.y]
            if x is None or y is None:
                skipped += 1
                continue
            key = _fmt_value(case.flat[fig.by]) if fig.by else ''
            groups.setdefault(key, []).append((x, y))
        f, ax = plt.subplots(figsize=(6.0, 4.0))
        for key, pts in groups.items():
            pts.sort(key=lambda p: (str(type(p[0])), p[0]))
            ax.plot([p[0] for p in pts], [p[1] for p in pts], 'o',
                    label=f'{fig.by}={key}' if fig.by else None)
        ax.set_xlabel(fig.x)
        ax.set_ylabel(f'{fig.y} [{metric_unit(fig.y)}]')
        title = f'{sweep.name}: {fig.y} against {fig.x}'
        if skipped:
            title += f' ({skipped} cases not shown)'
        ax.set_title(title, fontsize=9)
        if fig.by and groups:
            ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        f.tight_layout()
        path = pathlib.Path(out_dir) / f'{fig.y}_vs_{fig.x}.png'
        f.savefig(path, dpi=100)
        plt.close(f)
        paths.append(path)
    return paths


def write_outputs(sweep: Sweep, rows: list, out_dir, with_figures: bool = True) -> list:
    """``results.csv``, ``results.md`` and the figures in ``out_dir``; returns the paths."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'results.csv').write_text(csv_text(sweep, rows))
    md = (f'# Sweep {sweep.name}\n\n{len(sweep.cases)} in-process flights; metrics from '
          'ground truth (payload_bringup.metrics), settled window '
          + ('fly analyze\'s (10 s, or half the flight if shorter)' if sweep.t_from is None
             else f't >= {sweep.t_from:g} s') + '.\n\n' + markdown(sweep, rows))
    (out / 'results.md').write_text(md)
    paths = [out / 'results.csv', out / 'results.md']
    if with_figures:
        paths += figures(sweep, rows, out)
    return paths


# --- command line (fly sweep) -------------------------------------------------------------

DESCRIPTION = ('Fly many in-process flights from a YAML sweep file (grids, zipped lists, '
               'explicit cases of any parameter), on a local process pool or a Dask '
               'cluster; write results.csv, results.md and figures.')


def add_arguments(parser):
    """The options of ``fly sweep``."""
    parser.add_argument('file', help='sweep file (YAML; format: README, payload_bringup.sweep)')
    parser.add_argument('--workers', type=int, default=2, metavar='N',
                        help='local worker processes (without --scheduler)')
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='run on this Dask distributed scheduler (e.g. '
                             'tcp://10.0.0.5:8786), one task per case, instead of the local '
                             'pool')
    parser.add_argument('--out', default=None, metavar='DIR',
                        help='output folder (default: out/sweep_<name>_<time>)')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='duration_s of every case that does not set its own')
    parser.add_argument('--t-from', type=float, default=None, metavar='S',
                        help="start of the settled window [s], instead of the file's t_from")
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='a base parameter of every case that does not set its own')
    parser.add_argument('--list', action='store_true',
                        help='print the cases and exit (nothing flies)')
    parser.add_argument('--no-figures', action='store_true', help='skip the figures')
    parser.add_argument('--quiet', action='store_true', help='no progress bar nor lines')
    return parser


def main(args, param_files, extra: dict, default_out) -> int:
    """``fly sweep``: 0 every case flew its whole duration, 1 some stopped early (the table
    lists them), 2 bad file or usage (or an unreachable Dask scheduler), 130 interrupted."""
    import sys
    if args.duration is not None:
        extra = {**extra, 'duration_s': args.duration}
    try:
        if args.workers < 1:
            raise SweepError(f'--workers: expected >= 1, got {args.workers}')
        sweep = load(args.file, param_files, extra)
        if args.t_from is not None:
            if args.t_from < 0:
                raise SweepError(f'--t-from: expected >= 0, got {args.t_from}')
            sweep = dataclasses.replace(sweep, t_from=args.t_from)
    except (SweepError, ValueError) as exc:
        print(f'fly sweep: error: {exc}', file=sys.stderr)
        return 2
    if args.list:
        for c in sweep.cases:
            print(f'{c.index:4d}  {c.label}')
        print(f'{len(sweep.cases)} cases; swept: {", ".join(sweep.swept) or "nothing"}')
        return 0
    out = pathlib.Path(args.out) if args.out else pathlib.Path(default_out(sweep.name))
    if out.exists() and any(out.iterdir()):
        print(f'fly sweep: error: output folder {out} exists and is not empty', file=sys.stderr)
        return 2
    where = f'Dask scheduler {args.scheduler}' if args.scheduler else f'{args.workers} workers'
    if not args.quiet:
        print(f'fly sweep: {len(sweep.cases)} flights of {sweep.name} on {where}',
              file=sys.stderr)
    t0 = time.perf_counter()
    try:
        rows = run(sweep, args.workers, args.scheduler, progress=not args.quiet)
    except KeyboardInterrupt:
        print('fly sweep: interrupted (no table written)', file=sys.stderr)
        return 130
    except ImportError as exc:
        print(f'fly sweep: error: --scheduler needs dask.distributed ({exc}); it is in '
              'requirements.lock', file=sys.stderr)
        return 2
    except (OSError, TimeoutError) as exc:
        if args.scheduler is None:
            raise
        print(f'fly sweep: error: Dask scheduler {args.scheduler}: {type(exc).__name__}: '
              f'{exc}', file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    paths = write_outputs(sweep, rows, out, with_figures=not args.no_figures)
    print(markdown(sweep, rows))
    failed = [r for r in rows if r['failure']]
    print(f'{len(rows)} flights in {wall:.1f} s wall on {where}; {len(failed)} stopped early; '
          f'wrote {", ".join(str(p) for p in paths)}')
    return 1 if failed else 0
