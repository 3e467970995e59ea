"""Per-node timing statistics of the graph (pure; numpy only).

Every node keeps one :class:`TimingStats`: the wall-time latency from its trigger (the
arrival of the sample that made it compute) to the publication of its result, the sim-time
age of each input when it was used, and named event counters (radio samples lost, deadline
misses, late ticks, fallbacks). :meth:`TimingStats.summary` gives median / p99 / max, what
the node publishes on ``~/timing`` (payload_msgs/NodeTiming) and what the report shows.

Percentiles are nearest-rank on every sample kept so far (a flight of 60 s at 200 Hz is
12 000 floats per series). :func:`lost_from_sequence` counts lost samples from sequence
numbers.
"""
from __future__ import annotations

import math
import time

import numpy as np


class LogThrottle:
    """At most one message per ``period_s`` of wall time: ``if throttle.due(): log(...)``.

    rclpy's own ``throttle_duration_sec`` decides only after it has walked the caller's stack
    with ``inspect`` on every call: 0.9 ms in a shallow stack, ~6 ms inside a node's timer
    callback on the project's machine. A node's start-gate check (every 50 ms, while the
    graph starts) or a rejected message every step then costs a tenth of a core or more,
    taken from the other nodes' start-up on a 2-core machine. This check costs a clock read.
    """

    def __init__(self, period_s: float, clock=time.monotonic) -> None:
        if not period_s > 0.0:
            raise ValueError(f'LogThrottle: period_s must be positive, got {period_s!r}')
        self._period, self._clock, self._next = float(period_s), clock, -math.inf

    def due(self) -> bool:
        """True (and the period restarts) when ``period_s`` has passed since the last True."""
        now = self._clock()
        if now < self._next:
            return False
        self._next = now + self._period
        return True


def percentiles(values) -> tuple:
    """``(median, p99, max)`` of ``values`` (nearest rank; zeros when empty)."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return 0.0, 0.0, 0.0
    arr = np.sort(arr)
    n = arr.size
    return float(arr[n // 2]), float(arr[min(n - 1, int(0.99 * n))]), float(arr[-1])


def lost_from_sequence(previous: int | None, seq: int) -> int:
    """Samples lost between the sequence numbers ``previous`` and ``seq`` (0 for the
    first sample, a repeat or a reordered older one)."""
    if previous is None or seq <= previous:
        return 0
    return int(seq - previous - 1)


MAX_CATCH_UP = 8   # periods a node that fell behind replays at most (40 ms at 200 Hz)


def periods_since(dt: float, previous_ns: int | None, ns: int) -> int:
    """Whole control periods ``dt`` [s] from the sample a node computed last
    (``previous_ns`` [ns]) to the one stamped ``ns``: 1 for consecutive samples, the first
    sample, a repeat or an older one; more when samples were skipped."""
    if previous_ns is None:
        return 1
    return max(1, int(round((int(ns) - int(previous_ns)) * 1e-9 / dt)))


def catch_up(step, state, t: float, dt: float, periods: int) -> tuple:
    """Step a discrete-time core over ``periods`` control periods ending at ``t`` [s] with
    the newest sample held: ``step(state, t_i, dt)`` for ``t_i = t - (n - 1) dt, .., t``
    (``n = min(periods, MAX_CATCH_UP)``); returns the last ``(state, outputs)``.

    Real time: a node that fell behind computes on the newest sample and skips the ones in
    between (the controller's ``samples_skipped``). Stepping once with ``dt`` lets the
    core's clock fall behind the reference it follows: its differentiators see the
    reference move n periods in one (measured: the controller's AMFC states at 1e73 within
    7 s of a factor-0.5 flight). Stepping once with ``n dt`` is not stable for these gains
    (explicit discretisations; measured: lost at 1.3 s). So the missed periods are replayed,
    each with ``dt`` and its own time, on the newest measurement (a zero-order hold of the
    samples that never came); more than :data:`MAX_CATCH_UP` are not replayed (the earliest
    dropped: the cost stays bounded for a node that is already behind). Lockstep never
    skips: one step, bit for bit as before.
    """
    n = min(int(periods), MAX_CATCH_UP)
    out = None
    for i in range(n - 1, -1, -1):
        state, out = step(state, t - i * dt if i else t, dt)
    return state, out


class TimingStats:
    """Latencies [s], input ages [s] and counters of one node (module doc)."""

    def __init__(self, inputs=(), counters=()) -> None:
        self.latency_s: list = []
        self.ages_s: dict = {name: [] for name in inputs}
        self.counters: dict = {name: 0 for name in counters}

    def latency(self, seconds: float) -> None:
        self.latency_s.append(float(seconds))

    def age(self, name: str, seconds: float) -> None:
        self.ages_s.setdefault(name, []).append(float(seconds))

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] = self.counters.get(name, 0) + int(n)

    @property
    def samples(self) -> int:
        return len(self.latency_s)

    def summary(self) -> dict:
        """``{'samples', 'latency_ms': (median, p99, max), 'ages_ms': {name: (median, p99,
        max)}, 'counters': {name: n}}``."""
        lat = percentiles(self.latency_s)
        return {'samples': self.samples,
                'latency_ms': tuple(1e3 * v for v in lat),
                'ages_ms': {name: tuple(1e3 * v for v in percentiles(vals))
                            for name, vals in self.ages_s.items()},
                'counters': dict(self.counters)}
