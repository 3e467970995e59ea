"""Start-up cost guards (docs/realtime.md, "Start-up"): what a node process imports before
its first step. scipy.linalg costs each node ~0.4 s of CPU at start (seven processes on two
cores); only reference paths use it, and they import it on first use."""
import subprocess
import sys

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
