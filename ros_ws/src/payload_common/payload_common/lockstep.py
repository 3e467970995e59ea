"""Lockstep matching of a step's inputs (pure Python).

In this project's graph a node computes step k once every input stamped k is there
(matched by ``header.stamp`` in integer nanoseconds), so a run is deterministic whatever the
load. :class:`StepCollector` is that matching logic, in one place: ``add(slot, ns, msg)``
returns the complete ``{slot: msg}`` of a step when its last input arrives. Inputs of steps
older than the last completed one are stale and dropped; a repeated input of the last
completed step is reported as a duplicate (the node then re-publishes its cached outputs,
which is how the simulator re-requests a lost command).
"""
from __future__ import annotations

from payload_common import validate

NEW, DUPLICATE, STALE = 'new', 'duplicate', 'stale'


def dt_ns_from_rate(rate_hz: float) -> int:
    """Control period in integer nanoseconds (the one rounding used by every mode)."""
    return int(round(1e9 / validate.positive('rate_hz', rate_hz)))


class StepCollector:
    """Collect the inputs of each step; hand out a step when all its slots are filled."""

    def __init__(self, slots) -> None:
        self._slots = frozenset(slots)
        if not self._slots:
            raise ValueError('a step needs at least one input slot')
        self._pending: dict[int, dict] = {}
        self.last_completed_ns: int | None = None

    def add(self, slot: str, ns: int, msg) -> tuple[str, dict | None]:
        """Store one input. Return ``(NEW, inputs)`` when step ``ns`` is complete,
        ``(NEW, None)`` while it is not, ``(DUPLICATE, None)`` for a repeat of the last
        completed step and ``(STALE, None)`` for anything older."""
        if slot not in self._slots:
            raise KeyError(f'unknown input slot {slot!r}')
        last = self.last_completed_ns
        if last is not None and ns <= last:
            return (DUPLICATE if ns == last else STALE), None
        pending = self._pending
        entry = pending.get(ns)
        if entry is None:    # (not setdefault: that builds a dict on every call)
            entry = pending[ns] = {}
        entry[slot] = msg
        if len(entry) < len(self._slots):
            return NEW, None
        del pending[ns]
        if pending:
            for old in [k for k in pending if k < ns]:
                del pending[old]
        self.last_completed_ns = ns
        return NEW, entry

    def add_all(self, ns: int) -> bool:
        """Every slot of step ``ns`` at once (a driver that holds all the inputs): True and
        the state the last of their :meth:`add` calls would leave, when no step is pending
        and ``ns`` is newer than the last completed; else False and nothing changed (add
        them one by one)."""
        last = self.last_completed_ns
        if self._pending or (last is not None and ns <= last):
            return False
        self.last_completed_ns = ns
        return True

    def missing(self) -> dict:
        """``{ns: sorted missing slots}`` of the steps still incomplete."""
        return {ns: sorted(self._slots - set(v)) for ns, v in sorted(self._pending.items())}
