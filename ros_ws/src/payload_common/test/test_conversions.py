"""payload_common.conversions.finite_array: the decoded-tuple fast path returns what
validate's path returns, and raises BadMessage with validate's message where it fails."""
import math

import numpy as np
import pytest

from payload_common import conversions as cv
from payload_common import validate

NAN, INF = math.nan, math.inf
CASES = [(1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0), (0.5, 0.5, 0.5, 0.5), (1, 2, 3), (NAN, 1.0),
         (1e308, 1e308), (INF,), (-INF, INF), (), ('a', 1.0), ((1.0, 2.0),), (1 + 2j, 1.0),
         (0.0, 0.0, 0.0, 1.0000001), (0.0, 0.0, 0.0, 1.00001), (0.0, 0.0, 1.0),
         (0.6, 0.8, 0.0, 1e-7), (0.6, 0.8, 0.0, 2e-3), [0.0, 0.0, 0.0, 1.0], np.ones(3)]


def _reference(values, unit):
    try:
        if unit:
            return validate.unit_quaternion('x', values)
        return validate.finite_array('x', values)
    except ValueError as exc:
        return str(exc)


@pytest.mark.parametrize('unit', [False, True])
@pytest.mark.parametrize('values', CASES, ids=repr)
def test_finite_array_equals_validate(values, unit):
    want = _reference(values, unit)
    if isinstance(want, str):
        with pytest.raises(cv.BadMessage) as info:
            cv.finite_array(values, 'x', unit)
        assert str(info.value) == want
        return
    got = cv.finite_array(values, 'x', unit)
    assert type(got) is np.ndarray and got.dtype == want.dtype and got.shape == want.shape
    np.testing.assert_array_equal(got, want)


def test_nan_is_never_returned():
    for values in [(NAN,), (0.0, NAN, 0.0, 1.0), (INF, -INF)]:
        for unit in (False, True):
            with pytest.raises(cv.BadMessage):
                cv.finite_array(values, 'x', unit)
