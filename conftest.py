"""Project-wide pytest fixtures: loopback DDS, a unique ROS_DOMAIN_ID per test, and node
processes that are always ended by PID (also when a test fails or times out).

The domain of a test is claimed machine-wide (``processes.claim_domain_id``: a lock per
domain), not derived from the process id: several engineers' test runs share this machine,
and two runs on one domain see each other's topics (a simulator counting another run's
agents as its own, a probe receiving another run's messages).
"""
import itertools
import os
import pathlib

import pytest

# Jazzy turns message field type checks off by default; tests want them on.
os.environ.setdefault('ROS_PYTHON_CHECK_FIELDS', '1')
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

ROOT = pathlib.Path(__file__).resolve().parent
# Where each test starts looking for a free domain: a per-run offset, then the next one per
# test (so that consecutive tests do not reuse a domain whose DDS traffic may linger).
_STARTS = itertools.count(int(os.environ.get('PAYLOAD_TEST_DOMAIN_BASE', os.getpid() % 50)))


@pytest.fixture
def ros_domain_id() -> int:
    """A ROS_DOMAIN_ID that no other run on this machine holds while this test runs (set in
    os.environ for in-process rclpy too)."""
    from payload_bringup.processes import claim_domain_id
    with claim_domain_id(next(_STARTS)) as claim:
        old = os.environ.get('ROS_DOMAIN_ID')
        os.environ['ROS_DOMAIN_ID'] = str(claim.domain_id)
        yield claim.domain_id
        if old is None:
            os.environ.pop('ROS_DOMAIN_ID', None)
        else:
            os.environ['ROS_DOMAIN_ID'] = old


@pytest.fixture
def node_env(ros_domain_id, tmp_path) -> dict:
    """Environment for node processes of this test: its domain and its own ROS_LOG_DIR."""
    from payload_bringup.processes import ros_env
    return ros_env(ros_domain_id, tmp_path / 'ros_log')


@pytest.fixture
def processes(node_env, tmp_path, request):
    """A ProcessGroup whose processes are all ended (by PID) when the test ends."""
    from payload_bringup.processes import ProcessGroup
    group = ProcessGroup(env=node_env, log_dir=tmp_path / 'proc_logs')
    yield group
    codes = group.stop_all()
    rep = getattr(request.node, 'rep_call', None)
    if rep is not None and rep.failed:
        for proc in group.procs:
            print(f'----- {proc.name} (pid {proc.pid}, exit {codes.get(proc.name)}) -----')
            print(proc.log_text()[-4000:])


@pytest.fixture
def rclpy_context(ros_domain_id):
    """A fresh rclpy Context on this test's domain."""
    rclpy = pytest.importorskip('rclpy')
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    yield context
    rclpy.try_shutdown(context=context)


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, 'rep_' + rep.when, rep)
