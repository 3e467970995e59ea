"""What every node of the graph shares on the ROS side: main loop, rejection counter.

Nodes call :func:`run` from their ``main``:

- the node is constructed after ``rclpy.init``; an invalid configuration (ParameterError or
  ValueError from the cores' validation) is logged as fatal and exits with code 2;
- it is spun by rclpy's EventsExecutor (C++ event queue, much cheaper per message than the
  SingleThreadedExecutor) in a ``spin_once`` loop (its ``spin()`` busy-waits in rclpy
  7.1.6), until shutdown or until the node's ``done`` attribute becomes true;
- SIGINT/SIGTERM (ExternalShutdownException in Jazzy) and KeyboardInterrupt end it cleanly;
  the exit code is the node's ``exit_code`` attribute (0 by default).

Environment (process-level settings, so not ROS parameters):

- ``PAYLOAD_SCHED_POLICY=batch`` runs the process (and every DDS thread it starts) under
  Linux ``SCHED_BATCH``: no wake-up preemption. In lockstep a publisher hands work to
  several receivers at once; with the default policy each woken receiver preempts the
  publisher in the middle of its burst of messages, so a step costs extra context switches.
  ``./fly`` sets it for every node it starts (about a quarter less CPU per step, see
  docs/results.md). Any user may select it (no privilege); ``other`` or unset leaves the
  default policy. ``fifo:N`` runs it under ``SCHED_FIFO`` at priority N (1..99): in real
  time ``./fly`` gives the simulator and the vehicles' nodes fixed priorities so that a
  tick or a control step is not preempted by the other nodes (docs/realtime.md, Scheduling);
  without the privilege the node warns and runs with the default policy. Any other value is
  an error (exit code 2). The policy is applied once the node is constructed (to every
  thread then; threads started later inherit it): a node built beside a flying graph (a
  respawned agent, ~0.3 s of CPU) must not hold a core at the flying agents' own FIFO
  priority, which does not time-slice between equals (docs/realtime.md, Scheduling).
- ``PAYLOAD_SCHED_MAIN_THREAD`` (same values): the main thread's policy once the node is
  constructed, its DDS threads keeping ``PAYLOAD_SCHED_POLICY``. The recorder in real time:
  its DDS threads must take each sample before the writer's KEEP_LAST 2 history drops it
  (above the vehicles' nodes), its main thread writing the bag may lag (below them).
- ``PAYLOAD_PROFILE_DIR=DIR`` writes a cProfile of the spin loop to
  ``DIR/<node>-<pid>.prof`` at exit (a debugging aid; read it with ``python -m pstats``).
"""
import os

from payload_msgs.msg import RejectCount
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor

from payload_common import topics
from payload_common.ros.ros_params import ParameterError
from payload_common.ros.topics import qos_profile
from payload_common.timing import LogThrottle


class RejectCounter:
    """Counts rejected input messages; logs (throttled) and publishes ``~/rejected``
    (QoS ``payload_common.topics.EVENTS``)."""

    def __init__(self, node, stamp_fn=None) -> None:
        self._node = node
        self._pub = node.create_publisher(RejectCount, '~/rejected',
                                          qos_profile(topics.EVENTS))
        self._stamp_fn = stamp_fn or (lambda: node.get_clock().now().to_msg())
        self.count = 0
        self._log = LogThrottle(2.0)

    def __call__(self, topic: str, reason: str) -> None:
        self.count += 1
        if self._log.due():   # not rclpy's throttle: it costs ms per call (timing.LogThrottle)
            self._node.get_logger().warning(f'rejected input ({topic}): {reason}')
        msg = RejectCount(node=self._node.get_fully_qualified_name(),
                          rejected_messages=self.count, last_topic=topic,
                          last_reason=reason[:200])
        msg.header.stamp = self._stamp_fn()
        self._pub.publish(msg)


SCHED_POLICY_ENV = 'PAYLOAD_SCHED_POLICY'
SCHED_MAIN_ENV = 'PAYLOAD_SCHED_MAIN_THREAD'


FIFO_PRIORITIES = (1, 99)


def parse_sched_policy(value: str | None) -> tuple:
    """``PAYLOAD_SCHED_POLICY`` -> ``(name, priority)``: ``other`` / unset, ``batch``, or
    ``fifo:N`` (Linux ``SCHED_FIFO`` at priority N in 1..99). ValueError otherwise."""
    text = (value or 'other').strip().lower()
    if text in ('other', 'batch'):
        return text, 0
    name, _, prio = text.partition(':')
    lo, hi = FIFO_PRIORITIES
    if name == 'fifo' and prio.isdigit() and lo <= int(prio) <= hi:
        return name, int(prio)
    raise ValueError(f'{SCHED_POLICY_ENV}={value!r}: expected "other", "batch" or '
                     f'"fifo:N" with N in {lo}..{hi}')


def _set_thread_policy(tid: int, name: str, prio: int) -> None:
    policy = {'other': os.SCHED_OTHER, 'batch': os.SCHED_BATCH, 'fifo': os.SCHED_FIFO}[name]
    os.sched_setscheduler(tid, policy, os.sched_param(prio))


def apply_main_thread_policy(value: str | None) -> str | None:
    """``PAYLOAD_SCHED_MAIN_THREAD`` (module doc): the calling thread only, once the node
    and its DDS threads exist. Returns the policy set (None: unset or not permitted)."""
    if not value or not hasattr(os, 'SCHED_BATCH'):
        return None
    name, prio = parse_sched_policy(value)
    try:
        _set_thread_policy(0, name, prio)
    except PermissionError:
        return None
    return name if name != 'fifo' else f'{name}:{prio}'


def apply_sched_policy(value: str | None) -> str:
    """Apply ``PAYLOAD_SCHED_POLICY`` (module doc) to every thread of the process (threads
    started later inherit it); return the policy in effect (``fifo:N`` that is
    not permitted, e.g. without CAP_SYS_NICE or a real-time budget, leaves ``other``: the
    caller logs it)."""
    name, prio = parse_sched_policy(value)
    if name == 'other' or not hasattr(os, 'SCHED_BATCH'):
        return 'other'  # the default, or not Linux: nothing to do
    # Every thread that exists already (numpy's BLAS pool, ...); threads started later
    # (rclpy, Fast DDS) inherit the policy of the thread that starts them.
    tids = [int(t) for t in os.listdir('/proc/self/task')] if os.path.isdir(
        '/proc/self/task') else [0]
    for tid in tids:
        try:
            _set_thread_policy(tid, name, prio)
        except ProcessLookupError:
            pass  # a thread that ended meanwhile
        except PermissionError:
            if name == 'batch':
                raise
            for t in tids:   # back to the default for all, not a mix
                try:
                    _set_thread_policy(t, 'other', 0)
                except OSError:
                    pass
            return 'other'
    return name if name == 'batch' else f'{name}:{prio}'


def stop_on_signals(node):
    """Return ``node``, on which SIGINT and SIGTERM now set ``stop_signal`` (the signal's
    name, None until then) and ``done`` instead of rclpy's handler: that one lets Python
    raise KeyboardInterrupt wherever the main thread is, and a recorder lost the message it
    had taken from DDS and not yet written (docs/test_flakes.md, cause 7). :func:`run`'s
    loop then ends after the current callback. Call it from the main thread after
    ``rclpy.init``."""
    import signal

    def on_signal(signum, _frame) -> None:
        node.stop_signal = signal.Signals(signum).name
        node.done = True
    node.stop_signal = None
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return node


def _profiler(name: str):
    """A running cProfile when ``PAYLOAD_PROFILE_DIR`` is set (module doc), else None."""
    out = os.environ.get('PAYLOAD_PROFILE_DIR')
    if not out:
        return None
    import cProfile
    profile = cProfile.Profile()
    profile.path = os.path.join(out, f'{name}-{os.getpid()}.prof')
    profile.enable()
    return profile


def shutdown(context=None) -> None:
    """``rclpy.try_shutdown`` that tolerates the signal handler's race: rclpy's SIGINT/SIGTERM
    handler shuts the context down from its own thread, and if that happens between
    ``try_shutdown``'s ``ok()`` check and its ``rcl_shutdown``, the call raises "rcl_shutdown
    already called". The context is then shut down, which is all that was asked."""
    try:
        rclpy.try_shutdown(context=context)
    except Exception:
        if rclpy.ok(context=context):
            raise


# A warm standby's placeholder node (payload_common.ros.standby): the process's rclpy
# context is initialised already, with the node's arguments, and its DDS participant is
# up; :func:`run` then creates the node in it and destroys the placeholder.
_placeholder = None


def hand_over_from(placeholder) -> None:
    """Called by the standby before the node's entry point: :func:`run` uses the initialised
    default context and destroys ``placeholder`` once the node exists."""
    global _placeholder
    _placeholder = placeholder


def _drop_placeholder() -> None:
    global _placeholder
    if _placeholder is not None:
        _placeholder.destroy_node()
        _placeholder = None


def run(node_factory, name: str, args=None) -> int:
    """Init, construct, spin and shut down one node; return its exit code (module doc)."""
    asked = os.environ.get(SCHED_POLICY_ENV)
    try:
        kind = parse_sched_policy(asked)[0]
        parse_sched_policy(os.environ.get(SCHED_MAIN_ENV))
    except ValueError as exc:
        rclpy.logging.get_logger(name).fatal(f'invalid environment: {exc}')
        return 2
    if _placeholder is None:
        rclpy.init(args=args)
    try:
        node = node_factory()
    except (ParameterError, ValueError) as exc:
        rclpy.logging.get_logger(name).fatal(f'invalid configuration: {exc}')
        _drop_placeholder()
        shutdown()
        return 2
    _drop_placeholder()
    # The policy once the node is built (every thread that exists then; later ones inherit
    # it): a node that starts beside a flying graph (a respawn) builds itself, ~0.3 s of
    # CPU, at the default policy instead of holding a core at the flying agents' own FIFO
    # priority, which does not time-slice (their commands came 15-25 ms late).
    policy = apply_sched_policy(asked)
    if kind == 'fifo' and policy == 'other':
        node.get_logger().warning(
            f'{SCHED_POLICY_ENV}={asked}: SCHED_FIFO not permitted here (CAP_SYS_NICE or '
            f'RLIMIT_RTPRIO), running with the default policy')
    apply_main_thread_policy(os.environ.get(SCHED_MAIN_ENV))
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    profile = _profiler(name)
    try:
        # No rclpy.ok() per callback (~2 us each, ~25 callbacks per step in the recorder):
        # spin_once on a context that was shut down raises ExternalShutdownException.
        while not getattr(node, 'done', False):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if profile is not None:
            profile.disable()
            profile.dump_stats(profile.path)
        code = int(getattr(node, 'exit_code', 0) or 0)
        if hasattr(node, 'close'):
            node.close()
        node.destroy_node()
        shutdown()
    return code
