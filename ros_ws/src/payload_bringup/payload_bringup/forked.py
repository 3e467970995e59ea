"""One call in a forked child while the caller goes on (the work after a flight on two
cores: matplotlib and the bag encoder hold the GIL, so parallel work needs processes).

``with Forked(fn, *args) as w: ...; value, error = w.result()``: ``value`` is what ``fn``
returned (pickled back), ``error`` None or the text of the child's exception (or of its
death). The child shares the caller's memory as it was at the fork (copy on write).

A worker forked early: ``with Forked(warm=fn0) as w: ...; w.submit(fn, *args); ...;
w.result()``: the child runs ``fn0()`` at once (imports, caches: ``./fly --mode inprocess``
forks its workers before the flight, whose loop leaves the second core idle) and then the
one call that :meth:`Forked.submit` sends it (its arguments pickled through a pipe: a 60 s
flight log is ~10 MB, ~20 ms). The warm-up runs at the idle priority (it takes only CPU
nothing else wants, so it never slows the flight), which other work on the machine can
starve: :meth:`Forked.hurry` lets the rest of it run at the priority the child had before
(the flight is over). :meth:`Forked.submit` pickles the call at once and returns; a thread
writes it to the pipe while the child is still warming, so the caller does its own part in
the meantime. A worker never given a call ends when the block is left.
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
import threading


class Forked:
    """One call in a forked child (module doc)."""

    def __init__(self, fn=None, *args, wait: bool = False, warm=None, nice: int = 0) -> None:
        self._job = None if fn is None else (fn, args)
        self._wait, self._warm, self._nice = wait, warm, nice
        self._proc = self._conn = self._sender = self._hurried = None
        self._send_error = None

    def __enter__(self) -> 'Forked':
        import multiprocessing
        if 'fork' in multiprocessing.get_all_start_methods():
            ctx = multiprocessing.get_context('fork')
            self._conn, child = ctx.Pipe()
            self._hurried = ctx.RawValue('b', 0)     # shared: set by hurry()
            sys.stdout.flush()
            sys.stderr.flush()
            self._proc = ctx.Process(target=_child, daemon=True,
                                     args=(child, self._job, self._warm, self._nice,
                                           self._hurried))
            self._proc.start()
            child.close()
        return self

    def submit(self, fn, *args) -> None:
        """Give the worker its call (once; not with a call given at construction)."""
        if self._job is not None:
            raise RuntimeError('Forked: the call was given already')
        if self._proc is not None:
            from multiprocessing.reduction import ForkingPickler
            data = ForkingPickler.dumps((fn, args))    # what Connection.send writes
            if not self._proc.is_alive():
                raise BrokenPipeError('Forked: the worker has ended')
            self._sender = threading.Thread(target=self._send, args=(data,), daemon=True)
            self._sender.start()
        self._job = (fn, args)

    def _send(self, data) -> None:
        try:
            self._conn.send_bytes(data)    # blocks until the child reads it
        except OSError as exc:             # the child ended (or the block was left)
            self._send_error = f'sending the call failed: {type(exc).__name__}: {exc}'

    def hurry(self) -> None:
        """The rest of the child's warm-up (if it is still warming) at the scheduling
        policy it had before, instead of the idle one: called once the flight that the
        idle priority protects is over (module doc)."""
        if self._proc is None:
            return
        self._hurried.value = 1     # a child not yet idle leaves it (_idle_priority)
        with contextlib.suppress(OSError):       # the child has ended, or not permitted
            if os.sched_getscheduler(self._proc.pid) == os.SCHED_IDLE:
                os.sched_setscheduler(self._proc.pid, os.SCHED_OTHER, os.sched_param(0))

    def result(self) -> tuple:
        """``(value, error)`` once the call is done (waits for the child)."""
        if self._proc is None:
            fn, args = self._job
            try:
                return fn(*args), None
            except Exception as exc:  # noqa: BLE001 - reported to the caller as text
                return None, f'{type(exc).__name__}: {exc}'
        if self._sender is not None:
            self._sender.join()
        try:
            value, error = self._conn.recv()
        except EOFError:
            value, error = None, self._send_error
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
        if self._sender is not None:
            self._sender.join(5.0)        # the child has read it, or its end is closed
        if self._conn is not None:
            self._conn.close()


@contextlib.contextmanager
def _idle_priority(hurried=None):
    """SCHED_IDLE while warming up, then the policy before: the warm-up takes only CPU that
    nothing else wants (three workers warming beside the flight's loop would share its two
    cores with it). Only where the policy can be restored (root, or RLIMIT_NICE allowing
    nice 0); elsewhere the warm-up runs at the normal priority. ``hurried`` (shared, set by
    :meth:`Forked.hurry`, which restores an idle child itself): read after the policy is
    set, so that a hurry that came before it is not missed."""
    try:
        import resource
        policy = os.sched_getscheduler(0)
        param = os.sched_getparam(0)
        able = os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_NICE)[0] >= 20
        if able and policy == os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
            if hurried is not None and hurried.value:
                os.sched_setscheduler(0, policy, param)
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


def _child(conn, job, warm, nice: int, hurried=None) -> None:
    import multiprocessing
    # The caller's safety net (a daemon child ends with it) would forbid this child
    # workers of its own (report._write_mpl_parts forks one): here it is a parent too.
    multiprocessing.current_process().daemon = False
    try:
        if warm is not None:
            with _idle_priority(hurried):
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
