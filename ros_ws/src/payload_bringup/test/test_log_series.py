"""analyze.log_series (the in-process report, from the flight log in memory) equals
analyze.load_series of the bag that bagwrite.write_flight writes of the same log: every
series field and every info entry, so the two cannot drift."""
import dataclasses

import numpy as np
from payload_bringup import analyze, bagwrite, fly, inprocess
from payload_common import params
import pytest
import synthetic_flight

# info entries that only the bag reader has (how the bag was read)
READER_ONLY = {'reader', 'files'}


@pytest.fixture(scope='module')
def flown():
    """A short real in-process flight (rotor model on, its last step not integrated)."""
    flat = params.load_files([fly.default_params_file()], {'duration_s': 0.6, 'seed': 3})
    return inprocess.run(flat), flat


def _synthetic():
    flat = params.defaults()
    flat.update({'link.length': 2.5, 'formation.r_x': 2.9})
    return synthetic_flight.synthetic_log(123, flat=flat), flat


def assert_same(got, want, path=''):
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), path
        for k in want:
            assert_same(got[k], want[k], f'{path}.{k}')
    elif isinstance(want, (np.ndarray, list, tuple)) and not isinstance(want, str):
        if isinstance(want, np.ndarray) or (want and isinstance(want[0], (float, int))):
            np.testing.assert_array_equal(np.asarray(got), np.asarray(want), err_msg=path)
        else:
            assert len(got) == len(want), path
            for j, (g, w) in enumerate(zip(got, want)):
                assert_same(g, w, f'{path}[{j}]')
    else:
        assert got == want, path


@pytest.mark.parametrize('which', ['flown', 'synthetic', 'head'])
def test_log_series_equals_the_bag_read_back(which, flown, tmp_path):
    log, flat = flown if which == 'flown' else _synthetic()
    if which == 'head':
        log = log.head(41)
    bag = tmp_path / 'bag'
    counts = bagwrite.write_flight(bag, log, flat)
    want, want_info = analyze.load_series(bag)
    got, got_info = analyze.log_series(log, flat, bag)
    for f in dataclasses.fields(want):
        w, g = getattr(want, f.name), getattr(got, f.name)
        if w is None:
            assert g is None, f.name
        else:
            assert g.shape == w.shape, f.name
            np.testing.assert_array_equal(g, w, err_msg=f.name)   # bit for bit (float64 CDR)
    assert got_info['reader'] == 'flight log' and want_info['reader'] == 'rosbag2'
    assert got_info['topics'] == counts
    assert_same({k: v for k, v in got_info.items() if k not in READER_ONLY},
                {k: v for k, v in want_info.items() if k not in READER_ONLY})


def test_the_comparison_sees_a_changed_value(flown, tmp_path):
    """The check above can fail: a log changed after writing differs from its bag."""
    log, flat = flown
    bag = tmp_path / 'bag'
    bagwrite.write_flight(bag, log, flat)
    want, _ = analyze.load_series(bag)
    changed = dataclasses.replace(log, thrust=log.thrust + 1e-12)
    got, _ = analyze.log_series(changed, flat, bag)
    with pytest.raises(AssertionError):
        np.testing.assert_array_equal(got.thrust, want.thrust)


def test_a_log_without_steps_has_no_ground_truth(flown, tmp_path):
    log, flat = flown
    bagwrite.write_flight(tmp_path / 'bag', log.head(0), flat)
    with pytest.raises(analyze.BagError, match='no /sim/payload/odom'):
        analyze.load_series(tmp_path / 'bag')
    with pytest.raises(analyze.BagError, match='no /sim/payload/odom'):
        analyze.log_series(log.head(0), flat, tmp_path / 'bag')
