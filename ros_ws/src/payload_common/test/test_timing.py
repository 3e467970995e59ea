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


def test_periods_since_the_last_computed_sample():
    from payload_common.timing import periods_since
    dt, ns = 0.005, 5_000_000
    assert periods_since(dt, None, 7 * ns) == 1
    assert periods_since(dt, 6 * ns, 7 * ns) == 1          # consecutive (lockstep)
    assert periods_since(dt, 7 * ns, 7 * ns) == 1          # a repeat
    assert periods_since(dt, 8 * ns, 7 * ns) == 1          # an older sample
    assert periods_since(dt, 3 * ns, 7 * ns) == 4
    assert periods_since(dt, 3 * ns, 7 * ns + 1_000_000) == 4   # rounded


def test_catch_up_replays_the_missed_periods_each_with_dt_and_its_own_time():
    from payload_common.timing import catch_up, MAX_CATCH_UP
    calls = []

    def step(state, t, dt):
        calls.append((t, dt))
        return state + 1, (state, t)

    assert catch_up(step, 0, 1.0, 0.005, 1) == (1, (0, 1.0)) and calls == [(1.0, 0.005)]
    calls.clear()
    state, out = catch_up(step, 10, 1.0, 0.005, 3)
    assert state == 13 and out == (12, 1.0)
    assert [c[1] for c in calls] == [0.005] * 3
    assert [round(c[0], 12) for c in calls] == [0.99, 0.995, 1.0] and calls[-1][0] == 1.0
    calls.clear()
    catch_up(step, 0, 2.0, 0.005, 50)
    assert len(calls) == MAX_CATCH_UP and calls[-1][0] == 2.0


def test_log_throttle_lets_one_message_through_per_period():
    now = [100.0]
    throttle = timing.LogThrottle(5.0, clock=lambda: now[0])
    seen = []
    for t in (100.0, 101.0, 104.99, 105.0, 106.0, 110.5, 110.6):
        now[0] = t
        seen.append(throttle.due())
    assert seen == [True, False, False, True, False, True, False]


def test_log_throttle_rejects_a_period_that_is_not_positive():
    for bad in (0.0, -1.0, float('nan')):
        with pytest.raises(ValueError, match='period_s'):
            timing.LogThrottle(bad)
