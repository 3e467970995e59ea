"""A warm standby of a node process: imported and waiting, started by one word (real time).

In real time ``./fly`` respawns a node that dies (payload_bringup.supervise). A new process
spends most of its start-up importing (an agent: about 1.3 s of CPU on this project's
machines, scipy and numpy through the link filter, rclpy), and the flight cannot wait that
long: a drone without commands flies on its own flight controller, and the scheme recovers
only from a short outage (docs/realtime.md). So in real time ``./fly`` keeps, for every node
it would respawn, one standby process that has imported the node's entry point and waits;
when the node dies, the standby is told ``go`` on its stdin and becomes the node: it calls
the entry point with the node's own arguments, so it inits rclpy, creates the node and
discovers the graph as a fresh process does. Nothing of the dead process is carried over
(its filter starts from its first measurements, its adaptive states from their initial
values). A new standby is started for the next death.

    python -m payload_common.ros.standby EXECUTABLE [ARG ...]

``EXECUTABLE`` is the node's console script (as installed by colcon: its
``EASY-INSTALL-ENTRY-SCRIPT`` line names the distribution and the entry point). Besides the
node's module it imports the type support of every message type of the topic registry
(payload_common.topics: about 0.14 s of a node's construction otherwise).

It also brings up its DDS participant ahead: ``rclpy.init`` with the node's own arguments
(remaps, parameter files) and a placeholder node (``standby_<pid>``: no parameter
services, no rosout, no global arguments, so no endpoint anyone writes to), so the rest of
the graph has discovered the participant long before it is needed. On ``go`` the node is
created in that context (payload_common.ros.node_runtime.run does not init twice) and only
its endpoints are new; the placeholder is destroyed once the node exists. Measured
(docs/realtime.md): a fresh participant that starts right after another was SIGKILLed got
its first samples 1.6-3.4 s after its node existed, the same with only UDP, and 0.01 s
when started 3 s later; one brought up ahead got them in 0.013-0.017 s, kill or not.

While it waits the process runs at ``SCHED_IDLE`` (it takes no CPU from the flight while
importing and while its participant is discovered); on ``go`` every thread of it (the DDS
threads included) returns to ``SCHED_OTHER`` before the node starts (the node then applies
its own policy, payload_common.ros.node_runtime). End of stdin without ``go`` (the flight
ended) exits 0 without starting anything.
"""
from __future__ import annotations

import os
import pathlib
import re
import sys

GO = 'go'
_ENTRY = re.compile(r"EASY-INSTALL-ENTRY-SCRIPT: '([^'=]+)==[^']*','([^']+)','([^']+)'")


def entry_point_of(executable: str | os.PathLike) -> tuple:
    """``(distribution, group, name)`` of a colcon/setuptools console script; ValueError if
    the file is not one."""
    path = pathlib.Path(executable)
    try:
        head = path.read_text(errors='replace')[:4096]
    except OSError as exc:
        raise ValueError(f'standby: cannot read {path}: {exc}') from None
    m = _ENTRY.search(head)
    if m is None:
        raise ValueError(f'standby: {path} is not a console script with an '
                         'EASY-INSTALL-ENTRY-SCRIPT line')
    return m.group(1), m.group(2), m.group(3)


def load(executable: str | os.PathLike):
    """The entry-point function of ``executable`` (imports its module)."""
    from importlib.metadata import distribution
    dist, group, name = entry_point_of(executable)
    for ep in distribution(dist).entry_points:
        if ep.group == group and ep.name == name:
            return ep.load()
    raise ValueError(f'standby: no entry point {group}:{name} in {dist}')


# What rclpy's Node itself creates: parameter events, rosout, the parameter services.
NODE_INTERFACES = ('rcl_interfaces.msg.ParameterEvent', 'rcl_interfaces.msg.Log',
                   'rcl_interfaces.srv.DescribeParameters', 'rcl_interfaces.srv.GetParameters',
                   'rcl_interfaces.srv.GetParameterTypes', 'rcl_interfaces.srv.ListParameters',
                   'rcl_interfaces.srv.SetParameters',
                   'rcl_interfaces.srv.SetParametersAtomically')


def import_type_support() -> None:
    """Import every registry message type and its C type support (what create_publisher
    and create_subscription would import on first use), and those of the interfaces rclpy's
    Node creates itself (:data:`NODE_INTERFACES`)."""
    import importlib
    from payload_common import topics
    from payload_common.ros.topics import msg_class
    for type_name in sorted({t.type for t in topics.TOPICS.values()}):
        cls = msg_class(type_name)
        cls.__class__.__import_type_support__()
    for path in NODE_INTERFACES:
        module, name = path.rsplit('.', 1)
        cls = getattr(importlib.import_module(module), name)
        cls.__class__.__import_type_support__()


def _set_policy(policy: int) -> None:
    """``policy`` for every thread of the process (Linux: per thread; new threads inherit
    the policy of the thread that starts them)."""
    tids = ([int(t) for t in os.listdir('/proc/self/task')]
            if os.path.isdir('/proc/self/task') else [0])
    for tid in tids:
        try:
            os.sched_setscheduler(tid, policy, os.sched_param(0))
        except (AttributeError, OSError):
            pass  # not on Linux, a thread that ended, or not allowed: it only competes


def bring_up_participant(executable, args: list):
    """``rclpy.init`` with the node's arguments and a placeholder node that creates the
    context's DDS participant (module doc); returns the placeholder."""
    import rclpy
    rclpy.init(args=[str(executable), *args])
    return rclpy.create_node(f'standby_{os.getpid()}', use_global_arguments=False,
                             start_parameter_services=False, enable_rosout=False)


def main(argv: list | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        print('usage: python -m payload_common.ros.standby EXECUTABLE [ARG ...]',
              file=sys.stderr)
        return 2
    executable, args = argv[0], argv[1:]
    _set_policy(getattr(os, 'SCHED_IDLE', 0))
    try:
        func = load(executable)   # the node module: rclpy and the cores come with it
        import_type_support()
    except (ValueError, ImportError) as exc:
        print(f'standby: {exc}', file=sys.stderr, flush=True)
        return 2
    from payload_common.ros import node_runtime
    placeholder = bring_up_participant(executable, args)
    print(f'standby: {pathlib.Path(executable).name} imported, participant up, waiting',
          flush=True)
    word = sys.stdin.readline().strip()
    if word != GO:
        placeholder.destroy_node()
        node_runtime.shutdown()
        return 0
    _set_policy(getattr(os, 'SCHED_OTHER', 0))
    node_runtime.hand_over_from(placeholder)
    print(f'standby: {GO}: starting {pathlib.Path(executable).name}', flush=True)
    sys.argv = [str(executable), *args]
    result = func()
    return int(result or 0)


if __name__ == '__main__':
    raise SystemExit(main())
