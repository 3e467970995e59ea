"""The simulator in real time: integrate at each tick with each drone's newest command (pure).

In ``timing: realtime`` the simulator never waits for anyone. At tick ``k >= 1`` (released
by :class:`payload_sim.pacing.Pacer` at the wall time of ``t_k``) it integrates
``[t_k-1, t_k]`` with the newest command each drone has sent so far (zero-order hold), as
the drone's own flight controller applies it (:mod:`payload_sim.flight_controller`), then
samples and publishes the sensors at ``t_k``. The **command age** of a tick is
``t_k-1 - stamp`` of the command held over ``[t_k-1, t_k]``: 0 when the agents answered
the sample at the start of the interval within the period (what lockstep always has), one
period per sample missed. A graph that keeps up therefore flies the same dynamics as the
lockstep graph, the agents' set-points being one radio sample older.

The newest command is the one with the highest stamp: a command older than the one held
(reordered, or a restarted agent's first answers to an old sample) is ignored.

:class:`RealtimeServer` is the driver logic of the node in real time (start gate, ticks,
finish), with the same actions as :mod:`payload_sim.lockstep_server` so that the node
carries them out with the same code; there are no timeouts: the simulator never waits, a
drone without commands is flown by its own flight controller.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from payload_sim import dynamics, flight_controller as fc, lockstep_server as ls, simulator


class RealtimeSim:
    """Simulator state for real time: run, held commands, flight-controller counters.

    Parameters
    ----------
    cfg : simulator.SimConfig
    fc_cfg : flight_controller.FlightControllerConfig
    """

    def __init__(self, cfg: simulator.SimConfig, fc_cfg: fc.FlightControllerConfig) -> None:
        self.cfg = cfg
        self.fc_cfg = fc_cfg
        self.run = simulator.start(cfg)
        hover = dynamics.hover_inputs(cfg.system, self.run.state)
        self.held = [fc.HeldCommand(0, float(hover.thrust[i]), np.zeros(3))
                     for i in range(len(hover.thrust))]
        self.counts = fc.Counts()
        self.modes = (fc.OFFBOARD,) * len(self.held)
        self.ages_s = (0.0,) * len(self.held)
        self.commands_seen = [0] * len(self.held)

    def command(self, index: int, stamp_ns: int, thrust: float, torque_body) -> bool:
        """Store drone ``index``'s (1..4) command if it is newer than the one held."""
        i = int(index) - 1
        if int(stamp_ns) <= self.held[i].stamp_ns and self.commands_seen[i]:
            return False
        self.held[i] = fc.HeldCommand(int(stamp_ns), float(thrust),
                                      np.asarray(torque_body, dtype=float))
        self.commands_seen[i] += 1
        return True

    @property
    def k(self) -> int:
        return self.run.k

    def advance(self) -> simulator.SimRun:
        """Integrate one period from ``run.k`` with the held commands (module doc).

        Raises ValueError when the dynamics fail (non-finite state).
        """
        st = self.run.state
        now_ns = self.run.t_ns(self.cfg)
        thrust, torque, modes, ages = fc.apply(self.fc_cfg, self.cfg.system.drone_inertia,
                                               st.R_world_drone, st.omega_drone, self.held,
                                               now_ns)
        self.counts = fc.count(self.counts, self.modes, modes)
        self.modes, self.ages_s = modes, ages
        self.run = simulator.advance(self.cfg, self.run, thrust, torque)
        return self.run


@dataclass(frozen=True)
class ModeChange:
    """Drone ``drone`` (1..4) switched its flight-controller mode at ``step``."""

    step: int
    drone: int
    mode: int
    age_s: float


@dataclass(frozen=True)
class CommandStatus:
    """Time to publish /sim/command_status (every ``clock_period`` ticks and at the end)."""

    step: int


class RealtimeServer:
    """The simulator's driver logic in real time, with the actions of
    :mod:`payload_sim.lockstep_server` (``Start``, ``Publish``, ``Status``, ``Finish``)
    plus :class:`ModeChange` and :class:`CommandStatus`.

    Events: :meth:`on_tick` (the node's periodic timer: the start gate), :meth:`tick` (a
    tick released by the pacer), :meth:`on_command`, :meth:`sent`.
    """

    def __init__(self, cfg: simulator.SimConfig, fc_cfg: fc.FlightControllerConfig,
                 policy: ls.Policy, clock_period: int, n_steps: int | None = None,
                 realtime_factor: float = 1.0) -> None:
        self.cfg, self.policy, self.clock_period = cfg, policy, int(clock_period)
        if not 0.0 < realtime_factor <= 1.0:
            raise ValueError(f'realtime_factor must be in (0, 1], got {realtime_factor}')
        self.realtime_factor = float(realtime_factor)   # sim time per wall time (pacer)
        self.n_steps = cfg.n_steps if n_steps is None else min(int(n_steps), cfg.n_steps)
        self.sim = RealtimeSim(cfg, fc_cfg)
        self.started = False
        self.finished: ls.Finish | None = None
        self.finished_at = 0.0
        self._ready_since = None

    @property
    def run(self) -> simulator.SimRun:
        return self.sim.run

    def t_ns(self) -> int:
        """Sim time of the current step [ns]."""
        return self.sim.run.t_ns(self.cfg)

    def on_tick(self, now: float, ready: bool) -> list:
        """Start gate (as lockstep: ``settle_s`` after the graph is first seen ready)."""
        if self.started or self.finished is not None:
            return []
        if not ready:
            self._ready_since = None
            return []
        if self._ready_since is None:
            self._ready_since = now
            return []
        if now - self._ready_since < self.policy.settle_s:
            return []
        self.started = True
        return [ls.Start()]

    def on_command(self, index: int, ns: int, thrust: float, torque, now=None) -> list:
        if self.finished is None:
            self.sim.command(index, ns, thrust, torque)
        return []

    def sent(self, now: float) -> None:
        """The driver sent a tick's inputs (nothing to time in real time)."""

    def tick(self, k: int, now: float) -> list:
        """Tick ``k`` of the pacer: integrate to ``k`` (for ``k >= 1``) and publish it."""
        if self.finished is not None:
            return []
        acts = []
        if k > 0:
            before = self.sim.modes
            try:
                self.sim.advance()
            except ValueError as exc:
                return self._finish(f'simulation failed at step {self.sim.k}: {exc}', 1, now)
            for i, (m0, m1) in enumerate(zip(before, self.sim.modes), start=1):
                if m0 != m1:
                    acts.append(ModeChange(self.sim.k, i, m1, self.sim.ages_s[i - 1]))
            why = ls.divergence(self.sim.run)
            if why:
                return acts + self._finish(why, 1, now)
        step = self.sim.k
        acts.append(ls.Publish(step))
        last = step >= self.n_steps
        if step % self.clock_period == 0 or last:
            acts.append(CommandStatus(step))
        if last:
            return acts + self._finish(ls.DURATION_REACHED, 0, now)
        if step % self.policy.status_every == 0:
            acts.append(ls.Status(step, missing=self._silent()))
        return acts

    def _silent(self) -> tuple:
        return tuple(i for i, m in enumerate(self.sim.modes, start=1) if m != fc.OFFBOARD)

    def _finish(self, reason: str, code: int, now: float) -> list:
        self.finished = ls.Finish(self.sim.k, reason, self._silent(), exit_code=code)
        self.finished_at = now
        return [self.finished]
