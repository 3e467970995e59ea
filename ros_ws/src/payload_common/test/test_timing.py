"""Tests of payload_common.timing (per-node latency, input age and counter statistics)."""
import numpy as np
from payload_common import timing
import pytest


def test_percentiles_nearest_rank():
    assert timing.percentiles([]) == (0.0, 0.0, 0.0)
    vals = list(range(1, 201))  # 1..200
    med, p99, mx = timing.percentiles(vals[::-1])
    assert med == 101 and p99 == 199 and mx == 200
    assert timing.percentiles([3.0]) == (3.0, 3.0, 3.0)


def test_lost_from_sequence():
    assert timing.lost_from_sequence(None, 5) == 0
    assert timing.lost_from_sequence(5, 6) == 0
    assert timing.lost_from_sequence(5, 9) == 3
    assert timing.lost_from_sequence(5, 5) == 0
    assert timing.lost_from_sequence(5, 2) == 0


def test_stats_summary():
    st = timing.TimingStats(inputs=('radio',), counters=('radio_lost', 'fallback_hold'))
    rng = np.random.default_rng(0)
    lat = rng.uniform(0.0005, 0.001, size=1000)
    for v in lat:
        st.latency(v)
        st.age('radio', 0.005)
    st.age('cmd_1', 0.01)
    st.count('radio_lost', 3)
    st.count('deadline_missed')
    s = st.summary()
    assert s['samples'] == 1000
    assert s['latency_ms'][2] == pytest.approx(1e3 * lat.max())
    assert s['latency_ms'][0] == pytest.approx(1e3 * np.sort(lat)[500])
    assert s['ages_ms']['radio'] == pytest.approx((5.0, 5.0, 5.0))
    assert s['ages_ms']['cmd_1'] == pytest.approx((10.0, 10.0, 10.0))
    assert s['counters'] == {'radio_lost': 3, 'fallback_hold': 0, 'deadline_missed': 1}


def test_step_dt_is_the_whole_periods_since_the_last_computed_sample():
    from payload_common.timing import step_dt
    dt, ns = 0.005, 5_000_000
    assert step_dt(dt, None, 7 * ns) is dt
    assert step_dt(dt, 6 * ns, 7 * ns) is dt          # consecutive: dt itself (lockstep)
    assert step_dt(dt, 7 * ns, 7 * ns) is dt          # a repeat never steps by zero
    assert step_dt(dt, 8 * ns, 7 * ns) is dt          # an older sample: one period
    assert step_dt(dt, 3 * ns, 7 * ns) == 4 * dt
    assert step_dt(dt, 3 * ns, 7 * ns + 1_000_000) == 4 * dt   # rounded to whole periods
