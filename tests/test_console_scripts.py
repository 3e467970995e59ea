"""Every console script resolves through the ament index exactly as `ros2 run` resolves it:
<prefix>/lib/<package>/<executable>, a script whose interpreter is the project's python."""
import os
import pathlib
import subprocess
import sys

import pytest

from payload_bringup.processes import resolve_executable

pytestmark = pytest.mark.ros

EXECUTABLES = [
    ('payload_sim', 'payload_sim_node'),
    ('payload_controller', 'payload_controller_node'),
    ('drone_agent', 'drone_agent_node'),
    ('payload_bringup', 'fly'),
    ('payload_bringup', 'analyze'),
    ('payload_bringup', 'recorder_node'),
]


@pytest.mark.parametrize('package,executable', EXECUTABLES)
def test_resolves_like_ros2_run(package, executable):
    from ament_index_python.packages import get_package_prefix
    exe = resolve_executable(package, executable)
    assert exe == pathlib.Path(get_package_prefix(package), 'lib', package, executable)
    assert os.access(exe, os.X_OK)
    shebang = exe.read_text().splitlines()[0]
    assert shebang.startswith('#!') and pathlib.Path(shebang[2:].strip()).name.startswith('python')


@pytest.mark.parametrize('package,executable', EXECUTABLES)
def test_entry_point_imports(package, executable):
    """The entry point's module imports and names a callable (no ROS graph needed)."""
    from importlib.metadata import entry_points
    (ep,) = [e for e in entry_points(group='console_scripts') if e.name == executable]
    code = f'import {ep.module} as m; assert callable(getattr(m, {ep.attr!r}))'
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_unknown_package_is_a_clear_error():
    with pytest.raises(FileNotFoundError, match='not found in AMENT_PREFIX_PATH'):
        resolve_executable('no_such_package', 'x')
    with pytest.raises(FileNotFoundError, match='has no executable'):
        resolve_executable('payload_sim', 'no_such_executable')
