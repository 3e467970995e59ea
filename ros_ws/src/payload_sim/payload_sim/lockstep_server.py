"""The simulator's lockstep server (pure Python, no ROS): the one owner of sim time.

Both modes drive it: ``payload_sim.sim_node`` over DDS and the in-process loop
(``payload_bringup.inprocess``). The server holds the simulator's run and answers events
with a list of actions for its driver:

- :class:`Start`: the start gate opened (publish the one-shot configuration);
- :class:`Publish`: measure step ``run.k`` and send its inputs (a new step);
- :class:`Resend`: send the cached inputs of the current step again (a re-request: the nodes
  answer a repeated step from their cache, so a lost command is re-sent, never replaced);
- :class:`Status`: report (step, timeouts, missing drones, latency);
- :class:`Finish`: a :class:`Status` that ends the run, with a reason and an exit code
  (0 only for ``'duration reached'``).

Events: :meth:`LockstepServer.on_tick` (the driver's periodic timer, wall time ``now`` [s];
the start gate, the command timeout), :meth:`LockstepServer.on_command` (one drone's command
for a step), :meth:`LockstepServer.sent` (the driver has sent a step's inputs: the timeout
and latency clocks start).

Policy:

- start gate: stepping begins ``settle_s`` after the driver first reports the graph ready
  (and stays ready);
- a step's four commands not complete within ``timeout_s`` of its inputs being sent: a
  timeout (a :class:`Status` naming the missing drones), then a :class:`Resend`; after
  ``max_timeouts`` consecutive ones the server gives up (:class:`Finish`, exit code 1);
- commands are matched by stamp (payload_common.lockstep): a repeat of the last step's
  commands, commands of an older step and a complete set for a step the server is not at
  are ignored;
- after each integration the divergence check (:func:`divergence`) runs: a state out of
  bounds finishes the run with exit code 1, in both modes alike;
- latency: per step, wall time from the inputs sent to the last command in; its median and
  99th percentile travel with every ``latency_every``-th status and with the finish.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from payload_common import lockstep, validate
from payload_sim import simulator

N_DRONES = 4
SPEED_MAX = 100.0         # [m/s] payload speed beyond which a flight has diverged
BODY_RATE_MAX = 1e3       # [rad/s] drone body rate beyond which a flight has diverged
DURATION_REACHED = 'duration reached'


@dataclass(frozen=True)
class Policy:
    """Timing policy of the server (wall time; see module doc). ``timeout_s`` and
    ``max_timeouts`` are parameters (``sim.command_timeout_s``, ``sim.max_timeouts``:
    :meth:`from_params`); the rest are fixed by the drivers."""

    timeout_s: float              # [s] wait for a step's commands before a re-request
    max_timeouts: int             # consecutive timeouts before giving up
    # [s] graph ready -> step 0. The gate is a handshake (payload_common.ros.topics: every
    # lockstep endpoint matched at both of its ends, docs/test_flakes.md cause 1), so no
    # time budget is needed for discovery; the gate must only stay open for two of the
    # driver's 50 ms ticks. Was 1.0 s, kept from the count-based gate: 1 s of every start-up.
    settle_s: float = 0.1
    status_every: int = 20        # [steps] periodic status
    latency_every: int = 200      # [steps] a periodic status with latency statistics

    def __post_init__(self) -> None:
        validate.positive('timeout_s', self.timeout_s)
        if int(self.max_timeouts) < 1:
            raise ValueError(f'max_timeouts must be >= 1, got {self.max_timeouts}')
        if not self.settle_s >= 0.0:
            raise ValueError(f'settle_s must be >= 0, got {self.settle_s}')
        if int(self.status_every) < 1 or int(self.latency_every) < 1:
            raise ValueError('status_every and latency_every must be >= 1')

    @classmethod
    def from_params(cls, flat: dict, **fixed) -> 'Policy':
        """The policy of resolved parameters ``flat`` (payload_common.params)."""
        return cls(timeout_s=flat['sim.command_timeout_s'],
                   max_timeouts=flat['sim.max_timeouts'], **fixed)


@dataclass(frozen=True)
class Start:
    """The start gate opened."""


@dataclass(frozen=True)
class Publish:
    """Measure step ``step`` (draws its noise once) and send its inputs."""

    step: int


@dataclass(frozen=True)
class Resend:
    """Send the cached inputs of step ``step`` again."""

    step: int


@dataclass(frozen=True)
class Status:
    """A report: ``latency_ms`` is ``(median, p99)`` [ms] or None when not due or none yet."""

    step: int
    reason: str = ''
    missing: tuple = ()
    timeouts: int = 0
    latency_ms: tuple | None = None


@dataclass(frozen=True)
class Finish(Status):
    """The run ends (the last status); ``exit_code`` 0 for a flight of full duration."""

    exit_code: int = 0


def divergence(run: simulator.SimRun) -> str:
    """'' while the state is in bounds, else why it is not (NaN counts as out of bounds).

    Bounds: payload speed below :data:`SPEED_MAX`, every drone body rate component below
    :data:`BODY_RATE_MAX` in magnitude.
    """
    st = run.state
    vx, vy, vz = st.vel_world.tolist()
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    omega = st.omega_drone.ravel().tolist()
    if speed < SPEED_MAX:  # a plain loop: this runs every step (a NaN fails both tests)
        for w in omega:
            if not -BODY_RATE_MAX < w < BODY_RATE_MAX:
                break
        else:
            return ''
    rate = math.nan if any(w != w for w in omega) else max(abs(w) for w in omega)
    return (f'diverged at step {run.k}: payload speed {speed:.3g} m/s (bound '
            f'{SPEED_MAX:g}), drone body rate {rate:.3g} rad/s (bound {BODY_RATE_MAX:g})')


class LockstepServer:
    """Owner of the simulator's run and of the lockstep policy (module doc)."""

    def __init__(self, cfg: simulator.SimConfig, policy: Policy,
                 n_steps: int | None = None) -> None:
        self.cfg = cfg
        self.policy = policy
        self.n_steps = cfg.n_steps if n_steps is None else min(int(n_steps), cfg.n_steps)
        self.run = simulator.start(cfg)
        self.started = False
        self.finished: Finish | None = None
        self.finished_at = 0.0
        self.timeouts = 0
        self.consecutive = 0
        self.latency_s: list = []
        self._sync = lockstep.StepCollector(range(1, N_DRONES + 1))
        self._ready_since = None
        self._sent_at = 0.0

    # -- events -----------------------------------------------------------------------------
    def start(self, now: float) -> list:
        """Open the start gate now (the in-process driver; the node goes through
        :meth:`on_tick`)."""
        if self.started or self.finished is not None:
            return []
        self.started = True
        self._sent_at = now
        return [Start(), *self._new_step(now)]

    def on_tick(self, now: float, graph_ready: bool = True) -> list:
        """The driver's timer: the start gate before step 0, the command timeout after."""
        if self.finished is not None:
            return []
        if not self.started:
            if not graph_ready:
                self._ready_since = None
            elif self._ready_since is None:
                self._ready_since = now
            elif now - self._ready_since >= self.policy.settle_s:
                return self.start(now)
            return []
        if now - self._sent_at < self.policy.timeout_s:
            return []
        missing = tuple(self.missing())
        self.timeouts += 1
        self.consecutive += 1
        reason = (f'no command from drone(s) {list(missing)} for step {self.run.k} within '
                  f'{self.policy.timeout_s:g} s (timeout {self.consecutive}/'
                  f'{self.policy.max_timeouts})')
        status = Status(self.run.k, reason, missing, self.timeouts)
        if self.consecutive >= self.policy.max_timeouts:
            return [status, self._finish(now, f'gave up: {reason}', 1, missing)]
        self._sent_at = now
        return [status, Resend(self.run.k)]

    def on_command(self, index: int, ns: int, thrust: float, torque_body, now: float) -> list:
        """Drone ``index``'s command (thrust [N], torque (3,) [N m] body FRD) stamped ``ns``
        [ns of sim time]; the last one of the current step integrates to the next."""
        if self.finished is not None or not self.started:
            return []
        if ns != self.run.k * self.cfg.dt_ns:  # run.t_ns(cfg), inline: 4 calls a step
            return []  # another step's (a late repeat, or a stamp the server is not at)
        _status, cmds = self._sync.add(index, ns, (thrust, torque_body))
        if cmds is None:
            return []
        return self._integrate([cmds[i][0] for i in range(1, N_DRONES + 1)],
                               [cmds[i][1] for i in range(1, N_DRONES + 1)], now)

    def on_commands(self, ns: int, thrust, torque_body, now: float) -> list:
        """Every drone's command of one step at once (the in-process driver): ``thrust``
        (N_DRONES,) [N] and ``torque_body`` (N_DRONES, 3) [N m] of drones 1..N_DRONES, all
        stamped ``ns``. The same run and actions as :meth:`on_command` for drones 1..N_DRONES
        in turn (the actions of the last call)."""
        if (self.finished is not None or not self.started or ns != self.run.k * self.cfg.dt_ns
                or not self._sync.add_all(ns)):
            actions = []
            for i in range(N_DRONES):
                actions = self.on_command(i + 1, ns, thrust[i], torque_body[i], now)
            return actions
        return self._integrate(thrust, torque_body, now)

    def _integrate(self, thrust, torque_body, now: float) -> list:
        """The current step's commands are complete: integrate to the next step."""
        self.consecutive = 0
        self.latency_s.append(now - self._sent_at)
        k = self.run.k
        try:
            self.run = simulator.advance(self.cfg, self.run, thrust, torque_body)
        except ValueError as exc:
            return [self._finish(now, f'simulation failed at step {k}: {exc}', 1)]
        why = divergence(self.run)
        if why:
            return [self._finish(now, why, 1)]
        return self._new_step(now)

    def sent(self, now: float) -> None:
        """The driver has sent the current step's inputs (or re-sent them)."""
        self._sent_at = now

    # -- state ------------------------------------------------------------------------------
    def missing(self) -> list:
        """Drones whose command for the current step has not arrived."""
        pending = self._sync.missing().get(self.run.t_ns(self.cfg))
        return list(pending) if pending is not None else list(range(1, N_DRONES + 1))

    def latency_ms(self) -> tuple | None:
        """``(median, p99)`` [ms] of the step latencies so far, None before the first."""
        if not self.latency_s:
            return None
        lat = sorted(self.latency_s)
        n = len(lat)
        return 1e3 * lat[n // 2], 1e3 * lat[min(n - 1, int(0.99 * n))]

    def t_ns(self) -> int:
        """Sim time of the current step [ns]."""
        return self.run.t_ns(self.cfg)

    @property
    def exit_code(self) -> int:
        return 0 if self.finished is None else self.finished.exit_code

    # -- internals --------------------------------------------------------------------------
    def _new_step(self, now: float) -> list:
        k = self.run.k
        out = [Publish(k)]
        if k % self.policy.status_every == 0:
            due = k % self.policy.latency_every == 0
            out.append(Status(k, '', (), self.timeouts, self.latency_ms() if due else None))
        if k >= self.n_steps:
            out.append(self._finish(now, DURATION_REACHED, 0))
        return out

    def _finish(self, now: float, reason: str, code: int, missing=()) -> Finish:
        self.finished = Finish(self.run.k, reason, tuple(missing), self.timeouts,
                               self.latency_ms(), code)
        self.finished_at = now
        return self.finished
