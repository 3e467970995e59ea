"""Real-time pacing of the simulator's ticks: absolute deadlines on a wall clock (pure).

Tick ``k`` is due at the wall time ``t0 + k dt`` (``t0``: wall time of tick 0), so sim time
``k dt`` follows the wall clock without drift: the pacer sleeps until the next deadline
(never ``sleep(dt)``, which accumulates every wake-up delay and every tick's compute time).
A tick that starts more than one period after its deadline is **late** (counted). A late
simulator catches up by running the following ticks back to back, so sim time stays on the
wall clock; when it is more than ``max_lag_ticks`` behind (the machine stalled), it does not
race through the backlog but **slips**: ``t0`` moves so that the next tick is due now (the
slip and the skipped time are counted), and sim time falls behind the wall clock by that
much. The clock and the sleep are injected (``time.monotonic_ns`` and ``time.sleep`` in the
node; a fake clock in the tests).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tick:
    """One tick as the pacer released it.

    Attributes
    ----------
    k : int
        Tick index (sim time ``k dt``).
    deadline_ns : int
        Wall time it was due [ns].
    start_ns : int
        Wall time it was released [ns].
    late : bool
        ``start_ns - deadline_ns > dt``.
    """

    k: int
    deadline_ns: int
    start_ns: int
    late: bool

    @property
    def lateness_ns(self) -> int:
        return self.start_ns - self.deadline_ns


class Pacer:
    """Release ticks at absolute wall-clock deadlines (module doc).

    Parameters
    ----------
    period_ns : int
        ``dt`` [ns], > 0.
    clock_ns : callable
        Monotonic wall clock [ns].
    sleep_s : callable
        Sleep for a duration [s].
    max_lag_ticks : int
        Slip instead of catching up when more than this many ticks behind (>= 1).
    """

    def __init__(self, period_ns: int, clock_ns, sleep_s, max_lag_ticks: int = 20) -> None:
        if int(period_ns) <= 0:
            raise ValueError(f'period_ns must be positive, got {period_ns!r}')
        if int(max_lag_ticks) < 1:
            raise ValueError(f'max_lag_ticks must be >= 1, got {max_lag_ticks!r}')
        self.period_ns = int(period_ns)
        self.max_lag_ticks = int(max_lag_ticks)
        self._clock = clock_ns
        self._sleep = sleep_s
        self.t0_ns: int | None = None
        self.k = 0
        self.late_ticks = 0
        self.slips = 0
        self.slipped_ns = 0

    def start(self, k0: int = 0) -> None:
        """Tick ``k0`` is due now."""
        self.k = int(k0)
        self.t0_ns = self._clock() - self.k * self.period_ns

    def deadline_ns(self, k: int | None = None) -> int:
        """Wall time tick ``k`` (default: the next one) is due [ns]."""
        if self.t0_ns is None:
            raise RuntimeError('Pacer.start() first')
        return self.t0_ns + (self.k if k is None else int(k)) * self.period_ns

    def wait(self) -> Tick:
        """Sleep until the next tick is due, then release it (and count it)."""
        deadline = self.deadline_ns()
        now = self._clock()
        while now < deadline:
            self._sleep((deadline - now) * 1e-9)
            now = self._clock()
        lag = now - deadline
        if lag > self.max_lag_ticks * self.period_ns:
            self.slips += 1
            self.slipped_ns += lag
            self.t0_ns += lag
            deadline = now
        late = now - deadline > self.period_ns
        self.late_ticks += late
        tick = Tick(k=self.k, deadline_ns=deadline, start_ns=now, late=late)
        self.k += 1
        return tick
