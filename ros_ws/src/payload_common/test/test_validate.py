"""payload_common.validate: the one home of the cores' argument checks."""
import numpy as np
from payload_common import validate
import pytest


@pytest.mark.parametrize('fn, good, bad', [
    (validate.positive, [1e-300, 2, 3.5], [0.0, -1.0, float('nan'), float('inf'), True, 'x']),
    (validate.nonnegative, [0.0, 2.0], [-1e-300, float('nan'), float('-inf'), None]),
    (validate.finite, [-3.0, 0.0], [float('nan'), float('inf'), 'a']),
])
def test_scalars(fn, good, bad):
    for v in good:
        assert fn('x_m', v) == float(v)
    for v in bad:
        with pytest.raises(ValueError, match='x_m'):
            fn('x_m', v)


def test_dt_and_integer_and_choice():
    assert validate.check_dt(0.005) == 0.005
    for bad in (0.0, -1.0, float('nan'), None):
        with pytest.raises(ValueError, match='dt'):
            validate.check_dt(bad)
    assert validate.integer('n', 3.0, 1) == 3
    for bad in (0, 1.5, True, 'x', float('inf')):
        with pytest.raises(ValueError, match='n must be an integer'):
            validate.integer('n', bad, 1)
    assert validate.one_of('mode', 'a', ('a', 'b')) == 'a'
    with pytest.raises(ValueError, match="mode must be one of"):
        validate.one_of('mode', 'c', ('a', 'b'))


def test_finite_array_checks_every_element_not_the_sum():
    big = np.array([1e308, 1e308, 0.0])                 # finite, sum overflows
    assert validate.finite_array('v', big, (3,)) is big  # float64 ndarray: no copy
    for bad in ([1.0, np.nan, 0.0], [np.inf, -np.inf, 0.0], [1e308, np.nan, 1e308]):
        with pytest.raises(ValueError, match='v must be finite'):
            validate.finite_array('v', bad, (3,))
    with pytest.raises(ValueError, match=r'v must have shape \(3,\)'):
        validate.finite_array('v', [1.0, 2.0], (3,))
    with pytest.raises(ValueError, match='v must be a float array'):
        validate.finite_array('v', ['a', 'b', 'c'], (3,))
    with pytest.raises(ValueError, match='v must be positive'):
        validate.finite_array('v', [1.0, 0.0], positive=True)
    ro = validate.finite_array('v', big, (3,), readonly=True)
    assert ro is not big and not ro.flags.writeable


def test_spd():
    a = np.diag([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(validate.spd('J', a), a)
    validate.spd('J', np.stack([a, 2 * a]))
    for bad, why in ((np.diag([1.0, 0.0, 1.0]), 'positive definite'),
                     (a + np.triu(np.ones((3, 3)), 1), 'not symmetric'),
                     (np.ones((3, 2)), 'square')):
        with pytest.raises(ValueError, match=why):
            validate.spd('J', bad)


def _first_error(fn):
    try:
        return ('ok', fn())
    except ValueError as exc:
        return ('error', str(exc))


@pytest.mark.parametrize('values', [
    [np.zeros(3), np.eye(3), np.ones(4)],                       # fast path
    [np.zeros(3), np.eye(3), [1.0, 2.0, 3.0, 4.0]],             # a list: converted
    [np.zeros(3), np.full((3, 3), 1e308), np.ones(4)],          # finite, the sum overflows
    [np.array([0.0, np.nan, 0.0]), np.eye(3), np.ones(4)],      # NaN
    [np.zeros(3), np.eye(3), np.array([1.0, np.inf, -np.inf, 0.0])],
    [np.zeros(3), np.zeros((2, 3)), np.array([np.nan] * 4)],    # bad shape before a NaN
    [np.array([np.nan] * 3), np.zeros((2, 3)), np.ones(4)],     # NaN before a bad shape
    [np.zeros(3, dtype=np.float32), np.eye(3), np.ones(4)],     # another dtype: converted
    [np.zeros(3), np.eye(3), 'x'],
])
def test_finite_arrays_equals_finite_array_one_by_one(values):
    names, shapes = ('a_m', 'R_ab', 'q_ab'), ((3,), (3, 3), (4,))
    items = tuple(zip(names, values, shapes))
    many = _first_error(lambda: validate.finite_arrays(items))
    one = _first_error(lambda: tuple(validate.finite_array(n, v, s) for n, v, s in items))
    assert many[0] == one[0]
    if many[0] == 'error':
        assert many[1] == one[1]
    else:
        for a, b in zip(many[1], one[1]):
            assert a.dtype == np.float64 and np.array_equal(a, b)
    fields = dict(zip(names, values), other='kept')
    in_place = _first_error(lambda: validate.finite_fields(fields, tuple(zip(names, shapes))))
    assert in_place[0] == one[0]
    if in_place[0] == 'error':
        assert in_place[1] == one[1]
    else:
        assert fields['other'] == 'kept'
        for name, b, value in zip(names, one[1], values):
            a = fields[name]
            assert a.dtype == np.float64 and np.array_equal(a, b)
            if type(value) is np.ndarray and value.dtype == np.float64:
                assert a is value            # checked, not copied


def test_floats_finite_is_a_test_of_every_element():
    import math
    assert validate.floats_finite((1.0, -2.5, 0.0)) and validate.floats_finite(())
    for bad in ((1.0, math.nan), (math.inf, 0.0), (0.0, -math.inf), (1e308, 1e308),
                ('a', 1.0), (1j, 0.0), (None,)):
        assert not validate.floats_finite(bad), bad
