"""How long an agent may be out before the flight is lost (in process, no ROS, deterministic).

Drone ``--drone`` gets no command from ``--kill`` to ``--back`` [s of sim time]: its own
flight controller flies it (payload_sim.flight_controller: hold, then level with the last
thrust), as when ``./fly --timing realtime --kill I@T`` kills its agent; from ``--back`` its
agent commands again, restarted from its initial states as a joining agent (as the graph's
runner restarts it: agent_control step 8, the first command's own-weight estimate from the
drone's attitude; ``--cold``: without that), or (``--keep-state``) as it was, i.e. a
radio outage rather than a restart; ``--keep FIELD ...``: restarted but these fields of its
state kept). The other agents and the controller run every step (the graph in real time
with no other delay); ``--radio-delay N``: every agent computes with the radio of N steps
ago, used as it is (the ``fresh`` case of drone_agent.radio_fallback at N = 1), or carried
forward by its age with ``--align``. ``--radio-outage T:D`` instead of a kill: no agent
gets the radio from T for D seconds and each uses its newest sample by its age with the
real-time fallbacks (fresh, extrapolated up to ``agent.max_input_age_s``, hold). Prints
whether the flight holds and the position error after the agent (or the radio) is back.

    .venv/bin/python tools/agent_outage.py --kill 6 --back 6.75 --seed 4
    .venv/bin/python tools/agent_outage.py --radio-outage 20:0.5 --radio-delay 1 --duration 26
"""
import argparse
import dataclasses
import math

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
        keep=(), radio_delay: int = 0, align: bool = False, cold: bool = False) -> str:
    """One flight (module doc), as the line the tool prints."""
    r = outcome(flat, drone, t_kill, t_back, keep_state, keep, radio_delay, align, cold)
    if r['lost_at_s'] is not None:
        return f'lost at t = {r["lost_at_s"]:.2f} s: {r["reason"][:70]}'
    return (f'flies: position error max {100 * r["err_after_m"]:.1f} cm after the agent '
            f'is back, {100 * r["err_last_2s_m"]:.1f} cm in the last 2 s')


def outcome(flat: dict, drone: int, t_kill: float, t_back: float, keep_state: bool = False,
            keep=(), radio_delay: int = 0, align: bool = False, cold: bool = False,
            radio_outage=None) -> dict:
    """One flight (module doc): ``lost_at_s`` (None if it flew to the end) and ``reason``,
    or the position error's maximum after the agent is back and over the last 2 s [m].

    ``radio_outage = (T, D)``: no agent receives a radio sample from T for D seconds [s];
    every agent then uses its newest sample by its age with the real-time rules
    (``radio_fallback.radio_fields``, ``agent.max_input_age_s``: fresh, extrapolated,
    hold); outside it the sample of ``radio_delay`` steps ago."""
    cores = inprocess.build(flat)
    sim = realtime.RealtimeSim(cores.sim_cfg, fc.build(flat))
    law_c = ctrl_config.law(cores.ctrl_cfg)
    laws = [agent_config.law(c) for c in cores.agent_cfgs]
    states, ctrl_state = list(cores.agent_states), cores.ctrl_state
    j = drone - 1
    kill_k, back_k = (int(round(t / cores.dt)) if t < math.inf else -1
                      for t in (t_kill, t_back))
    errors = []
    links_hist = []
    fallback = radio_fallback.build(flat)
    out_k = ((int(round(radio_outage[0] / cores.dt)),
              int(round((radio_outage[0] + radio_outage[1]) / cores.dt)))
             if radio_outage is not None else (-1, -1))
    held = [None] * len(states)
    for k in range(cores.sim_cfg.n_steps):
        ns = sim.run.t_ns(cores.sim_cfg)
        t = ns_to_seconds(ns)
        meas = simulator.measure(cores.sim_cfg, sim.run)
        try:
            ctrl_state, ctrl_out = law_c.step(cores.ctrl_cfg, ctrl_state,
                                              inprocess.controller_inputs(meas), t, cores.dt)
        except ValueError as exc:
            return {'lost_at_s': t, 'reason': str(exc)}
        links_hist.append((meas, ctrl_out.links, ns))
        old_meas, old_links, old_ns = links_hist[max(0, len(links_hist) - 1 - radio_delay)]
        for i in range(len(states)):
            if i == j and kill_k <= k < back_k:
                continue
            if i == j and k == back_k and not keep_state:
                fresh = laws[i].initial_state(cores.agent_cfgs[i], joining=not cold)
                if keep:      # on the reference's AgentState (a compiled step takes it)
                    if hasattr(type(fresh), 'to_reference'):
                        fresh = fresh.to_reference()
                    fresh = dataclasses.replace(
                        fresh, **{f: getattr(states[i], f) for f in keep})
                states[i] = fresh
            inputs = inprocess.agent_inputs(meas, ctrl_out.links[i], i)
            if radio_outage is not None:
                if not out_k[0] <= k < out_k[1]:
                    held[i] = inprocess.radio_sample(old_meas, old_links[i], old_ns)
                _case, _age, fields = radio_fallback.radio_fields(fallback, held[i], ns)
                inputs = dataclasses.replace(inputs, **fields)
            elif radio_delay:
                # the radio from radio_delay steps ago, used as it is (the 'fresh' case)
                sample = inprocess.radio_sample(old_meas, old_links[i])
                fields = (radio_fallback.extrapolate(sample, radio_delay * cores.dt) if align
                          else radio_fallback.as_is(sample))
                inputs = dataclasses.replace(inputs, **fields)
            states[i], out = laws[i].step(cores.agent_cfgs[i], states[i], inputs, cores.dt)
            sim.command(i + 1, ns, out.thrust, out.torque_body)
        errors.append(float(np.linalg.norm(sim.run.state.pos_world - ctrl_out.ref.pos_world)))
        try:
            sim.advance()
        except ValueError as exc:
            return {'lost_at_s': t, 'reason': str(exc)}
    err = np.array(errors)
    t = np.arange(err.size) * cores.dt
    t_from = radio_outage[0] if radio_outage is not None else t_back
    return {'lost_at_s': None, 'reason': '', 'err_after_m': float(err[t >= t_from].max()),
            'err_last_2s_m': float(err[t >= t[-1] - 2.0].max())}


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
    p.add_argument('--radio-outage', default=None, metavar='T:D',
                   help='instead of a kill: no agent gets the radio from T for D s; the '
                        "agents' real-time fallbacks (agent.max_input_age_s) by its age")
    p.add_argument('--cold', action='store_true',
                   help='restart without the take-over of the own-weight estimate from the '
                        "drone's attitude (agent_control step 8: what a restart did before)")
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='a parameter (as ./fly --set), e.g. drones.mass=[1.0,1.3,1.5,0.8]')
    p.add_argument('--duration', type=float, default=16.0)
    p.add_argument('--seed', type=int, default=4)
    p.add_argument('--controller', default='tracking')
    a = p.parse_args()
    flat = params.load_files([fly.default_params_file()], {
        **fly._parse_set(a.set),
        'controller': a.controller, 'seed': a.seed, 'duration_s': a.duration})
    if a.radio_outage is not None:
        t_out, d_out = (float(x) for x in a.radio_outage.split(':'))
        r = outcome(flat, a.drone, math.inf, math.inf, radio_delay=a.radio_delay,
                    radio_outage=(t_out, d_out))
        print(f'all radio links out {t_out:g}..{t_out + d_out:g} s: ' + (
            f'lost at t = {r["lost_at_s"]:.2f} s' if r['lost_at_s'] is not None else
            f'flies: position error max {100 * r["err_after_m"]:.1f} cm after the outage'),
            flush=True)
        return
    for back in a.back:
        result = run(flat, a.drone, a.kill, back, a.keep_state, a.keep, a.radio_delay, a.align,
                     a.cold)
        print(f'drone {a.drone} out {a.kill:g}..{back:g} s '
              f'({"state kept" if a.keep_state else "restarted"}): {result}', flush=True)


if __name__ == '__main__':
    main()
