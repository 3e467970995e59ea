"""Start-up cost guards (docs/realtime.md, "Start-up"): what a node process imports before
its first step. scipy.linalg costs each node ~0.4 s of CPU at start (seven processes on two
cores); only reference paths use it, and they import it on first use."""
import os
import pathlib
import subprocess
import sys

import pytest

NODE_MODULES = ('drone_agent.drone_agent_node', 'payload_controller.controller_node',
                'payload_sim.sim_node', 'payload_bringup.recorder_node',
                'payload_bringup.fly', 'payload_bringup.graph')


def test_no_node_imports_scipy_at_start():
    code = ('import importlib, sys\n'
            f'for m in {NODE_MODULES!r}:\n'
            '    importlib.import_module(m)\n'
            'print(sorted(m for m in sys.modules if m == "scipy" or m.startswith("scipy.")))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == '[]', out.stdout


def test_the_reference_paths_still_find_scipy():
    code = ('import numpy as np\n'
            'from payload_common import amfc\n'
            'from drone_agent import link_kf\n'
            'e = amfc.expm(np.zeros((2, 2)))\n'
            'assert (e == np.eye(2)).all(), e\n'
            'cfg = link_kf.LinkKfConfig(rho_payload=np.zeros(3), link_length=1.0,\n'
            '                           sigma_pos=0.01, sigma_acc=0.1, sigma_acc_model=0.0,\n'
            '                           sigma_rate_init=1.0)\n'
            'f_d = link_kf.matrices_eq30(cfg, 0.005)[0]\n'
            'assert abs(f_d[0, 3] - 0.005) < 1e-15, f_d\n'
            'print("ok")\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr


def test_forkable_nodes_are_the_console_scripts_of_setup_py():
    """processes.FORKABLE names, for each node, the module whose main its console script
    calls (a fork calls the same main with the same argv)."""
    import re
    from payload_bringup import processes
    root = pathlib.Path(__file__).resolve().parents[1] / 'ros_ws' / 'src'
    scripts = {}
    for setup in root.glob('*/setup.py'):
        for exe, module in re.findall(r"'(\w+) = ([\w.]+):main'", setup.read_text()):
            scripts[(setup.parent.name, exe)] = module
    for key, module in processes.FORKABLE.items():
        assert scripts.get(key) == module, (key, module, scripts.get(key))


FAKE_NODE = '''
import os, sys
def main(args):
    print('argv', args)
    print('env', os.environ.get('FAKE_NODE_VAR'), os.environ.get('PAYLOAD_SCHED_POLICY'))
    print('session leader', os.getsid(0) == os.getpid())
    try:
        os.fstat(int(os.environ['FAKE_PARENT_FD']))
        print('parent fd open')
    except OSError:
        print('parent fd closed')
    print('to stderr', file=sys.stderr)
    mode = args[-1]
    if mode == 'exit3':
        raise SystemExit(3)
    if mode == 'text':
        raise SystemExit('bad configuration')
    if mode == 'crash':
        raise RuntimeError('node crashed')
    if mode == 'sleep':
        import time
        time.sleep(60)
'''


@pytest.fixture
def fake_node(tmp_path, monkeypatch):
    """processes.FORKABLE's agent entry replaced by a module that reports what it got."""
    from payload_bringup import processes
    (tmp_path / 'fake_node_mod.py').write_text(FAKE_NODE)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(processes.FORKABLE, ('drone_agent', 'drone_agent_node'),
                        'fake_node_mod')
    parent_file = open(tmp_path / 'parent_only', 'w')
    group = processes.ProcessGroup(
        env={**os.environ, 'FAKE_NODE_VAR': 'from env',
             'FAKE_PARENT_FD': str(parent_file.fileno())},
        log_dir=tmp_path / 'logs', env_by_name={'drone_2': {'PAYLOAD_SCHED_POLICY': 'batch'}})
    yield group
    group.stop_all(timeout_s=2.0)
    parent_file.close()


def _forked(group, name, mode):
    proc = group.start_node(name, 'drone_agent', 'drone_agent_node',
                            ['--ros-args', '-p', 'x:=1', mode], fork=True)
    assert proc.popen.__class__.__name__ == 'ForkedPopen'
    return proc


def test_a_forked_node_gets_its_argv_env_log_session_and_no_parent_fds(fake_node):
    proc = _forked(fake_node, 'drone_2', 'ok')
    assert proc.popen.wait(30) == 0
    log = proc.log_text()
    assert "'--ros-args', '-p', 'x:=1', 'ok']" in log and 'drone_agent_node' in log
    assert 'env from env batch' in log
    assert 'session leader True' in log
    assert 'parent fd closed' in log
    assert 'to stderr' in log


def test_a_forked_nodes_exit_codes_reach_the_group(fake_node):
    codes = {mode: _forked(fake_node, f'drone_{i + 1}', mode)
             for i, mode in enumerate(('exit3', 'text', 'crash'))}
    got = {m: p.popen.wait(30) for m, p in codes.items()}
    assert got == {'exit3': 3, 'text': 1, 'crash': 1}
    assert 'bad configuration' in codes['text'].log_text()
    assert 'RuntimeError: node crashed' in codes['crash'].log_text()


def test_a_forked_node_is_ended_by_its_pid(fake_node):
    proc = _forked(fake_node, 'drone_1', 'sleep')
    with pytest.raises(subprocess.TimeoutExpired):
        proc.popen.wait(0.2)
    assert proc.popen.poll() is None
    code = fake_node.stop(proc, timeout_s=2.0)
    assert code == -2 or code == 1, code   # SIGINT: KeyboardInterrupt in the sleep
    assert proc.popen.poll() == code


def test_without_fork_the_node_is_its_executable(fake_node):
    proc = fake_node.start_node('drone_1', 'drone_agent', 'drone_agent_node',
                                ['--ros-args', '-p', 'drone_index:=9'], fork=False)
    assert isinstance(proc.popen, subprocess.Popen)
    assert proc.popen.wait(60) != 0   # the real node rejects drone_index 9


def test_start_graph_asks_the_group_to_fork_only_when_told(tmp_path):
    from payload_bringup import graph

    class Group:
        def __init__(self):
            self.calls = []

        def start_node(self, name, package, executable, args, **kwargs):
            self.calls.append((name, kwargs))

    for fork in (False, True):
        group = Group()
        graph.start_graph(group, tmp_path / 'params.yaml', tmp_path / 'bag', fork=fork)
        assert [n for n, _ in group.calls] == ['recorder', 'payload_controller', 'drone_1',
                                               'drone_2', 'drone_3', 'drone_4', 'payload_sim']
        assert all(kw == ({'fork': True} if fork else {}) for _, kw in group.calls), group.calls
