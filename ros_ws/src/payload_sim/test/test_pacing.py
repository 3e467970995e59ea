"""Tests of the real-time pacer (payload_sim.pacing) on a fake clock."""
from payload_sim import pacing
import pytest

DT = 5_000_000  # [ns]


class FakeClock:
    """A wall clock that only moves when slept on or advanced; sleeps overshoot by ``jitter``."""

    def __init__(self, jitter_ns=0):
        self.now = 1_000_000_000
        self.jitter = jitter_ns
        self.sleeps = []

    def clock(self):
        return self.now

    def sleep(self, s):
        self.sleeps.append(s)
        self.now += int(round(s * 1e9)) + self.jitter


def test_checks():
    c = FakeClock()
    with pytest.raises(ValueError, match='period_ns'):
        pacing.Pacer(0, c.clock, c.sleep)
    with pytest.raises(ValueError, match='max_lag_ticks'):
        pacing.Pacer(DT, c.clock, c.sleep, max_lag_ticks=0)
    with pytest.raises(RuntimeError, match='start'):
        pacing.Pacer(DT, c.clock, c.sleep).wait()


def test_absolute_deadlines_do_not_drift_with_compute_time_and_wake_up_delay():
    c = FakeClock(jitter_ns=100_000)  # every sleep wakes 0.1 ms late
    p = pacing.Pacer(DT, c.clock, c.sleep)
    p.start()
    t0 = c.now
    for k in range(1000):
        tick = p.wait()
        assert tick.k == k and tick.deadline_ns == t0 + k * DT
        assert 0 <= tick.lateness_ns <= 100_000 and not tick.late
        c.now += 2_000_000  # the tick's compute time
    # after 1000 ticks the pacer is still on the grid: no accumulated delay
    assert p.deadline_ns() == t0 + 1000 * DT
    assert p.late_ticks == 0 and p.slips == 0
    # it slept dt minus the compute time minus the previous wake-up delay, not dt
    assert max(c.sleeps) < DT * 1e-9


def test_a_late_tick_is_counted_and_the_next_ones_catch_up_back_to_back():
    c = FakeClock()
    p = pacing.Pacer(DT, c.clock, c.sleep)
    p.start()
    t0 = c.now
    p.wait()
    c.now += 3 * DT + 1  # one tick took three periods
    ticks = [p.wait() for _ in range(4)]
    assert [t.late for t in ticks] == [True, True, False, False]
    assert p.late_ticks == 2
    # back on the grid
    assert ticks[-1].deadline_ns == t0 + 4 * DT
    assert ticks[-1].start_ns == t0 + 4 * DT


def test_a_long_stall_slips_instead_of_racing_through_the_backlog():
    c = FakeClock()
    p = pacing.Pacer(DT, c.clock, c.sleep, max_lag_ticks=20)
    p.start()
    p.wait()
    c.now += 100 * DT  # the machine stalled for half a second
    tick = p.wait()
    assert p.slips == 1 and p.slipped_ns == 99 * DT
    assert tick.k == 1 and tick.start_ns == tick.deadline_ns and not tick.late
    nxt = p.wait()
    assert nxt.deadline_ns == tick.start_ns + DT


def test_start_at_a_later_tick():
    c = FakeClock()
    p = pacing.Pacer(DT, c.clock, c.sleep)
    p.start(k0=7)
    tick = p.wait()
    assert tick.k == 7 and tick.start_ns == c.now and tick.lateness_ns == 0
