"""Architecture rules, checked on the sources (as nav2 checks its layering in CI).

- rclpy is imported only by node files (``*_node.py``) and the bring-up tools that start
  or watch a graph (payload_bringup/graph.py).
- Message packages are imported only by node files, ``conversions.py`` and
  ``ros_params.py`` (cores never see a message).
- Dependencies point one way: payload_common imports no node package; no node package
  imports another one (shared code lives in payload_common); payload_bringup may import all.
- The code is flake8-clean (99 columns).
"""
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros_ws' / 'src'
NODE_PACKAGES = ('payload_sim', 'payload_controller', 'drone_agent')
MSG_PACKAGES = ('payload_msgs', 'geometry_msgs', 'nav_msgs', 'sensor_msgs', 'std_msgs',
                'rosgraph_msgs', 'tf2_msgs', 'builtin_interfaces', 'rcl_interfaces')
RCLPY_ALLOWED = {'graph.py', 'node_runtime.py'}  # node_runtime: the shared ROS layer of nodes
MSGS_ALLOWED = {'conversions.py', 'ros_params.py', 'graph.py', 'node_runtime.py'}


def _sources():
    for path in sorted(SRC.glob('*/*/*.py')):
        if path.parent.name == path.parents[1].name:  # package module, not test/ or setup
            yield path


def _imports(path: pathlib.Path) -> set:
    names = set()
    for line in path.read_text().splitlines():
        m = re.match(r'\s*(?:from\s+([\w.]+)\s+import|import\s+([\w.]+))', line)
        if m:
            names.add((m.group(1) or m.group(2)).split('.')[0])
    return names


def test_rclpy_only_in_nodes():
    bad = [str(p.relative_to(SRC)) for p in _sources()
           if 'rclpy' in _imports(p) and not p.name.endswith('_node.py')
           and p.name not in RCLPY_ALLOWED]
    assert not bad, f'rclpy imported outside node files: {bad}'


def test_messages_only_at_the_boundary():
    bad = [str(p.relative_to(SRC)) for p in _sources()
           if _imports(p) & set(MSG_PACKAGES) and not p.name.endswith('_node.py')
           and p.name not in MSGS_ALLOWED]
    assert not bad, f'message packages imported by cores: {bad}'


def test_dependencies_point_one_way():
    bad = []
    for p in _sources():
        pkg = p.parents[1].name
        deps = _imports(p) & (set(NODE_PACKAGES) | {'payload_bringup'})
        if pkg == 'payload_common' and deps:
            bad.append((str(p.relative_to(SRC)), deps))
        if pkg in NODE_PACKAGES and deps - {pkg}:
            bad.append((str(p.relative_to(SRC)), deps - {pkg}))
    assert not bad, f'sideways or backwards imports: {bad}'


def test_importing_payload_common_imports_no_ros():
    code = ('import sys; import payload_common.so3, payload_common.amfc, '
            'payload_common.params, payload_common.reference, payload_common.wire, '
            'payload_common.lockstep, payload_common.frames; '
            'assert "rclpy" not in sys.modules, "rclpy imported"')
    env_path = str(SRC / 'payload_common')
    subprocess.run([sys.executable, '-c', code], check=True,
                   env={'PYTHONPATH': env_path, 'PATH': '/usr/bin:/bin'})


def test_flake8_clean():
    flake8 = pytest.importorskip('flake8')
    assert flake8
    targets = [str(SRC), str(ROOT / 'tests'), str(ROOT / 'tools'), str(ROOT / 'conftest.py')]
    proc = subprocess.run([sys.executable, '-m', 'flake8', '--max-line-length', '99',
                           '--exclude', 'build,install,log,__pycache__', *targets],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-5000:]
