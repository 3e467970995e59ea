"""Architecture rules, checked on the syntax tree of every module of every package.

Every ``.py`` file of ``ros_ws/src/<package>/<package>/`` (subpackages included) is parsed
and all its imports are collected, at any depth (a lazy import inside a function counts as
much as one at the top):

- ROS is imported only at the edge: ``rclpy`` and the interface packages (``*_msgs``,
  ``rcl_interfaces``, ``builtin_interfaces``) only in node files (``*_node.py``), the ROS-side
  layer (the ``payload_common.ros`` package) and the bring-up modules that run a ROS process
  themselves (:data:`ROS_BRINGUP`).
- Dependencies point one way: ``payload_msgs <- payload_common <- {payload_sim,
  payload_controller, drone_agent} <- payload_bringup``. payload_common imports none of the
  others; the three node packages import neither each other nor payload_bringup.
- Cores (every module of payload_common, payload_sim, payload_controller and drone_agent
  that is neither a node file nor ROS layer) import only the standard library, the
  numerical libraries (numpy, scipy, filterpy's Kalman predict/update, numba for the
  simulator's, the drone agent's and the controller's kernels), yaml (the parameter file
  format of payload_common.params), other cores and the extension modules built from cores
  (:data:`BUILT_FROM_CORES`).
- No import cycle among the project's modules (lazy imports included).
- The code is flake8-clean (99 columns).
"""
import ast
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros_ws' / 'src'
COMMON = 'payload_common'
NODE_PACKAGES = ('payload_sim', 'payload_controller', 'drone_agent')
BRINGUP = 'payload_bringup'
PACKAGES = (COMMON, *NODE_PACKAGES, BRINGUP)
ROS_NAMES = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'rosidl_runtime_py',
             'rosgraph_msgs', 'tf2_msgs'}
CORE_THIRD_PARTY = {'numpy', 'scipy', 'filterpy', 'yaml', 'numba'}
# Extension modules compiled at set-up from a core (payload_sim/build_kernels.py,
# drone_agent/build_agent_kernels.py, payload_controller/build_control_kernels.py)
BUILT_FROM_CORES = {'payload_sim_kernels': 'payload_sim.kernels',
                    'drone_agent_kernels': 'drone_agent.agent_kernels',
                    'payload_controller_kernels': 'payload_controller.control_kernels'}
ROS_LAYER_PACKAGE = 'payload_common.ros'
# Bring-up modules that are ROS processes themselves: the launcher watches /sim/status.
ROS_BRINGUP = {'payload_bringup.graph'}


class Module:
    """One module of the workspace: dotted name, file, and the imports it makes."""

    def __init__(self, name: str, path: pathlib.Path) -> None:
        self.name = name
        self.path = path
        self.package = name.split('.')[0]
        self.imports = imported_names(path, name)

    @property
    def tops(self) -> set:
        return {n.split('.')[0] for n in self.imports}

    @property
    def is_node(self) -> bool:
        return self.path.name.endswith('_node.py')

    @property
    def is_ros_layer(self) -> bool:
        return self.name == ROS_LAYER_PACKAGE or self.name.startswith(ROS_LAYER_PACKAGE + '.')

    @property
    def is_core(self) -> bool:
        return self.package != BRINGUP and not self.is_node and not self.is_ros_layer


def imported_names(path: pathlib.Path, module: str) -> set:
    """Dotted names imported by ``path`` (any depth; relative imports resolved).

    ``from a.b import c`` gives ``a.b`` and ``a.b.c`` (c may be a module or an attribute;
    :func:`resolve` keeps what exists).
    """
    is_pkg = path.name == '__init__.py'
    parts = module.split('.')
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = parts if is_pkg else parts[:-1]
                base = base[:len(base) - (node.level - 1)]
                mod = '.'.join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            names.add(mod)
            names.update(f'{mod}.{a.name}' for a in node.names if a.name != '*')
    return names


def modules(src: pathlib.Path = SRC, packages=PACKAGES) -> dict:
    """``{dotted name: Module}`` of every module of ``packages`` under ``src``."""
    out = {}
    for pkg in packages:
        top = src / pkg / pkg
        for path in sorted(top.rglob('*.py')):
            rel = path.relative_to(top.parent).with_suffix('')
            parts = list(rel.parts)
            if parts[-1] == '__init__':
                parts = parts[:-1]
            name = '.'.join(parts)
            out[name] = Module(name, path)
    return out


MODULES = modules()


def resolve(name: str, known) -> str | None:
    """The project module that import ``name`` loads (longest existing prefix), or None."""
    parts = name.split('.')
    for k in range(len(parts), 0, -1):
        cand = '.'.join(parts[:k])
        if cand in known:
            return cand
    return None


def ros_imports(mod: Module) -> set:
    return {t for t in mod.tops if t in ROS_NAMES or t.endswith('_msgs')}


def test_every_module_is_walked():
    """The walk finds every package module (not a hand-kept list)."""
    files = {p for pkg in PACKAGES for p in (SRC / pkg / pkg).rglob('*.py')}
    assert {m.path for m in MODULES.values()} == files
    assert len([m for m in MODULES.values() if m.package == COMMON]) >= 11
    for name in ('payload_common.so3', 'payload_sim.sim_node', 'payload_bringup.analyze'):
        assert name in MODULES


def test_ros_only_in_nodes_and_the_ros_layer():
    bad = {m.name: sorted(ros_imports(m)) for m in MODULES.values()
           if ros_imports(m) and not (m.is_node or m.is_ros_layer or m.name in ROS_BRINGUP)}
    assert not bad, f'rclpy or message packages imported outside the ROS edge: {bad}'


def _project_deps(mod: Module) -> set:
    return {t for t in mod.tops if t in PACKAGES} - {mod.package}


def test_dependencies_point_one_way():
    allowed = {COMMON: set(), BRINGUP: set(PACKAGES)}
    allowed.update({p: {COMMON} for p in NODE_PACKAGES})
    bad = {m.name: sorted(_project_deps(m) - allowed[m.package]) for m in MODULES.values()
           if _project_deps(m) - allowed[m.package]}
    assert not bad, f'sideways or backwards imports: {bad}'


def test_cores_import_only_numerics_and_other_cores():
    bad = {}
    for m in MODULES.values():
        if not m.is_core:
            continue
        wrong = set()
        for name in m.imports:
            top = name.split('.')[0]
            if top in sys.stdlib_module_names or top in CORE_THIRD_PARTY or top == '__future__':
                continue
            target = resolve(BUILT_FROM_CORES.get(name, name), MODULES)
            if target is None or not MODULES[target].is_core:
                wrong.add(name)
        if wrong:
            bad[m.name] = sorted(wrong)
    assert not bad, f'cores importing more than numerics and other cores: {bad}'


def import_cycles(mods: dict) -> list:
    """Strongly connected components (size > 1, or a self-import) of the import graph."""
    graph = {n: {t for t in (resolve(i, mods) for i in m.imports) if t and t != n}
             for n, m in mods.items()}
    # a package's __init__ is imported by its submodules' import statements only when it is
    # named; 'from pkg import mod' resolves to pkg.mod above, so no false package edges
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    assert import_cycles(MODULES) == []


def _tree(tmp_path, files: dict) -> dict:
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return modules(tmp_path, ('pkg',))


def test_walker_finds_lazy_relative_and_nested_imports(tmp_path):
    mods = _tree(tmp_path, {
        'pkg/pkg/__init__.py': '',
        'pkg/pkg/a.py': 'def f():\n    from pkg import b\n    return b\n',
        'pkg/pkg/b.py': 'from . import c\n',
        'pkg/pkg/c.py': 'import numpy\n\nclass K:\n    def g(self):\n'
                        '        import rclpy.node\n        from .sub import d\n',
        'pkg/pkg/sub/__init__.py': '',
        'pkg/pkg/sub/d.py': 'from .. import a\n',
    })
    assert 'rclpy.node' in mods['pkg.c'].imports and 'numpy' in mods['pkg.c'].tops
    assert resolve('pkg.sub.d', mods) == 'pkg.sub.d'
    assert import_cycles(mods) == [['pkg.a', 'pkg.b', 'pkg.c', 'pkg.sub.d']]


def test_importing_payload_common_cores_imports_no_ros():
    """Import every core module of payload_common with only its source on the path."""
    cores = sorted(m.name for m in MODULES.values() if m.package == COMMON and m.is_core
                   and m.name != COMMON)
    assert cores
    code = (f'import sys, importlib\nfor m in {cores!r}:\n    importlib.import_module(m)\n'
            'bad = [m for m in sys.modules if m.split(".")[0] == "rclpy" or m.endswith("_msgs")]\n'
            'assert not bad, bad\n')
    subprocess.run([sys.executable, '-c', code], check=True,
                   env={'PYTHONPATH': str(SRC / COMMON), 'PATH': '/usr/bin:/bin'})


def test_flake8_clean():
    flake8 = pytest.importorskip('flake8')
    assert flake8
    targets = [str(SRC), str(ROOT / 'tests'), str(ROOT / 'tools'), str(ROOT / 'conftest.py')]
    proc = subprocess.run([sys.executable, '-m', 'flake8', '--max-line-length', '99',
                           '--exclude', 'build,install,log,__pycache__', *targets],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-5000:]


def test_every_package_states_its_rule():
    """Each package's ``__init__`` docstring says what may import ROS there (its rule)."""
    missing = []
    for pkg in PACKAGES:
        doc = ast.get_docstring(ast.parse((SRC / pkg / pkg / '__init__.py').read_text()))
        if not doc or 'Rule:' not in doc or 'rclpy' not in doc:
            missing.append(pkg)
    assert not missing, f'__init__ docstring without its rule: {missing}'
