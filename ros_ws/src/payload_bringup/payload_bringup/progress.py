"""The one progress bar of the project (tqdm): flights in sim seconds, tools in items.

Shown on stderr, and only when stderr is a terminal (a log file or a pipe gets no bar;
``enabled='always'`` forces it, e.g. for a test). A flight's bar reads
``[#####     ]   12.3/60 s sim   1.8x real time`` (the real-time factor is sim time over
wall time since the start), as before; redrawn at most every 0.25 s of wall time.
"""
from __future__ import annotations

import sys
import time

from tqdm import tqdm

MIN_INTERVAL_S = 0.25
SIM_FORMAT = '[{bar:30}] {n:6.1f}/{total:.0f} s sim  {rtf:4.1f}x real time '


class _SimBar(tqdm):
    """tqdm with the real-time factor ``rtf`` (count over elapsed wall time) to format."""

    @property
    def format_dict(self):
        d = super().format_dict
        d['rtf'] = d['n'] / d['elapsed'] if d['elapsed'] > 0 else 0.0
        return d


def _shown(enabled) -> bool:
    return enabled == 'always' or bool(enabled) and sys.stderr.isatty()


class SimProgress:
    """Progress of a flight of ``total_s`` sim seconds; :meth:`update` with the sim time."""

    def __init__(self, total_s: float, enabled=True) -> None:
        self.total_s = max(float(total_s), 1e-9)
        self._bar = _SimBar(total=self.total_s, file=sys.stderr, disable=not _shown(enabled),
                            bar_format=SIM_FORMAT, ascii=' #', leave=True,
                            dynamic_ncols=False)
        self._last = 0.0

    @property
    def enabled(self) -> bool:
        return not self._bar.disable

    @property
    def start(self) -> float:
        """``time.monotonic()`` at which the real-time factor's wall clock starts."""
        return time.monotonic() - (time.time() - self._bar.start_t)

    @start.setter
    def start(self, monotonic_s: float) -> None:
        self._bar.start_t = time.time() - (time.monotonic() - monotonic_s)

    def update(self, t_s: float, force: bool = False) -> None:
        """Sim time ``t_s`` [s] reached (monotonic; clipped to the total)."""
        if self._bar.disable:
            return
        now = time.monotonic()
        if not force and now - self._last < MIN_INTERVAL_S:
            return
        self._last = now
        self._bar.n = min(max(float(t_s), 0.0), self.total_s)
        self._bar.refresh()

    def close(self) -> None:
        self._bar.close()

    def __enter__(self) -> SimProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def items(iterable, total: int | None = None, desc: str = '', enabled=True):
    """``iterable`` with a bar of items done (long tools: one item per finished job)."""
    return tqdm(iterable, total=total, desc=desc, file=sys.stderr, disable=not _shown(enabled),
                mininterval=MIN_INTERVAL_S, dynamic_ncols=False)


def write(text: str) -> None:
    """Print a line to stderr above any bar (the bar is redrawn below it)."""
    tqdm.write(text, file=sys.stderr)
