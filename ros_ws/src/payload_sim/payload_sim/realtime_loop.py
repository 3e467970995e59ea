"""The simulator's real-time loop: a thread that releases the pacer's ticks and hands the
:class:`payload_sim.realtime.RealtimeServer` actions to the node (pure: standard library
threads; the node passes its callbacks in; docs/realtime.md).

Per tick: ``server.tick`` (integrate with the held commands, under :attr:`RealtimeLoop.lock`,
which the node's command callbacks share), then the node carries out the actions
(``do``: publish the sensors of the tick, the status), and the loop records in the node's
:class:`payload_common.timing.TimingStats` the trigger-to-publish latency (tick release ->
sensors out), the command age of each drone, late ticks, slips and the flight-controller
events; each mode change goes to ``log`` and /sim/command_status (``status``: the fields of
payload_msgs/CommandStatus, :func:`command_status`) every ``sim.clock_period_steps`` ticks.
"""
from __future__ import annotations

import threading
import time

from payload_common.timing import TimingStats
from payload_sim import flight_controller as fc
from payload_sim import lockstep_server as ls
from payload_sim import pacing, realtime

N_DRONES = 4
COUNTERS = ('late_ticks', 'slips') + tuple(
    f'{m}_events_{i}' for m in ('hold', 'level') for i in range(1, N_DRONES + 1))
INPUTS = tuple(f'cmd_{i}' for i in range(1, N_DRONES + 1))


def server(cfg, flat: dict):
    """The simulator's server for ``flat['timing']``: a
    :class:`payload_sim.realtime.RealtimeServer` or a
    :class:`payload_sim.lockstep_server.LockstepServer`."""
    policy = ls.Policy.from_params(flat)
    if flat['timing'] == 'realtime':
        return realtime.RealtimeServer(cfg, fc.build(flat), policy,
                                       flat['sim.clock_period_steps'],
                                       realtime_factor=flat['sim.realtime_factor'])
    return ls.LockstepServer(cfg, policy)


def stats_for(timing: str) -> TimingStats:
    """The simulator's timing statistics (command ages and counters in real time only)."""
    rt = timing == 'realtime'
    return TimingStats(inputs=INPUTS if rt else (), counters=COUNTERS if rt else ())


class RealtimeLoop:
    """The tick thread (module doc). ``do(actions)``, ``status(fields)`` and ``log(text)``
    are the node's; :meth:`start` once the start gate has opened. With ``enabled`` False
    (lockstep) there is no thread and :attr:`lock` is uncontended."""

    def __init__(self, server: realtime.RealtimeServer, stats: TimingStats, do, status,
                 log, enabled: bool = True) -> None:
        self._server, self._stats, self.enabled = server, stats, bool(enabled)
        self._do, self._status, self._log = do, status, log
        self.lock = threading.Lock()
        # sim.realtime_factor < 1: a wall-clock period longer than dt (a slowed clock)
        factor = getattr(server, 'realtime_factor', 1.0)
        self.pacer = pacing.Pacer(int(round(server.cfg.dt_ns / factor)), time.monotonic_ns,
                                  time.sleep)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='realtime_ticks', daemon=True)

    def start(self) -> None:
        if self.enabled:
            self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        server = self._server
        self.pacer.start()
        while not self._stop.is_set() and server.finished is None:
            tick = self.pacer.wait()
            with self.lock:
                acts = server.tick(tick.k, time.monotonic())
                self._do([a for a in acts if isinstance(a, (ls.Publish, ls.Status))])
            self._stats.latency((time.monotonic_ns() - tick.start_ns) * 1e-9)
            self._record(acts)

    def _record(self, acts: list) -> None:
        server, stats = self._server, self._stats
        for name, age, seen in zip(INPUTS, server.sim.ages_s, server.sim.commands_seen):
            if seen:
                stats.age(name, age)
        stats.counters['late_ticks'] = self.pacer.late_ticks
        stats.counters['slips'] = self.pacer.slips
        c = server.sim.counts
        for i in range(N_DRONES):
            stats.counters[f'hold_events_{i + 1}'] = c.hold_events[i]
            stats.counters[f'level_events_{i + 1}'] = c.level_events[i]
        for act in acts:
            if isinstance(act, realtime.ModeChange):
                self._log(f'drone {act.drone}: flight controller -> '
                          f'{fc.MODE_NAMES[act.mode]} (command age {act.age_s * 1e3:.0f} ms) '
                          f'at step {act.step}')
            elif isinstance(act, realtime.CommandStatus):
                self._status(command_status(server, self.pacer.late_ticks))


def command_status(server: realtime.RealtimeServer, late_ticks: int) -> dict:
    """The fields of payload_msgs/CommandStatus at the current tick (``t_ns``: its stamp)."""
    sim = server.sim
    c = sim.counts
    return {'t_ns': sim.run.t_ns(server.cfg), 'step': sim.k,
            'command_age': [float(a) if n else -1.0
                            for a, n in zip(sim.ages_s, sim.commands_seen)],
            'mode': [int(m) for m in sim.modes], 'hold_ticks': list(c.hold_ticks),
            'level_ticks': list(c.level_ticks), 'hold_events': list(c.hold_events),
            'level_events': list(c.level_events), 'late_ticks': int(late_ticks)}
