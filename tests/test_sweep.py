"""``./fly sweep`` (payload_bringup.sweep): the file format and its errors, the local pool and
a two-worker Dask cluster against flying each case directly, the CSV / Markdown outputs.

Flights are 0.2 s (41 steps at 200 Hz, t = 0 included); the settled window is fly analyze's
rule (half of such a short flight) unless a test sets ``t_from``.
"""
import csv
import io
import pathlib
import random

import numpy as np
import pytest
import yaml
from payload_bringup import analyze, fly, inprocess, metrics, sweep
from payload_common import params

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT = ROOT / 'ros_ws' / 'src' / 'payload_bringup' / 'config' / 'payload_transport.yaml'
MATRIX = ROOT / 'ros_ws' / 'src' / 'payload_bringup' / 'sweeps' / 'robustness_matrix.yaml'
DURATION = 0.2

# 2 x 2: payload mass x noise seed (the relative-position noise is on by default, so the seed
# changes every number); four different flights
GRID = {'base': {'duration_s': DURATION}, 'grid': {'payload.mass': [4.0, 6.0], 'seed': [1, 2]}}


def parse(doc, **kw):
    return sweep.parse(yaml.safe_load(doc) if isinstance(doc, str) else doc, [DEFAULT], **kw)


def direct_row(flat: dict) -> dict:
    """One case flown here with inprocess.run on parameters built independently."""
    log = inprocess.run(flat)
    m = analyze.flight_metrics(metrics.series_from_log(log), {'params': flat})
    return {'steps': log.steps, 't_end_s': float(log.t[-1]), 'failure': log.failure,
            'metrics': sweep.metric_values(m), 'log': log}


def strip_wall(rows):
    return [{k: v for k, v in r.items() if k != 'wall_s'} for r in rows]


# --- file format --------------------------------------------------------------------------

def test_grid_zip_cases_and_blocks_give_the_documented_cases():
    s = parse({'base': {'duration_s': 1.0, 'seed': 4},
               'grid': {'controller': ['paper', 'tracking'], 'payload.mass': [4.0, 6.0]},
               'blocks': [{'zip': {'drones.mass': [0.8, 1.2], 'drones.inertia_scale': [0.5, 2]}},
                          {'cases': [{'label': 'heavy payload J', 'payload.inertia_diag':
                                      [1.0, 1.0, 1.2]}]}]})
    assert len(s.cases) == 2 * 2 * 3
    assert [c.index for c in s.cases] == list(range(12))
    assert s.swept == ('controller', 'payload.mass', 'drones.mass', 'drones.inertia_scale',
                       'payload.inertia_diag')
    first, second, third = s.cases[:3]
    assert first.overrides == {'controller': 'paper', 'payload.mass': 4.0,
                               'drones.mass': [0.8] * 4, 'drones.inertia_scale': [0.5] * 4}
    assert second.overrides['drones.mass'] == [1.2] * 4
    assert third.label == 'controller=paper, payload.mass=4, heavy payload J'
    assert s.cases[3].overrides['payload.mass'] == 6.0          # grid: last key fastest
    assert s.cases[6].overrides['controller'] == 'tracking'     # first key slowest
    # every case's parameters are those of `fly --set ...` with the same values
    for c in s.cases:
        want = params.load_files([DEFAULT], {'duration_s': 1.0, 'seed': 4, **c.overrides})
        assert c.flat == want
    assert s.cases[0].flat['seed'] == 4 and s.cases[0].flat['formation.r_x'] == 3.0
    assert s.t_from is None and s.table == sweep.TABLE_DEFAULT


def test_case_values_win_over_base_and_command_line():
    s = parse({'base': {'seed': 1, 'duration_s': 5.0}, 'cases': [{}, {'seed': 9}]},
              extra={'duration_s': 0.5, 'seed': 3})
    assert [c.flat['seed'] for c in s.cases] == [3, 9]
    assert [c.flat['duration_s'] for c in s.cases] == [0.5, 0.5]
    assert s.cases[0].label == 'base' and s.cases[1].label == 'seed=9'


def load_tool(name: str):
    import importlib.util
    import sys
    sys.path.insert(0, str(ROOT / 'tools'))     # compare.py imports robustness.py
    try:
        spec = importlib.util.spec_from_file_location(name, ROOT / 'tools' / f'{name}.py')
        tool = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(tool)
    finally:
        sys.path.remove(str(ROOT / 'tools'))
    return tool


def test_the_robustness_matrix_file_is_the_tools_matrix():
    tool = load_tool('robustness')
    s = sweep.load(MATRIX, [DEFAULT])
    want = [params.load_files([tool.YAML], {'controller': ctrl, 'duration_s': 60.0, 'seed': 0,
                                            **over})
            for ctrl in ('paper', 'tracking') for _label, over in tool.cases()]
    assert [c.flat for c in s.cases] == want
    assert s.t_from == tool.T_FROM


def test_the_comparison_file_is_the_tools_comparison():
    tool = load_tool('compare')
    s = sweep.load(MATRIX.parent / 'comparison.yaml', [DEFAULT])
    cases = tool.robustness.cases()
    want = [params.load_files([tool.robustness.YAML], {'controller': c, 'duration_s': 60.0,
                                                       'seed': 0, **cases[i][1]})
            for i in range(len(cases)) for c in tool.CONFIGS]      # the tool's job order
    assert [c.flat for c in s.cases] == want
    assert s.t_from == tool.T_FROM


@pytest.mark.parametrize('doc, words', [
    ({'grid': {'drones.mas': [1.0]}}, ["grid.drones.mas", "unknown parameter 'drones.mas'",
                                       'close matches: drones.mass']),
    ({'cases': [{'mass': 2.0}]}, ["cases[0].mass", 'payload.mass', 'drones.mass']),
    ({'base': {'payload.mass': -1.0}}, ['base.payload.mass', 'out of its allowed range']),
    ({'grid': {'payload.mass': [5.0, 'heavy']}}, ['grid.payload.mass[1]', 'must be float']),
    ({'zip': {'drones.mass': [[1.0, 1.0]]}}, ['zip.drones.mass[0]', 'must have 4 elements']),
    ({'grid': {'controller': ['paper', 'pid']}}, ['grid.controller[1]', 'must be one of']),
    ({'grid': {'seed': 3}}, ['grid.seed', 'non-empty list of values']),
    ({'zip': {'seed': [1, 2], 'payload.mass': [4.0]}}, ['zip: the lists must have one length',
                                                        'seed: 2', 'payload.mass: 1']),
    ({'grid': {'seed': [1]}, 'cases': [{'seed': 2}]}, ["'seed' is set both in grid and in "
                                                       'cases']),
    ({'grid': {'seed': [1]}, 'blocks': [{'zip': {'seed': [2]}}]}, ["'seed'", 'blocks']),
    ({'grd': {'seed': [1]}}, ["unknown key 'grd'", 'close matches: grid']),
    ({'blocks': [{'grid': {'seed': [1]}, 'cas': []}]}, ["blocks[0]: unknown key 'cas'"]),
    ({'table': ['pos_err_rmss']}, ["table[0]: unknown metric 'pos_err_rmss'", 'pos_err_rms']),
    ({'figures': [{'x': 'payload.mas', 'y': 'pos_err_rms'}]}, ['figures[0].x', 'payload.mass']),
    ({'figures': [{'x': 'seed', 'y': 'formation'}]}, ['figures[0].y', 'unknown metric']),
    ({'t_from': -1}, ['t_from', '>= 0']),
    ({'cases': [{'label': 3}]}, ['cases[0].label', 'string']),
    ('[1, 2]', ['sweep file: expected a mapping']),
])
def test_errors_name_the_bad_key_or_value(doc, words):
    with pytest.raises(sweep.SweepError) as exc:
        parse(doc)
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_a_bad_value_is_the_schemas_own_error():
    with pytest.raises(ValueError) as want:
        params.SCHEMA['drones.inertia_scale'].check([0.5, 0.5, 0.5, -2.0])
    with pytest.raises(sweep.SweepError) as got:
        parse({'cases': [{'drones.inertia_scale': [0.5, 0.5, 0.5, -2.0]}]})
    assert str(got.value) == f'cases[0].drones.inertia_scale: {want.value}'


def test_unreadable_file(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('grid: {seed: [1, 2}\n')
    with pytest.raises(sweep.SweepError, match='cannot read sweep file'):
        sweep.load(bad, [DEFAULT])
    with pytest.raises(sweep.SweepError, match='cannot read sweep file'):
        sweep.load(tmp_path / 'missing.yaml', [DEFAULT])
    twice = tmp_path / 'twice.yaml'
    twice.write_text('base: {seed: 1}\ngrid:\n  payload.mass: [4.0]\n  payload.mass: [6.0]\n')
    with pytest.raises(sweep.SweepError, match="line 4: key 'payload.mass' is given twice"):
        sweep.load(twice, [DEFAULT])
    # anchors and aliases still work (sweeps/comparison.yaml uses them)
    ok = tmp_path / 'alias.yaml'
    ok.write_text('blocks:\n  - cases: &c [{seed: 1}, {seed: 2}]\n  - cases: *c\n')
    assert [c.flat['seed'] for c in sweep.load(ok, [DEFAULT]).cases] == [1, 2, 1, 2]


def test_fly_sweep_command_line(tmp_path, capsys):
    path = tmp_path / 'two.yaml'
    path.write_text(yaml.safe_dump(GRID))
    assert fly.main(['sweep', str(path), '--list']) == fly.EXIT_OK
    out = capsys.readouterr().out
    assert '4 cases; swept: payload.mass, seed' in out and 'payload.mass=6, seed=2' in out
    assert fly.main(['sweep', str(path), '--set', 'payload.mas=3', '--list']) == fly.EXIT_USAGE
    assert "unknown parameter 'payload.mas'" in capsys.readouterr().err
    assert fly.main(['sweep', str(path), '--workers', '0']) == fly.EXIT_USAGE
    assert '--workers' in capsys.readouterr().err
    help_text = fly.build_parser().format_help()
    assert 'sweep' in help_text and 'Dask' in help_text


# --- flights ------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def grid_sweep():
    return parse(GRID)


@pytest.fixture(scope='module')
def direct(grid_sweep):
    """The four cases flown one by one here, parameters built as `fly --set` builds them."""
    return [direct_row(params.load_files([DEFAULT], {'duration_s': DURATION, **c.overrides}))
            for c in grid_sweep.cases]


@pytest.fixture(scope='module')
def pool_rows(grid_sweep):
    return sweep.run(grid_sweep, workers=2, progress=False)


def test_local_pool_gives_the_numbers_of_direct_flights(grid_sweep, pool_rows, direct):
    assert [r['index'] for r in pool_rows] == [0, 1, 2, 3]
    for case, row, want in zip(grid_sweep.cases, pool_rows, direct):
        assert row['label'] == case.label
        assert row['steps'] == want['steps'] == 41 and row['failure'] == ''
        assert row['t_end_s'] == want['t_end_s']
        assert row['metrics'] == want['metrics']            # exactly: same flight, same code
        # one metric recomputed here from the log, independently of payload_bringup.metrics
        log = want['log']
        sel = log.t >= 0.5 * log.t[-1]
        err = log.pos[sel] - log.ref_pos[sel]
        assert row['metrics']['pos_err_rms'] == pytest.approx(
            np.sqrt(np.mean(np.sum(err * err, axis=1))), rel=1e-12)
    # four different flights: a row given to the wrong case would show
    values = [r['metrics']['pos_err_rms'] for r in pool_rows]
    assert len(set(values)) == 4


def test_shuffled_submission_maps_each_result_to_its_case(grid_sweep, pool_rows):
    order = list(range(len(grid_sweep.cases)))
    random.Random(5).shuffle(order)
    assert order != sorted(order)
    rows = sweep.run(grid_sweep, workers=2, progress=False, order=order)
    assert strip_wall(rows) == strip_wall(pool_rows)
    # the table puts every row on its own case whatever order the rows come in
    shuffled = [pool_rows[i] for i in order]
    assert sweep.table_rows(grid_sweep, shuffled) == sweep.table_rows(grid_sweep, pool_rows)


def test_dask_cluster_of_two_workers_gives_identical_results(grid_sweep, pool_rows):
    distributed = pytest.importorskip('dask.distributed')
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  host='127.0.0.1', dashboard_address=None) as cluster:
        rows = sweep.run(grid_sweep, scheduler=cluster.scheduler_address, progress=False)
    assert strip_wall(rows) == strip_wall(pool_rows)
    assert sweep.csv_text(grid_sweep, rows) == sweep.csv_text(grid_sweep, pool_rows)


def test_csv_and_markdown_outputs(grid_sweep, pool_rows, tmp_path):
    # a fifth, made-up row of a flight that stopped early, as fly_case reports one
    stopped = {'index': 4, 'label': 'stopped', 'steps': 7, 't_end_s': 0.03,
               'failure': 'step 7 (t = 0.035 s): diverged', 'metrics': {},
               'metrics_error': 't_from: no samples', 'wall_s': 0.1}
    case = sweep.Case(4, 'stopped', {'seed': 3}, dict(grid_sweep.cases[0].flat, seed=3))
    s = sweep.Sweep(grid_sweep.name, grid_sweep.cases + (case,), grid_sweep.swept, None,
                    grid_sweep.table, grid_sweep.figures)
    rows = pool_rows + [stopped]
    paths = sweep.write_outputs(s, rows, tmp_path / 'out')
    names = {p.name for p in paths}
    assert {'results.csv', 'results.md', 'pos_err_rms_vs_payload.mass.png',
            'pos_err_rms_vs_seed.png'} <= names
    assert all(p.stat().st_size > 0 for p in paths)
    table = list(csv.DictReader(io.StringIO((tmp_path / 'out' / 'results.csv').read_text())))
    assert len(table) == 5
    for rec, row, c in zip(table, rows, s.cases):
        assert int(rec['case']) == c.index and rec['label'] == c.label
        assert float(rec['payload.mass']) == c.flat['payload.mass']
        assert int(rec['seed']) == c.flat['seed']
        for col in sweep.metric_columns():
            want = row['metrics'].get(col)
            assert (rec[col] == '') if want is None else (float(rec[col]) == want), col
    assert table[4]['flew'] == 'no' and table[4]['failure'] == stopped['failure']
    assert table[4]['t_end_s'] == '0.03' and table[4]['pos_err_rms'] == ''
    assert table[0]['flew'] == 'yes' and table[0]['failure'] == ''
    md = (tmp_path / 'out' / 'results.md').read_text().splitlines()
    head = next(line for line in md if line.startswith('| case |'))
    assert '| payload.mass | seed | flew? | t_end [s] | pos_err_rms [m] |' in head
    body = [line for line in md if line.startswith('| ') and line != head]
    assert len(body) == 5
    assert body[4].startswith('| 4 | stopped | 4 | 3 | no | 0.03 | - |')
    assert body[4].endswith('| step 7 (t = 0.035 s): diverged |')
    assert f"| {pool_rows[1]['metrics']['pos_err_rms']:.4g} |" in body[1]


def test_metrics_not_computable_are_reported(tmp_path):
    s = parse({'base': {'duration_s': 0.05}, 't_from': 1.0, 'cases': [{}]})
    row = sweep.fly_case(s.jobs()[0])
    assert row['failure'] == '' and row['t_end_s'] == pytest.approx(0.05)
    assert row['metrics'] == {} and 'no samples at t >= 1.0 s' in row['metrics_error']
    text = sweep.markdown(s, [row])
    assert 'no samples at t >= 1.0 s' in text


def test_a_case_that_crashes_is_a_row_not_the_end_of_the_sweep():
    s = parse({'base': {'duration_s': 0.05}, 'cases': [{}]})
    job = s.jobs()[0]
    job['flat'] = dict(job['flat'], rate_hz='fast')   # what parse() would never let through
    row = sweep.fly_case(job)
    assert row['failure'].startswith('crashed: ValueError:') and 'rate_hz' in row['failure']
    assert row['t_end_s'] is None and row['metrics'] == {}
    assert sweep.table_rows(s, [row])[0]['flew'] == 'no'
