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
"""
from __future__ import annotations

import numpy as np

from payload_sim import dynamics, flight_controller as fc, simulator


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
