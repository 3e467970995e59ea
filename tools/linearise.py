#!/usr/bin/env python3
"""Eigenvalues of the whole closed loop linearised at hover (docs/decisions.md section 12).

One control period of the in-process loop (sensors -> payload controller -> four agents ->
rotors -> dynamics, ``payload_bringup.inprocess``'s dataflow) is a map ``x_{k+1} = F(x_k)``
of every state: the simulator's packed state, accelerations and rotor thrusts, the
controller's and the agents' states (AMFCs, Kalman filters, differentiators, weight
estimates). The script flies the paper's scenario with the reference held at its start
point (``reference.<x|y>.amplitude = 0``) and the sensor noise drawn as zeros (the agents
keep their noise models) for ``--settle`` seconds, then takes the Jacobian of ``F`` by
central differences (relative step 1e-6) and prints the least stable modes: ``|z|``,
``s = ln(z) / dt`` [1/s] and the states with the largest eigenvector entries.

Caveat: at the exact noise-free hover the Levant differentiator's ``k1 |s|^1/2`` term has
no gain, so the default ``ff4_angle.mode = levant`` shows a ~1.6 Hz "unstable" mode even in
configurations that fly; pass ``--set gains.tracking.ff4_angle.mode=filtered`` (what the
figures of section 12 use).

``--moving``: the paper's reference instead of the hover; the Jacobian is then that of the
step at ``t = --settle`` on the trajectory (frozen time: a heuristic for modes much faster
than the reference, 0.3-0.6 rad/s).

``--without PAT[,PAT]``: eigenvalues with the states whose label contains a pattern frozen
(rows/columns removed), e.g. ``weight`` (the mass estimates) or ``1/amfc1/`` (AMFC-1).

Usage::

    .venv/bin/python tools/linearise.py --set drones.mass=[1.5,1.5,1.5,1.5] \\
        --set gains.tracking.ff4_angle.mode=filtered [--settle 3] [--top 4] [--without weight]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ('payload_common', 'payload_sim', 'payload_controller', 'drone_agent',
            'payload_bringup'):
    sys.path.insert(0, str(ROOT / 'ros_ws' / 'src' / pkg))

import numpy as np  # noqa: E402
from drone_agent import config as agent_config  # noqa: E402
from payload_bringup.inprocess import agent_inputs, build, controller_inputs  # noqa: E402
from payload_common import params  # noqa: E402
from payload_controller import config as ctrl_config  # noqa: E402
from payload_sim import dynamics, simulator  # noqa: E402

YAML = ROOT / 'ros_ws/src/payload_bringup/config/payload_transport.yaml'
HOVER = {'reference.x.amplitude': [0.0], 'reference.y.amplitude': [0.0],
         'reference.y.offset': 4.2}       # initial.position: the reference's start point


class ZeroNoise:
    """Stands in for the simulator's generator: every noise draw is 0."""

    def standard_normal(self, n):
        return np.zeros(n)


def _leaves(obj, path, out):
    if isinstance(obj, dynamics.SystemState):
        out.append((path + ('_packed',), obj._packed.size))
    elif isinstance(obj, np.ndarray):
        if obj.dtype.kind == 'f':
            out.append((path, obj.size))
    elif isinstance(obj, float):
        out.append((path, 1))
    elif isinstance(obj, (tuple, list)):
        for j, v in enumerate(obj):
            _leaves(v, path + (j,), out)
    elif hasattr(obj, '__dict__') and not isinstance(obj, (np.random.Generator, ZeroNoise)):
        for k, v in sorted(obj.__dict__.items()):
            _leaves(v, path + (k,), out)


def _get(obj, path):
    for p in path:
        obj = obj[p] if isinstance(p, int) else (obj._packed if p == '_packed'
                                                 else obj.__dict__[p])
    return obj


def _replace(obj, path, value):
    """Copy of ``obj`` with the leaf at ``path`` replaced (the cores' states are frozen)."""
    if not path:
        return value
    p = path[0]
    if isinstance(obj, dynamics.SystemState):
        return dynamics._state_from_packed(np.array(value, dtype=float))
    if isinstance(obj, (tuple, list)):
        items = list(obj)
        items[p] = _replace(obj[p], path[1:], value)
        return tuple(items) if isinstance(obj, tuple) else items
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    new.__dict__[p] = _replace(obj.__dict__[p], path[1:], value)
    return new


class Loop:
    """The closed loop at hover as a map of all its states."""

    def __init__(self, overrides: dict, settle_s: float, hover: bool = True):
        flat = params.load_files([YAML], {'duration_s': max(settle_s, 1.0), 'seed': 0,
                                          **(HOVER if hover else {}), **overrides})
        self.cores = build(flat)
        self.cores.sim.rng = ZeroNoise()
        self.ctrl_step = ctrl_config.law(self.cores.ctrl_cfg).step
        self.agent_steps = [agent_config.law(c).step for c in self.cores.agent_cfgs]
        self.full = [self.cores.sim, self.cores.ctrl_state, self.cores.agent_states]
        for _ in range(int(round(settle_s / self.cores.dt))):
            self.full = self.step(self.full)
        self.paths = []
        _leaves(self.full, (), self.paths)
        self.n = sum(s for _, s in self.paths)

    def step(self, full):
        c = self.cores
        sim, ctrl, agents = full
        meas = simulator.measure(c.sim_cfg, sim)
        t = sim.t_ns(c.sim_cfg) * 1e-9
        ctrl, out = self.ctrl_step(c.ctrl_cfg, ctrl, controller_inputs(meas), t, c.dt)
        nxt, cmds = [], []
        for i in range(4):
            s, o = self.agent_steps[i](c.agent_cfgs[i], agents[i],
                                       agent_inputs(meas, out.links[i], i), c.dt)
            nxt.append(s)
            cmds.append(o)
        sim = simulator.advance(c.sim_cfg, sim, np.array([o.thrust for o in cmds]),
                                np.array([o.torque_body for o in cmds]))
        return [sim, ctrl, nxt]

    def vector(self, full) -> np.ndarray:
        return np.concatenate([np.ravel(np.asarray(_get(full, p), dtype=float))
                               for p, _ in self.paths])

    def from_vector(self, v: np.ndarray):
        full, k = self.full, 0
        for p, size in self.paths:
            old = _get(self.full, p)
            val = (v[k:k + size].reshape(np.shape(old)) if isinstance(old, np.ndarray)
                   else float(v[k]))
            full = _replace(full, p, val)
            k += size
        return full

    def jacobian(self, rel: float = 1e-6) -> np.ndarray:
        x0 = self.vector(self.full)
        jac = np.zeros((self.n, self.n))
        for j in range(self.n):
            h = rel * max(1.0, abs(x0[j]))
            xp, xm = x0.copy(), x0.copy()
            xp[j] += h
            xm[j] -= h
            jac[:, j] = (self.vector(self.step(self.from_vector(xp)))
                         - self.vector(self.step(self.from_vector(xm)))) / (2.0 * h)
        return jac

    def labels(self) -> list:
        out = []
        for p, size in self.paths:
            name = '/'.join(map(str, p))
            out += [f'{name}[{i}]' if size > 1 else name for i in range(size)]
        return out


def modes(jac: np.ndarray, dt: float, labels: list, top: int) -> list:
    """``(|z|, s, [(label, weight)])`` of the ``top`` least stable modes (one per pair)."""
    w, vec = np.linalg.eig(jac)
    out = []
    for k in np.argsort(-np.abs(w)):
        if abs(w[k]) < 1e-9 or w[k].imag < -1e-12:
            continue
        mag = np.abs(vec[:, k])
        idx = np.argsort(-mag)[:6]
        out.append((abs(w[k]), np.log(w[k]) / dt,
                    [(labels[i], mag[i] / mag.max()) for i in idx]))
        if len(out) >= top:
            break
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE')
    ap.add_argument('--settle', type=float, default=3.0)
    ap.add_argument('--top', type=int, default=4)
    ap.add_argument('--without', action='append', default=[], metavar='PAT[,PAT]')
    ap.add_argument('--moving', action='store_true', help='the paper\'s reference instead of '
                    'the hover: the Jacobian at t = --settle on the trajectory (frozen time)')
    args = ap.parse_args(argv)
    over = {}
    for item in args.set:
        name, _, text = item.partition('=')
        try:
            over[name] = json.loads(text)
        except json.JSONDecodeError:
            over[name] = text
    loop = Loop(over, args.settle, hover=not args.moving)
    jac = loop.jacobian()
    labels = loop.labels()
    print(f'{loop.n} states; least stable modes:')
    for z, s, parts in modes(jac, loop.cores.dt, labels, args.top):
        print(f'  |z| = {z:.6f}  s = {s.real:+.3f} +- {abs(s.imag):.2f}j 1/s  '
              + ', '.join(f'{lab} {wt:.2f}' for lab, wt in parts))
    for pat in args.without:
        keep = [i for i, lab in enumerate(labels) if not any(p in lab for p in pat.split(','))]
        z = np.linalg.eigvals(jac[np.ix_(keep, keep)])
        k = int(np.argmax(np.abs(z)))
        s = np.log(z[k]) / loop.cores.dt
        print(f'  without {pat}: max |z| = {abs(z[k]):.6f}  s = {s.real:+.3f} '
              f'+- {abs(s.imag):.2f}j 1/s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
