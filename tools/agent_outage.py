"""How long an agent may be out before the flight is lost (in process, no ROS, deterministic).

Drone ``--drone`` gets no command from ``--kill`` to ``--back`` [s of sim time]: its own
flight controller flies it (payload_sim.flight_controller: hold, then level with the last
thrust), as when ``./fly --timing realtime --kill I@T`` kills its agent; from ``--back`` its
agent commands again, restarted from its initial states (``--keep-state``: as it was, i.e. a
radio outage rather than a restart; ``--keep FIELD ...``: restarted but these fields of its
state kept). The other agents and the controller run every step (the graph in real time
with no other delay); ``--radio-delay N``: every agent computes with the radio of N steps
ago, used as it is (the ``fresh`` case of drone_agent.radio_fallback at N = 1), or carried
forward by its age with ``--align``. Prints whether the flight holds and the position
error after the agent is back.

    .venv/bin/python tools/agent_outage.py --kill 6 --back 6.75 --seed 4
"""
import argparse
import dataclasses

import numpy as np
from drone_agent import config as agent_config
from drone_agent import radio_fallback
from payload_bringup import fly, inprocess
from payload_common import params
from payload_common.conversions import ns_to_seconds
from payload_controller import config as ctrl_config
from payload_sim import flight_controller as fc
from payload_sim import realtime, simulator


def run(flat: dict, drone: int, t_kill: float, t_back: float, keep_state: bool,
        keep=(), radio_delay: int = 0, align: bool = False) -> str:
    cores = inprocess.build(flat)
    sim = realtime.RealtimeSim(cores.sim_cfg, fc.build(flat))
    law_c = ctrl_config.law(cores.ctrl_cfg)
    laws = [agent_config.law(c) for c in cores.agent_cfgs]
    states, ctrl_state = list(cores.agent_states), cores.ctrl_state
    j = drone - 1
    kill_k, back_k = (int(round(t / cores.dt)) for t in (t_kill, t_back))
    errors = []
    links_hist = []
    for k in range(cores.sim_cfg.n_steps):
        ns = sim.run.t_ns(cores.sim_cfg)
        t = ns_to_seconds(ns)
        meas = simulator.measure(cores.sim_cfg, sim.run)
        try:
            ctrl_state, ctrl_out = law_c.step(cores.ctrl_cfg, ctrl_state,
                                              inprocess.controller_inputs(meas), t, cores.dt)
        except ValueError as exc:
            return f'lost at t = {t:.2f} s: {str(exc)[:70]}'
        links_hist.append((meas, ctrl_out.links))
        old_meas, old_links = links_hist[max(0, len(links_hist) - 1 - radio_delay)]
        for i in range(len(states)):
            if i == j and kill_k <= k < back_k:
                continue
            if i == j and k == back_k and not keep_state:
                fresh = laws[i].initial_state(cores.agent_cfgs[i])
                states[i] = dataclasses.replace(
                    fresh, **{f: getattr(states[i], f) for f in keep})
            inputs = inprocess.agent_inputs(meas, ctrl_out.links[i], i)
            if radio_delay:
                # the radio from radio_delay steps ago, used as it is (the 'fresh' case)
                radio = inprocess.agent_inputs(old_meas, old_links[i], i)
                fields = {f: getattr(radio, f) for f in (
                    'R_world_payload', 'omega_payload_frd', 'domega_payload_frd',
                    'q_des_world', 'dq_des_world', 'force_des', 'acc_payload_world')}
                if align:
                    sample = radio_fallback.RadioSample(stamp_ns=0, **fields)
                    fields = radio_fallback.extrapolate(sample, radio_delay * cores.dt)
                inputs = dataclasses.replace(inputs, **fields)
            states[i], out = laws[i].step(cores.agent_cfgs[i], states[i], inputs, cores.dt)
            sim.command(i + 1, ns, out.thrust, out.torque_body)
        errors.append(float(np.linalg.norm(sim.run.state.pos_world - ctrl_out.ref.pos_world)))
        try:
            sim.advance()
        except ValueError as exc:
            return f'lost at t = {t:.2f} s: {str(exc)[:70]}'
    err = np.array(errors)
    t = np.arange(err.size) * cores.dt
    return (f'flies: position error max {100 * err[t >= t_back].max():.1f} cm after the agent '
            f'is back, {100 * err[t >= t[-1] - 2.0].max():.1f} cm in the last 2 s')


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--drone', type=int, default=3)
    p.add_argument('--kill', type=float, default=6.0, help='agent out from [s]')
    p.add_argument('--back', type=float, nargs='+', default=[6.75], help='back at [s]')
    p.add_argument('--keep-state', action='store_true')
    p.add_argument('--keep', nargs='*', default=[], metavar='FIELD',
                   help='restart the agent but keep these fields of its state (kf, amfc3, '
                        'amfc4_angle, amfc4_rate, ff3, ff4_angle, ff4_rate, weight)')
    p.add_argument('--radio-delay', type=int, default=0, metavar='STEPS',
                   help='every agent uses the radio of this many steps ago, as it is')
    p.add_argument('--align', action='store_true',
                   help='with --radio-delay: carry the radio forward by its age')
    p.add_argument('--duration', type=float, default=16.0)
    p.add_argument('--seed', type=int, default=4)
    p.add_argument('--controller', default='tracking')
    a = p.parse_args()
    flat = params.load_files([fly.default_params_file()], {
        'controller': a.controller, 'seed': a.seed, 'duration_s': a.duration})
    for back in a.back:
        print(f'drone {a.drone} out {a.kill:g}..{back:g} s '
              f'({"state kept" if a.keep_state else "restarted"}): '
              f'{run(flat, a.drone, a.kill, back, a.keep_state, a.keep, a.radio_delay, a.align)}',
              flush=True)


if __name__ == '__main__':
    main()
