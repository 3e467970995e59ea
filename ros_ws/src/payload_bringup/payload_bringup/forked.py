"""One call in a forked child while the caller goes on (the work after a flight on two
cores: matplotlib and the bag encoder hold the GIL, so parallel work needs processes).

``with Forked(fn, *args) as w: ...; value, error = w.result()``: ``value`` is what ``fn``
returned (pickled back), ``error`` None or the text of the child's exception (or of its
death). The child shares the caller's memory as it was at the fork (copy on write).

A worker forked early: ``with Forked(warm=fn0) as w: ...; w.submit(fn, *args); ...;
w.result()``: the child runs ``fn0()`` at once (imports, caches: ``./fly --mode inprocess``
forks its workers before the flight, whose loop leaves the second core idle) and then the
one call that :meth:`Forked.submit` sends it (its arguments pickled through a pipe: a 60 s
flight log is ~10 MB, ~20 ms). A worker never given a call ends when the block is left.
Where ``fork`` is not available the call runs in this process, in :meth:`Forked.result`.

``nice``: the call runs at this niceness (a job that may wait for a longer one).
Leaving the block early (an exception, Ctrl-C) ends the child, or with ``wait=True``
waits for a child that has its call: the bag writer closes its bag on the SIGINT that
Ctrl-C sends it too (and finishes it when only the parent was interrupted), so the bag is
always left closed.
"""
from __future__ import annotations

import contextlib
import os
import sys


class Forked:
    """One call in a forked child (module doc)."""

    def __init__(self, fn=None, *args, wait: bool = False, warm=None, nice: int = 0) -> None:
        self._job = None if fn is None else (fn, args)
        self._wait, self._warm, self._nice = wait, warm, nice
        self._proc = self._conn = None

    def __enter__(self) -> 'Forked':
        import multiprocessing
        if 'fork' in multiprocessing.get_all_start_methods():
            ctx = multiprocessing.get_context('fork')
            self._conn, child = ctx.Pipe()
            sys.stdout.flush()
            sys.stderr.flush()
            self._proc = ctx.Process(target=_child, daemon=True,
                                     args=(child, self._job, self._warm, self._nice))
            self._proc.start()
            child.close()
        return self

    def submit(self, fn, *args) -> None:
        """Give the worker its call (once; not with a call given at construction)."""
        if self._job is not None:
            raise RuntimeError('Forked: the call was given already')
        if self._proc is not None:
            self._conn.send((fn, args))
        self._job = (fn, args)

    def result(self) -> tuple:
        """``(value, error)`` once the call is done (waits for the child)."""
        if self._proc is None:
            fn, args = self._job
            try:
                return fn(*args), None
            except Exception as exc:  # noqa: BLE001 - reported to the caller as text
                return None, f'{type(exc).__name__}: {exc}'
        try:
            value, error = self._conn.recv()
        except EOFError:
            value, error = None, None
        self._proc.join()
        if error is None and self._proc.exitcode != 0:
            error = f'the child process ended with exit code {self._proc.exitcode}'
        return value, error

    def __exit__(self, *exc) -> None:
        if self._proc is not None and self._proc.is_alive():
            if self._wait and self._job is not None:
                _join_through_interrupts(self._proc)
            else:
                self._proc.terminate()
                self._proc.join(5.0)
        if self._conn is not None:
            self._conn.close()


@contextlib.contextmanager
def _idle_priority():
    """SCHED_IDLE while warming up, then the policy before: the warm-up takes only CPU that
    nothing else wants (three workers warming beside the flight's loop would share its two
    cores with it). Only where the policy can be restored (root, or RLIMIT_NICE allowing
    nice 0); elsewhere the warm-up runs at the normal priority."""
    try:
        import resource
        policy = os.sched_getscheduler(0)
        param = os.sched_getparam(0)
        able = os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_NICE)[0] >= 20
        if able and policy == os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        else:
            able = False
    except (AttributeError, OSError, ImportError):
        able = False
    try:
        yield
    finally:
        if able:
            os.sched_setscheduler(0, policy, param)


def _join_through_interrupts(proc) -> None:
    """Wait for ``proc`` even if Ctrl-C is pressed again meanwhile."""
    while proc.is_alive():
        try:
            proc.join()
        except KeyboardInterrupt:
            continue


def _child(conn, job, warm, nice: int) -> None:
    try:
        if warm is not None:
            with _idle_priority():
                try:
                    warm()
                except Exception:  # noqa: BLE001 - warming is an optimisation only
                    pass
        fn, args = conn.recv() if job is None else job
        if nice:
            os.nice(nice)
        result = (fn(*args), None)
    except EOFError:         # never given a call
        return
    except KeyboardInterrupt:
        result = (None, 'interrupted')
    except Exception as exc:  # noqa: BLE001 - sent to the parent, which reports it
        result = (None, f'{type(exc).__name__}: {exc}')
    try:
        conn.send(result)
    except (BrokenPipeError, OSError):   # the parent is gone or stopped listening
        pass
    conn.close()
