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

import numpy as np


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


def step_dt(dt: float, previous_ns: int | None, ns: int) -> float:
    """The period [s] a core steps with for the sample stamped ``ns`` [ns] when the one it
    computed before was stamped ``previous_ns``: ``dt`` times the whole control periods
    between them, at least one.

    Real time: a node that fell behind computes on the newest sample and skips the ones in
    between (the controller's ``samples_skipped``, an agent's onboard queue of 2); its
    integrators, adaptive laws and differentiators must then advance by the time that
    passed, not by one period (with one period they saw a signal that jumped n periods in
    one: the controller's Levant differentiator and AMFC states diverged to 1e73 within 7 s
    in a factor-0.5 flight on a loaded machine). Lockstep never skips: ``dt`` itself, so the
    lockstep runs stay bit for bit what they were.
    """
    if previous_ns is None:
        return dt
    n = int(round((int(ns) - int(previous_ns)) * 1e-9 / dt))
    return dt if n <= 1 else n * dt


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
