"""Per-step cost of the simulator's and the controller's message encoding, side by side.

Run from the repository root (under the shared benchmark lock: it measures speed)::

    .venv/bin/python tools/bench_messages.py [--steps 2000] [--repeats 5]

Flies ``--steps`` steps of the default scenario's simulator (``payload_sim.simulator``,
perturbed hover commands, no DDS) and times, per step [us], the readable forms against the
encoders the nodes use, alternating within each step, all in one process:

- the lockstep inputs: ``sim_messages.lockstep_messages`` vs ``StepMessages.lockstep``
  (both draw the step's noise and include ``simulator.measure``);
- the ground truth: ``sim_messages.truth_messages`` vs ``StepMessages.truth``;
- the four radios of a payload sample: ``wire.PAYLOAD_RADIO.encode(radio_values(...))`` vs
  ``payload_controller.radio.RadioPackers.encode``;
- the four commands received: ``wire.DRONE_COMMAND.decode`` with the checks vs
  ``sim_messages.decode_command``.

Both sides give the same bytes (checked here on every step, and by the tests). The figure
is the median over ``--repeats`` of each repetition's mean.
"""
from __future__ import annotations

import argparse
import copy
import pathlib
import statistics
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGES = ('payload_common', 'payload_sim', 'payload_controller', 'payload_bringup')


def _old_decode_command(data: bytes, index: int) -> tuple:
    """``sim_messages.decode_command`` through ``wire.DRONE_COMMAND.decode`` (9c02092)."""
    from payload_common import conversions as cv
    from payload_common import wire
    msg = wire.DRONE_COMMAND.decode(data)
    if msg['drone_index'] != index:
        raise cv.BadMessage('another drone')
    return (wire.stamp_ns(msg), cv.finite_float(msg['thrust'], 'thrust'),
            cv.finite_array(msg['torque_body'], 'torque_body'))


def run(steps: int) -> dict:
    import numpy as np
    from payload_bringup.fly import default_params_file
    from payload_common import frames, params, wire
    from payload_controller.radio import radio_values, RadioPackers
    from payload_sim import dynamics, simulator
    from payload_sim import sim_messages as sm
    flat = params.load_files([default_params_file()], {'duration_s': 60.0, 'seed': 0})
    cfg = simulator.build(flat)
    run_ = simulator.start(cfg)
    hover = dynamics.hover_inputs(cfg.system, run_.state)
    rng = np.random.default_rng(1)
    fast, radios = sm.StepMessages(cfg), RadioPackers()
    links = [type('Link', (), {'q_des_world': rng.normal(size=3),
                               'dq_des_world': rng.normal(size=3), 'force_des': 15.0})()
             for _ in range(4)]
    times = {k: [0.0, 0.0] for k in ('lockstep', 'truth', 'radios', 'commands')}
    clock = time.perf_counter
    for _ in range(steps):
        twin = copy.deepcopy(run_)   # the same noise for both sides
        t0 = clock()
        old = sm.lockstep_messages(cfg, twin)
        t1 = clock()
        new = fast.lockstep(run_)
        t2 = clock()
        assert old == new
        state = wire.PAYLOAD_STATE.decode(new[1])   # what the controller receives
        times['lockstep'][0] += t1 - t0
        times['lockstep'][1] += t2 - t1
        t0 = clock()
        old = sm.truth_messages(cfg, run_)
        t1 = clock()
        new = fast.truth(run_)
        t2 = clock()
        assert old == new
        times['truth'][0] += t1 - t0
        times['truth'][1] += t2 - t1
        t0 = clock()
        old = [wire.PAYLOAD_RADIO.encode(radio_values(state, link, i, run_.k))
               for i, link in enumerate(links, start=1)]
        t1 = clock()
        new = radios.encode(state, links, run_.k)
        t2 = clock()
        assert old == new
        times['radios'][0] += t1 - t0
        times['radios'][1] += t2 - t1
        thrust = hover.thrust * (1.0 + 0.02 * rng.normal(size=4))
        torque = 0.01 * rng.normal(size=(4, 3))
        sec, nanosec = divmod(run_.k * cfg.dt_ns, 1_000_000_000)
        cmds = [wire.DRONE_COMMAND.encode({
            'sec': sec, 'nanosec': nanosec, 'frame_id': frames.drone_frame(i), 'step': run_.k,
            'drone_index': i, 'thrust': thrust[i - 1], 'torque_body': torque[i - 1]})
            for i in range(1, 5)]
        t0 = clock()
        old = [_old_decode_command(d, i) for i, d in enumerate(cmds, start=1)]
        t1 = clock()
        new = [sm.decode_command(d, i) for i, d in enumerate(cmds, start=1)]
        t2 = clock()
        assert [(a, b, c.tolist()) for a, b, c in old] == [(a, b, c.tolist()) for a, b, c in new]
        times['commands'][0] += t1 - t0
        times['commands'][1] += t2 - t1
        run_ = simulator.advance(cfg, run_, thrust, torque)
    return {k: (a / steps * 1e6, b / steps * 1e6) for k, (a, b) in times.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=2000)
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args(argv)
    sys.path[:0] = [str(ROOT / 'ros_ws' / 'src' / p) for p in PACKAGES]
    results = [run(args.steps) for _ in range(args.repeats)]
    print(f'{"per step [us]":<12} {"readable form":>14} {"node encoder":>13} {"ratio":>6}')
    for name in results[0]:
        old = statistics.median(r[name][0] for r in results)
        new = statistics.median(r[name][1] for r in results)
        print(f'{name:<12} {old:14.1f} {new:13.1f} {new / old:6.3f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
