"""What ``./fly`` does when a node dies, and the ``--kill I@T`` test aid (no ROS, no I/O).

- Real time (``--timing realtime``): a node that dies is restarted, as launch's
  ``respawn=True`` does, at most ``max_respawns`` times over the whole flight (``--respawn
  N``, default :data:`DEFAULT_RESPAWNS`); each restart is announced. The simulator and the
  recorder are never restarted (the simulator owns the flight; a new recorder would start a
  new bag): their death ends the flight.
- Lockstep: a node that dies ends the flight (exit 1), as before: lockstep cannot go on
  without it.
- ``--kill I@T`` (repeatable) sends SIGKILL to agent ``I`` (1..4) once sim time reaches
  ``T`` [s] (as seen by ``./fly`` on ``/clock`` and ``/sim/status``, so within about
  0.1 s of sim time). In real time the agent is then respawned like any dead node and joins
  mid-flight (its filter starts from its first measurements, its adaptive states from their
  initial values).
"""
from __future__ import annotations

from dataclasses import dataclass, field

DEFAULT_RESPAWNS = 3
NOT_RESPAWNED = ('payload_sim', 'recorder')
N_DRONES = 4


def parse_kill(text: str) -> tuple:
    """``'I@T'`` -> ``(I, T)``: agent index 1..4, sim time T >= 0 [s]; ValueError if bad."""
    index, sep, when = str(text).partition('@')
    try:
        i, t = int(index), float(when)
    except ValueError:
        raise ValueError(f'--kill expects I@T (agent index @ sim seconds), got {text!r}') \
            from None
    if not sep or not 1 <= i <= N_DRONES or not t >= 0.0 or t == float('inf'):
        raise ValueError(f'--kill {text!r}: I must be 1..{N_DRONES} and T a finite time >= 0')
    return i, t


def agent_name(index: int) -> str:
    """The process name ``./fly`` gives agent ``index``."""
    return f'drone_{int(index)}'


@dataclass
class Supervisor:
    """Respawn and kill decisions of one flight (module doc).

    Attributes
    ----------
    respawn : bool
        Restart dead nodes (real time).
    max_respawns : int
        Restarts allowed over the flight.
    kills : list of (int, float)
        ``(agent index, sim time [s])`` still to do.
    """

    respawn: bool
    max_respawns: int = DEFAULT_RESPAWNS
    kills: list = field(default_factory=list)
    respawns: int = 0
    killed: list = field(default_factory=list)

    def __post_init__(self) -> None:
        if int(self.max_respawns) < 0:
            raise ValueError(f'max_respawns must be >= 0, got {self.max_respawns}')
        self.kills = sorted(self.kills, key=lambda k: k[1])

    def due_kills(self, t_sim_s: float) -> list:
        """Names of the agents to SIGKILL now (each kill is handed out once)."""
        due = [k for k in self.kills if k[1] <= t_sim_s]
        self.kills = [k for k in self.kills if k[1] > t_sim_s]
        names = [agent_name(i) for i, _t in due]
        self.killed += names
        return names

    def on_death(self, name: str, code: int) -> tuple:
        """``(restart, message)`` for the node ``name`` that exited with ``code``."""
        why = ' (--kill)' if name in self.killed else ''
        if not self.respawn:
            return False, f'{name} exited with code {code}{why}'
        if name in NOT_RESPAWNED:
            return False, f'{name} exited with code {code}{why}; it is not respawned'
        if self.respawns >= self.max_respawns:
            return False, (f'{name} exited with code {code}{why}; respawn limit '
                           f'({self.max_respawns}) reached')
        self.respawns += 1
        return True, (f'{name} exited with code {code}{why}; respawning it '
                      f'({self.respawns}/{self.max_respawns})')
