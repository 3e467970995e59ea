"""Where the wall time of ``./fly --mode inprocess`` goes: one timed phase per line, for
every process of the command (the parent, the bag writer, the figure worker and its child).

Run from the repository root, with the arguments of ``fly``::

    source tools/env.sh
    T0=$(date +%s.%N) python tools/trace_fly.py --mode inprocess --duration 60 --quiet \\
        --bag /tmp/b > /dev/null 2>&1; sort -n -k2 fly_trace.txt

Each line: ``pid start end cpu phase`` (seconds since ``T0``, the shell's start stamp, or
since this script's start; ``cpu`` is the process's CPU time spent in the phase). The
phases are functions of :mod:`payload_bringup` wrapped before ``fly.main`` runs (the
forked workers inherit the wrappers; their modules are imported before ``fly.main``
starts, so the first phases start later than in ``./fly``); ``TRACE`` names the output
file (appended to).
A measuring aid: nothing of the project imports it.
"""
from __future__ import annotations

import functools
import importlib
import os
import sys
import time

T0 = float(os.environ.get('T0', time.time()))
OUT = os.environ.get('TRACE', 'fly_trace.txt')
PHASES = {
    'payload_bringup.inprocess': ('run', 'build', 'fly', '_warm_bag'),
    'payload_bringup.bagwrite': ('write_flight',),
    'payload_bringup.scene_bag': ('scene_messages',),
    'payload_bringup.report': ('report_log', 'warm_figures', '_write_mpl_parts', '_write_mpl',
                               '_write_gif', 'write_markdown'),
    'payload_bringup.analyze': ('log_series', 'flight_metrics'),
    'payload_bringup.fly': ('build_parser', 'resolve_params'),
}


def record(name: str, start: float, end: float, cpu: float) -> None:
    with open(OUT, 'a') as f:
        f.write(f'{os.getpid():7d} {start - T0:7.3f} {end - T0:7.3f} {cpu:6.3f}  {name}\n')


def wrap(module_name: str, attr: str) -> None:
    """Replace ``module.attr`` by a wrapper that records each call (same name, so that a
    pickled reference to it, a forked worker's call, finds the wrapper)."""
    module = importlib.import_module(module_name)
    fn = getattr(module, attr)

    @functools.wraps(fn)
    def traced(*args, **kwargs):
        start, cpu = time.time(), time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            record(f'{module_name.rsplit(".", 1)[-1]}.{attr}', start, time.time(),
                   time.process_time() - cpu)
    setattr(module, attr, traced)


def main() -> int:
    record('python started', time.time(), time.time(), time.process_time())
    for module_name, attrs in PHASES.items():
        for attr in attrs:
            wrap(module_name, attr)
    from payload_bringup import fly
    sys.argv[0] = 'fly'
    code = fly.main()
    record('fly.main returned', time.time(), time.time(), time.process_time())
    return code


if __name__ == '__main__':
    sys.exit(main())
