"""Every ``package.xml`` declares what its package imports, and nothing it does not use.

rosdep, colcon's build order and anyone packaging this project read ``package.xml``; the
wheels of ``requirements.lock`` are only this repository's way to install the same things.
For each ament_python package the test walks the syntax tree of every module (imports at
any depth, lazy ones inside functions included) and maps each top-level name to its rosdep
key:

- the standard library: nothing to declare;
- ROS packages (``rclpy``, ``*_msgs``, ``rcl_interfaces``, ``builtin_interfaces``,
  ``ament_index_python``) and this workspace's packages: their own name;
- PyPI libraries with a rosdep key in rosdep's base list: ``numpy -> python3-numpy``,
  ``scipy -> python3-scipy``, ``yaml -> python3-yaml``, ``matplotlib -> python3-matplotlib``,
  ``tqdm -> python3-tqdm``, ``pytest -> python3-pytest``, ``numba -> python3-numba``;
- pure-PyPI libraries without one (``rosbags``, ``mcap``, ``filterpy``, ``dask``,
  ``distributed``): rosdep's pip-key
  convention ``python3-<name>-pip`` (a ``pip:`` rule of that name in a rosdep source list
  installs them; here ``requirements.lock`` does).

Modules of the package (``<pkg>/<pkg>/**.py``) need ``exec_depend`` (or ``depend``); its
tests and benchmarks (``test/``, ``benchmark/``, other ``*.py`` beside the package) need a
``test_depend`` or an exec one (the repository's helpers in ``tests/``, on pytest's path,
need none). The reverse is checked too: a declared dependency that no
module imports is an error, unless :data:`RUNTIME_ONLY` says why it is needed anyway.
"""
import ast
import pathlib
import sys
import xml.etree.ElementTree as ET

import pytest
from payload_common import topics as registry

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros_ws' / 'src'
# the repository's shared test helpers (tests/ is on pytest's path): no package to declare
TEST_HELPERS = {p.stem for p in (ROOT / 'tests').glob('*.py')}

PYPI_KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm', 'pytest': 'python3-pytest',
    'PIL': 'python3-pil', 'numba': 'python3-numba',
    # no rosdep key in the base list: pip-key convention
    'rosbags': 'python3-rosbags-pip', 'mcap': 'python3-mcap-pip',
    'filterpy': 'python3-filterpy-pip', 'dask': 'python3-dask-pip',
    'distributed': 'python3-distributed-pip',
}
# Extension modules that a workspace package's set-up builds from its own sources (its key).
BUILT_MODULES = {'payload_sim_kernels': 'payload_sim',     # payload_sim/build_kernels.py
                 'drone_agent_kernels': 'drone_agent',   # drone_agent/build_agent_kernels.py
                 # payload_controller/build_control_kernels.py
                 'payload_controller_kernels': 'payload_controller'}
ROS_NAMES = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'ament_index_python',
             'rosidl_runtime_py'}


def _registry_message_packages(*nodes) -> set:
    """Message packages of the topics that ``nodes`` publish or subscribe (the registry)."""
    return {t.type.split('/')[0] for t in registry.TOPICS.values()
            if set(nodes) & set(t.publishers + t.subscribers)}


# Declared but never imported, and why (exec_depend of something started or loaded by name).
# Nodes create their endpoints from the topics registry (payload_common.ros.topics imports
# each type's class by its name), so a node package needs the message packages of its
# nodes' topics; the recorder records every contract topic.
RUNTIME_ONLY = {
    'payload_sim': _registry_message_packages(registry.SIM),
    'payload_controller': _registry_message_packages(registry.CONTROLLER),
    'drone_agent': _registry_message_packages(*registry.AGENTS),
    # payload_bringup.sweep imports dask.distributed, a module of the distributed package
    'payload_bringup': _registry_message_packages(registry.RECORDER)
    | {'python3-distributed-pip'},
}


def workspace_packages() -> dict:
    """``{name: package folder}`` of every package.xml under ros_ws/src."""
    out = {}
    for xml in sorted(SRC.glob('*/package.xml')):
        out[ET.parse(xml).getroot().findtext('name')] = xml.parent
    return out


def declared(pkg_dir: pathlib.Path) -> tuple:
    """``(exec keys, test keys)`` of a package.xml (``depend`` counts as exec)."""
    root = ET.parse(pkg_dir / 'package.xml').getroot()
    exec_keys = {e.text.strip() for tag in ('exec_depend', 'depend', 'build_export_depend')
                 for e in root.iter(tag)}
    test_keys = {e.text.strip() for e in root.iter('test_depend')}
    return exec_keys, test_keys


def top_imports(path: pathlib.Path) -> set:
    """Top-level names of every absolute import in the module (any depth)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name.split('.')[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names


def rosdep_key(name: str, workspace: set) -> str | None:
    """The rosdep key of import ``name``; None for the standard library."""
    if name in sys.stdlib_module_names or name == '__future__':
        return None
    if name in PYPI_KEYS:
        return PYPI_KEYS[name]
    if name in BUILT_MODULES:
        return BUILT_MODULES[name]
    if name in workspace or name in ROS_NAMES or name.endswith('_msgs'):
        return name
    raise KeyError(f'import {name!r}: no rosdep key known (add it to PYPI_KEYS)')


def needed(name: str, pkg_dir: pathlib.Path, workspace: set) -> tuple:
    """``(exec keys, test-only keys, {key: [modules]})`` that the package's code imports."""
    exec_keys, test_keys, where = set(), set(), {}
    for path in sorted(pkg_dir.rglob('*.py')):
        rel = path.relative_to(pkg_dir)
        if rel.parts[0] in ('build', 'install', 'log') or rel.name == 'setup.py':
            continue
        in_package = rel.parts[0] == name
        for imp in top_imports(path):
            if not in_package and imp in TEST_HELPERS:
                continue
            key = rosdep_key(imp, workspace)
            if key is None or key == name:
                continue
            (exec_keys if in_package else test_keys).add(key)
            where.setdefault(key, []).append(str(rel))
    return exec_keys, test_keys - exec_keys, where


PACKAGES = workspace_packages()
PYTHON_PACKAGES = sorted(n for n, d in PACKAGES.items() if (d / 'setup.py').is_file())


def test_all_python_packages_found():
    assert {'payload_common', 'payload_sim', 'payload_controller', 'drone_agent',
            'payload_bringup'} <= set(PYTHON_PACKAGES)


@pytest.mark.parametrize('name', PYTHON_PACKAGES)
def test_package_xml_declares_every_import(name):
    pkg_dir = PACKAGES[name]
    exec_need, test_need, where = needed(name, pkg_dir, set(PACKAGES))
    exec_decl, test_decl = declared(pkg_dir)
    missing = {k: where[k] for k in exec_need - exec_decl}
    missing.update({k: where[k] for k in test_need - exec_decl - test_decl})
    assert not missing, f'{name}/package.xml lacks (key: importing modules): {missing}'


@pytest.mark.parametrize('name', PYTHON_PACKAGES)
def test_package_xml_declares_nothing_unused(name):
    pkg_dir = PACKAGES[name]
    exec_need, test_need, _ = needed(name, pkg_dir, set(PACKAGES))
    exec_decl, test_decl = declared(pkg_dir)
    unused = exec_decl - exec_need - RUNTIME_ONLY.get(name, set())
    unused |= test_decl - test_need - exec_need
    assert not unused, f'{name}/package.xml declares what no module imports: {sorted(unused)}'


def test_mapping_rejects_an_unknown_import():
    with pytest.raises(KeyError):
        rosdep_key('some_unlisted_library', set(PACKAGES))
    assert rosdep_key('json', set()) is None
    assert rosdep_key('yaml', set()) == 'python3-yaml'
    assert rosdep_key('nav_msgs', set()) == 'nav_msgs'


def test_walker_sees_lazy_and_nested_imports(tmp_path):
    mod = tmp_path / 'm.py'
    mod.write_text('import os\n\ndef f():\n    from scipy import linalg\n    import yaml.nodes\n'
                   '    from . import sibling\n')
    assert top_imports(mod) == {'os', 'scipy', 'yaml'}
