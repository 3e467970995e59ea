"""Benchmark and accuracy check of payload_sim.dynamics.step (not a test; prints results).

Run: ``PYTHONPATH=ros_ws/src/payload_common:ros_ws/src/payload_sim python
ros_ws/src/payload_sim/benchmark_dynamics.py``.
"""
import time

import numpy as np
from payload_common import params as schema
from payload_common import so3
from payload_sim import dynamics as dyn
from payload_sim import simulator


def paper_params():
    """The simulated system as it flies: Sec. IV values of the schema (simulator.build)."""
    return simulator.build(schema.defaults(schema.SIM)).system


def flight_like_state(params: dyn.SystemParams) -> tuple:
    """Formation hover perturbed to flight-like rates; returns (state, thrust, torque)."""
    q0 = dyn.formation_link_directions(params, 3.0, 3.0)
    hover = dyn.hover_inputs(params, dyn.initial_state(params, [0.0, 0.0, -0.5], q0))
    rng = np.random.default_rng(0)
    w = 0.5 * rng.normal(size=(4, 3))
    st = hover.state
    state = dyn.initial_state(
        params, st.pos_world, st.q_link_world, R_world_payload=so3.exp_so3([0.02, -0.01, 0.1]),
        vel_world=[0.75, 0.2, -0.05], omega_payload=[0.3, -0.2, 0.1], w_link_world=w,
        R_world_drone=st.R_world_drone, omega_drone=2.0 * rng.normal(size=(4, 3)))
    thrust = hover.thrust * (1.0 + 0.02 * rng.normal(size=4))
    torque = 0.02 * rng.normal(size=(4, 3))
    return state, thrust, torque


def run(params, state, thrust, torque, t_end, dt, substeps):
    for _ in range(int(round(t_end / dt))):
        state, _acc = dyn.step(params, state, thrust, torque, dt, substeps)
    return state


def main() -> None:
    params = paper_params()
    state0, thrust, torque = flight_like_state(params)
    # timing
    n = 2000
    best = np.inf
    for _ in range(5):
        st = state0
        t0 = time.perf_counter()
        for _ in range(n):
            st, _acc = dyn.step(params, st, thrust, torque, 0.005)
        best = min(best, (time.perf_counter() - t0) / n)
    print(f'step(dt=5 ms, substeps=1): {best * 1e6:.1f} us  ({1.0 / best:.0f} steps/s, '
          f'{0.005 / best:.0f}x real time for the sim alone)')
    # accuracy vs a fine-step reference (RK4 at dt/64), 2 s with held inputs (open loop)
    t_end = 2.0
    ref = run(params, state0, thrust, torque, t_end, 0.005 / 64, 1)
    for substeps in (1, 2, 4):
        st = run(params, state0, thrust, torque, t_end, 0.005, substeps)
        e_pos = np.abs(st.pos_world - ref.pos_world).max()
        e_q = np.abs(st.q_link_world - ref.q_link_world).max()
        e_rot = np.abs(st.R_world_payload - ref.R_world_payload).max()
        e_om = np.abs(st.omega_drone - ref.omega_drone).max()
        print(f'substeps={substeps}: 2 s errors vs dt/64 reference: pos {e_pos:.2e} m, '
              f'q {e_q:.2e}, R_o {e_rot:.2e}, omega_drone {e_om:.2e} rad/s')


if __name__ == '__main__':
    main()
