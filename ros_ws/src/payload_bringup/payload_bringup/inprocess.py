"""``./fly --mode inprocess``: the graph's cores composed in one process (no DDS).

The dataflow is exactly the graph's lockstep (see payload_sim.simulator): at step k the
simulator's measurements go to the payload controller and the four agents, whose commands
for step k are held over [t_k, t_k+1]. Inputs are converted as the nodes convert messages
(orientations travel as quaternions and are turned into matrices by the receiver; time is
integer nanoseconds), so the graph reproduces this run to round-off (a test checks 1e-9).

:func:`run` returns a :class:`~payload_bringup.flightlog.FlightLog`; :func:`fly` also writes
the bag (the graph's ground-truth contract plus setpoints and commands) and returns an exit
code.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

from drone_agent import agent_control
from drone_agent import agent_kernel_abi as abi
from drone_agent import config as agent_config
from drone_agent import radio_fallback
from payload_common import so3
from payload_common.conversions import ns_to_seconds
from payload_controller import config as ctrl_config
from payload_controller import payload_control
from payload_sim import lockstep_server
from payload_sim import simulator

from payload_bringup.flightlog import FlightBuffer, FlightLog
from payload_bringup.progress import SimProgress

N_DRONES = 4
# The radio in lockstep is always fresh (age 0): used as it is (drone_agent.radio_fallback).
_LOCKSTEP_RADIO = radio_fallback.FallbackConfig(period_s=1.0, max_input_age_s=1.0)


@dataclass(eq=False)
class Cores:
    """The configured cores and their states (one controller, four agents)."""

    sim_cfg: simulator.SimConfig
    ctrl_cfg: payload_control.PayloadControlConfig
    agent_cfgs: list
    dt: float
    sim: simulator.SimRun
    ctrl_state: payload_control.PayloadControlState
    agent_states: list


def build(flat: dict) -> Cores:
    """Configure every core from resolved parameters, as the nodes do."""
    sim_cfg = simulator.build(flat)
    ctrl_cfg, dt = ctrl_config.build(flat)
    agents = [agent_config.build(flat, i)[0] for i in range(1, N_DRONES + 1)]
    return Cores(sim_cfg, ctrl_cfg, agents, dt, simulator.start(sim_cfg),
                 ctrl_config.law(ctrl_cfg).initial_state(ctrl_cfg),
                 [agent_config.law(c).initial_state(c) for c in agents])


def controller_inputs(meas) -> payload_control.PayloadMeasurement:
    """What the controller node builds from /payload/state."""
    p = meas.payload
    return payload_control.PayloadMeasurement(pos_world=p.pos_world, vel_world=p.vel_world,
                                              quat_world_payload=p.quat_world_payload,
                                              omega_body=p.omega_body)


def radio_sample(meas, link, stamp_ns: int = 0,
                 R_world_payload=None) -> radio_fallback.RadioSample:
    """What the controller radios to one drone (drone_agent.radio_fallback.RadioSample):
    the payload sample ``meas`` stamped ``stamp_ns`` [ns] and that drone's ``link``
    set-point. ``R_world_payload``: the matrix of the payload quaternion if the caller has
    it, else it is converted here."""
    p = meas.payload
    if R_world_payload is None:
        R_world_payload = so3.quat_to_rot(p.quat_world_payload)
    return radio_fallback.RadioSample(
        stamp_ns=stamp_ns, R_world_payload=R_world_payload,
        omega_payload_frd=p.omega_body, domega_payload_frd=p.domega_body,
        q_des_world=link.q_des_world, dq_des_world=link.dq_des_world,
        force_des=float(link.force_des), acc_payload_world=p.acc_world)


def agent_inputs(meas, link, i: int, R_world_payload=None) -> agent_control.AgentInputs:
    """What drone agent ``i`` (0-based) builds from its three input messages: its onboard
    relative measurement and IMU, and the radio from the controller (what the payload
    transmits and the link set-point; fresh in lockstep: drone_agent.radio_fallback).

    ``R_world_payload``: the matrix of ``meas.payload.quat_world_payload`` if the caller
    has it (every agent turns the same quaternion into the same matrix: the loop does it
    once per step; no agent writes it), else it is converted here.
    """
    sample = radio_sample(meas, link, 0, R_world_payload)
    _case, _age, radio = radio_fallback.radio_fields(_LOCKSTEP_RADIO, sample, 0)
    return agent_control.AgentInputs(
        rel_pos_world=meas.relative.pos_rel_world[i],
        rel_acc_world=meas.relative.acc_rel_world[i],
        R_world_drone=so3.quat_to_rot(meas.drones.quat_world_drone[i]),
        omega_drone_frd=meas.drones.omega_body[i], **radio)


def pack_outputs(outs: list) -> np.ndarray:
    """Each agent's :class:`~drone_agent.agent_control.AgentOutputs` as one ``(4, N_OUT)``
    array, the layout of the compiled agents' outputs (:mod:`drone_agent.agent_kernel_abi`;
    ``mass_est`` 0 where the law has none): the log keeps one such row per step."""
    out = np.zeros((len(outs), abi.N_OUT))
    for i, o in enumerate(outs):
        row = out[i]
        row[abi.O_THRUST] = o.thrust
        row[abi.O_TORQUE:abi.O_TORQUE + 3] = o.torque_body
        row[abi.O_Q:abi.O_Q + 3] = o.q_hat
        row[abi.O_DQ:abi.O_DQ + 3] = o.dq_hat
        row[abi.O_U:abi.O_U + 3] = o.u_world
        row[abi.O_PHI_D:abi.O_PHI_D + 3] = o.Phi_d
        row[abi.O_SAT:abi.O_SAT + 4] = o.saturated
        row[abi.O_MASS] = getattr(o, 'mass_est', None) or 0.0
    return out


def agent_batch(cores: Cores):
    """An :class:`drone_agent.agent_compiled.AgentBatch` of the four agents when each runs
    the compiled law (``control.backend: compiled``), else None: the flight's fast path,
    one kernel call for the four agents per step instead of four input constructions and
    four calls (the same kernel per agent; ``tests/test_inprocess_batch.py`` holds the two
    paths equal)."""
    laws = [agent_config.law(c) for c in cores.agent_cfgs]
    if any(law.__name__ != 'drone_agent.agent_compiled' for law in laws):
        return None
    return laws[0].AgentBatch(cores.agent_cfgs, cores.agent_states)


def batch_step(batch, meas, links, R_world_payload, dt: float):
    """:meth:`~drone_agent.agent_compiled.AgentBatch.step` on what the four agents receive
    at this step (as :func:`agent_inputs` gives each): the outputs, or None where some
    input fails the agents' checks (the caller takes :func:`agent_inputs`' path, which
    raises the error)."""
    p = meas.payload
    return batch.step(meas.relative.pos_rel_world, meas.relative.acc_rel_world,
                      meas.drones.quat_world_drone, meas.drones.omega_body,
                      R_world_payload, p.omega_body, p.domega_body,
                      np.array([link.q_des_world for link in links]),
                      np.array([link.dq_des_world for link in links]),
                      np.array([float(link.force_des) for link in links]), p.acc_world, dt)


class StepLog:
    """The flight log as the loop fills it: a :class:`FlightBuffer` and, for the signals
    that are cheaper to convert once after the flight than at every step, their raw rows:

    - ``agents`` (capacity, 4, N_OUT): the agents' outputs (:func:`pack_outputs`), split
      into ``thrust``, ``torque_body``, ``u_world``, ``attitude_des``, ``q_hat``,
      ``dq_hat`` and ``cmd_saturated`` by :meth:`finish`;
    - ``R_payload`` (capacity, 3, 3) and ``R_drone`` (capacity, 4, 3, 3): the true
      attitudes, turned into ``quat`` and ``drone_quat`` by ``so3.rot_to_quat_many`` (the
      per-matrix ``so3.rot_to_quat``, bit for bit);
    - ``force_des``: a list of the steps' Python floats.

    The reference's quaternion ``ref_quat`` is converted only when its Euler angles change
    (held otherwise: the same input gives the same quaternion).
    """

    def __init__(self, capacity: int) -> None:
        self.buffer = FlightBuffer(capacity)
        self.agents = np.zeros((capacity, N_DRONES, abi.N_OUT))
        self.R_payload = np.zeros((capacity, 3, 3))
        self.R_drone = np.zeros((capacity, N_DRONES, 3, 3))
        self.force_des = []
        self._euler = None
        self._ref_quat = None

    def step(self, k: int, cores: Cores, meas, ctrl_out, agents: np.ndarray) -> None:
        """Row ``k``: truth at step k, the step's set-points, the agents' outputs
        ``agents`` ``(4, N_OUT)`` (:func:`pack_outputs`).

        Drone kinematics and ``dq = w x q`` come from the simulator's accelerations at this
        state (:func:`payload_sim.simulator.truth`, ``acc.dq_link_world``), which already
        hold them; a (4, 3) row is assigned from a list of its four (3,) rows in one go.
        """
        a = self.buffer.arrays
        run = cores.sim
        st = run.state
        kin = simulator.truth(cores.sim_cfg, run)
        a['t_ns'][k] = run.t_ns(cores.sim_cfg)
        a['pos'][k] = st.pos_world
        a['vel'][k] = st.vel_world
        self.R_payload[k] = st.R_world_payload
        a['omega_body'][k] = st.omega_payload
        a['drone_pos'][k] = kin.pos_world
        a['drone_vel'][k] = kin.vel_world
        self.R_drone[k] = st.R_world_drone
        a['drone_omega_body'][k] = st.omega_drone
        a['q'][k] = st.q_link_world
        a['dq'][k] = run.acc.dq_link_world
        ref = ctrl_out.ref
        a['ref_pos'][k] = ref.pos_world
        euler = ref.euler_des.tolist()
        if euler != self._euler:
            self._euler = euler
            self._ref_quat = so3.rot_to_quat(so3.euler_zyx_to_rot(ref.euler_des))
        a['ref_quat'][k] = self._ref_quat
        links = ctrl_out.links
        a['q_des'][k] = [link.q_des_world for link in links]
        a['dq_des'][k] = [link.dq_des_world for link in links]
        self.force_des.append([link.force_des for link in links])
        self.agents[k] = agents
        p = meas.payload    # what the payload transmitted (the radio's payload part)
        a['tx_pos'][k], a['tx_quat'][k], a['tx_vel'][k] = p.pos_world, \
            p.quat_world_payload, p.vel_world
        a['tx_acc'][k], a['tx_omega_body'][k], a['tx_domega_body'][k] = p.acc_world, \
            p.omega_body, p.domega_body

    def finish(self) -> FlightBuffer:
        """Rows ``0 .. steps - 1`` of the raw signals converted into the buffer's."""
        log = self.buffer
        a, n = log.arrays, log.steps
        if n:
            out = self.agents[:n]
            a['thrust'][:n] = out[:, :, abi.O_THRUST]
            a['torque_body'][:n] = out[:, :, abi.O_TORQUE:abi.O_TORQUE + 3]
            a['u_world'][:n] = out[:, :, abi.O_U:abi.O_U + 3]
            a['attitude_des'][:n] = out[:, :, abi.O_PHI_D:abi.O_PHI_D + 3]
            a['q_hat'][:n] = out[:, :, abi.O_Q:abi.O_Q + 3]
            a['dq_hat'][:n] = out[:, :, abi.O_DQ:abi.O_DQ + 3]
            a['cmd_saturated'][:n] = out[:, :, abi.O_SAT:abi.O_SAT + 4] != 0.0
            a['force_des'][:n] = self.force_des[:n]
            a['quat'][:n] = so3.rot_to_quat_many(self.R_payload[:n])
            a['drone_quat'][:n] = so3.rot_to_quat_many(self.R_drone[:n])
        return log


def _log_applied(log: FlightBuffer, k: int, applied) -> None:
    """Row ``k`` of what the actuator model delivered for the commands of step ``k``."""
    a = log.arrays
    a['thrust_applied'][k] = applied.thrust
    a['torque_applied'][k] = applied.torque_body
    a['saturated'][k] = applied.saturated


def _log_ideal_applied(log: FlightBuffer, rows: list) -> None:
    """Rows ``rows`` with ideal actuators: delivered = commanded (the ``thrust`` and
    ``torque_body`` rows :meth:`StepLog.finish` filled from the same commands), never saturated;
    in one go after the flight instead of three row assignments per step."""
    a = log.arrays
    a['thrust_applied'][rows] = a['thrust'][rows]
    a['torque_applied'][rows] = a['torque_body'][rows]
    a['saturated'][rows] = 0.0


def run(flat: dict, progress: bool = False, max_steps: int | None = None) -> FlightLog:
    """Fly the scenario of ``flat`` (resolved parameters) in this process.

    The simulator's lockstep server (payload_sim.lockstep_server) is driven exactly as the
    simulator node drives it: its actions decide which step is measured next and when the
    flight ends (duration reached, simulator failure, divergence). ``log.failure`` is its
    reason for a failed flight, or the controller's or an agent's error.
    """
    cores = build(flat)
    sim_cfg = cores.sim_cfg
    server = lockstep_server.LockstepServer(
        sim_cfg, lockstep_server.Policy.from_params(flat), n_steps=max_steps)
    steplog = StepLog(server.n_steps + 1)
    log = steplog.buffer
    start = time.perf_counter()
    bar = SimProgress(server.n_steps * cores.dt, progress)
    actions = server.start(start)
    ctrl_step = ctrl_config.law(cores.ctrl_cfg).step
    agent_steps = [agent_config.law(c).step for c in cores.agent_cfgs]
    batch = agent_batch(cores)   # None: each agent through its law's step
    ideal_rows = []  # rows integrated with ideal actuators (filled after the flight)
    while True:
        if any(type(a) is lockstep_server.Publish for a in actions):
            cores.sim = server.run
            k = cores.sim.k
            ns = cores.sim.t_ns(sim_cfg)
            meas = simulator.measure(sim_cfg, cores.sim)
            server.sent(time.perf_counter())
            t = ns_to_seconds(ns)
            try:
                cores.ctrl_state, ctrl_out = ctrl_step(
                    cores.ctrl_cfg, cores.ctrl_state, controller_inputs(meas), t, cores.dt)
                r_o = so3.quat_to_rot(meas.payload.quat_world_payload)
                r_o.setflags(write=False)    # shared by the four agents' inputs
                out = None
                if batch is not None:
                    out = batch_step(batch, meas, ctrl_out.links, r_o, cores.dt)
                    if out is None:   # a bad input: the agents' own path raises its error
                        cores.agent_states, batch = batch.states(), None
                if out is None:
                    outs = []
                    for i in range(N_DRONES):
                        cores.agent_states[i], o = agent_steps[i](
                            cores.agent_cfgs[i], cores.agent_states[i],
                            agent_inputs(meas, ctrl_out.links[i], i, r_o), cores.dt)
                        outs.append(o)
                    out = pack_outputs(outs)
            except ValueError as exc:
                log.failure = f'step {k} (t = {t:.3f} s): {exc}'
                break
            steplog.step(k, cores, meas, ctrl_out, out)
            log.steps = k + 1
        elif server.finished is None:
            raise RuntimeError(f'lockstep server neither stepped nor finished: {actions}')
        if server.finished is not None:
            if server.finished.exit_code:
                log.failure = server.finished.reason
            break
        now = time.perf_counter()
        actions = server.on_commands(ns, out[:, abi.O_THRUST],
                                     out[:, abi.O_TORQUE:abi.O_TORQUE + 3], now)
        if server.run.k == k + 1:  # integrated (a simulator error leaves the run at k)
            if server.run.applied is None:
                ideal_rows.append(k)
            else:
                _log_applied(log, k, server.run.applied)
        bar.update(t)
    cores.sim = server.run
    if batch is not None:
        cores.agent_states = batch.states()
    steplog.finish()   # before the ideal rows, which copy ``thrust``
    _log_ideal_applied(log, ideal_rows)
    bar.close()
    log.wall_s = time.perf_counter() - start
    return log.finish()


def fly(flat: dict, bag, progress: bool = True, report: bool = False,
        figures: bool = True) -> int:
    """Run, write the bag and, with ``report``, the report (with ``figures``); return 0 (flew
    the whole duration), 1 (stopped early, or the bag could not be written) or 130 (Ctrl-C
    after the flight: the bag is closed and readable).

    Workers are forked before the flight (:class:`payload_bringup.forked.Forked`) and
    import and warm up (rosbags and the scene; matplotlib and the figures) on the core the
    flight leaves idle (at the idle priority until the flight ends: ``Forked.hurry``). After
    it one writes the bag (``wait``: never cut short) while this
    process prints the flight's figures and makes the report from the log in memory
    (:func:`payload_bringup.report.report_log`: the series the bag's reader would give, a
    test checks every field), drawing the GIF while the figure worker draws the matplotlib
    figures (one part of ``report.MPL_PARTS`` there, the other in a child it forks then,
    which inherits its warm-up: ``report._write_mpl_parts``).
    """
    import contextlib
    from payload_bringup import report as report_mod
    from payload_bringup.forked import Forked
    with contextlib.ExitStack() as stack:
        writer = stack.enter_context(Forked(warm=_warm_bag, wait=True))
        figure_worker = stack.enter_context(
            Forked(warm=report_mod.warm_figures, nice=FIGURES_NICE)) \
            if report and figures else None
        log = run(flat, progress=progress)
        for worker in (writer, figure_worker):   # the rest of their warm-ups: not idle
            if worker is not None:
                worker.hurry()
        try:
            writer.submit(_write_bag, bag, log, flat)
            _print_flight(flat, log)
            if report:
                report_mod.report_log(log, flat, bag, figures=figures, worker=figure_worker)
            _counts, error = writer.result()
        except KeyboardInterrupt:
            print('fly: interrupted (the bag is closed)', file=sys.stderr)
            return 130
    if error == 'interrupted':     # the bag writer's Ctrl-C: it closed the bag
        print('fly: interrupted (the bag is closed)', file=sys.stderr)
        return 130
    if error:
        print(f'fly: error: writing the bag {bag} failed: {error}', file=sys.stderr)
        return 1
    return 1 if log.failure else 0


# The figure worker draws at this niceness. It was 5 while the bag writer was the longest
# job after the flight (1.3 s of CPU): now the figure parts are (~0.75 s each, the bag
# 0.6 s), and a niceness only orders this command's jobs among themselves: on a machine
# shared with other work it loses CPU to that work.
FIGURES_NICE = 0


def _warm_bag() -> None:
    """What the bag writer's first call pays: rosbags, the type store, the scene's
    modules (a worker does it during the flight)."""
    from payload_bringup import bagio, bagwrite   # noqa: F401 - imported to warm
    bagio.typestore()


def _write_bag(bag, log, flat: dict) -> dict:
    """:func:`payload_bringup.bagwrite.write_flight` in the bag writer (which imported it
    while warming; this process never imports rosbags)."""
    from payload_bringup import bagwrite
    return bagwrite.write_flight(bag, log, flat)


def _print_flight(flat: dict, log) -> None:
    """The flight's speed, with the rotor model its saturation, and its failure (stderr)."""
    sim_s = log.steps * flat['rate_hz'] ** -1 if log.steps else 0.0
    print(f'fly: in-process flight: {log.steps} steps, {sim_s:.1f} s sim in {log.wall_s:.1f} s '
          f'wall ({sim_s / max(log.wall_s, 1e-9):.1f}x real time)', file=sys.stderr)
    if flat['actuators.enabled'] and log.steps:
        from payload_bringup import metrics
        n = log.steps
        fig = metrics.actuator_metrics(log.t[:n], log.thrust[:n], log.torque_body[:n],
                                       log.thrust_applied[:n], log.torque_applied[:n],
                                       log.saturated[:n])
        print('fly: rotor model, time saturated per drone (thrust, roll, pitch, yaw) [s]: '
              + '; '.join(', '.join(f'{v:.3f}' for v in row) for row in fig['saturated_s'])
              + '; max |torque| commanded / applied [N m]: '
              f'{fig["cmd_max"][:, 1:].max():.3f} / {fig["applied_max"][:, 1:].max():.3f}',
              file=sys.stderr)
    if log.failure:
        print(f'fly: flight failed: {log.failure}', file=sys.stderr)
