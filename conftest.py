"""Project-wide pytest fixtures: loopback DDS, a unique ROS_DOMAIN_ID per test, and node
processes that are always ended by PID (also when a test fails or times out)."""
import itertools
import os
import pathlib

import pytest

# Jazzy turns message field type checks off by default; tests want them on.
os.environ.setdefault('ROS_PYTHON_CHECK_FIELDS', '1')
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

ROOT = pathlib.Path(__file__).resolve().parent
# Domain ids 1..100, starting from a per-run offset so that concurrent runs rarely collide.
_DOMAINS = itertools.count(int(os.environ.get('PAYLOAD_TEST_DOMAIN_BASE', os.getpid() % 50)))


def _next_domain() -> int:
    return next(_DOMAINS) % 100 + 1


@pytest.fixture
def ros_domain_id() -> int:
    """A fresh ROS_DOMAIN_ID for this test (set in os.environ for in-process rclpy too)."""
    domain = _next_domain()
    old = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    yield domain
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
