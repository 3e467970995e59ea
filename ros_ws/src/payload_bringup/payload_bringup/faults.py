"""Radio faults on separate hosts: nftables rules, the outage schedule, the counters (no rclpy).

The rules live in the run's bridge namespace (:mod:`payload_bringup.netns`), in one table
``bridge payload_radio`` whose ``forward`` chain sees every frame that crosses the bridge,
with its input and output ports. A link is a pair of ports:

- radio link i: ``p-payload`` <-> ``p-drone_i``; each direction jumps to its own chain
  (``radio_i_down``: payload -> drone i, ``radio_i_up``: drone i -> payload) holding the
  fault rules and their counters;
- drone i's wiring: ``p-world`` <-> ``p-drone_i`` (its sensors and motors), and the
  payload's sensors ``p-world`` <-> ``p-payload``: counted and accepted *before* any fault
  rule, so no fault can ever drop them.

Faults (radio only):

- ``--radio-loss P`` (0 <= P <= 0.5): in every radio chain, ``numgen random mod 1000000 <
  round(P * 1e6)`` drops the frame: each frame is lost independently with probability P
  (the kernel's PRNG; every radio frame of both directions, discovery included).
- ``--radio-outage [I:]T:D``: from sim time T [s] for D [s] everything on drone I's radio
  link (both directions; every link without I) is dropped: the drone's port is an element of
  the set ``outage`` while the outage lasts. The fault scheduler
  (:mod:`payload_bringup.fault_scheduler_node`) follows sim time on ``/clock`` and adds or
  removes the element; sim time is seen every ``sim.clock_period_steps`` steps (50 ms of sim
  time by default), so an outage starts and ends up to one clock period late. In lockstep
  an outage stalls sim time, so it ends after D seconds of wall time
  (:class:`OutageSchedule`). The sim times at which each outage really started and ended
  are logged and reported.

Counters (named nftables counters, read back with ``nft -j list counters``): per radio
direction ``packets`` (all frames seen), ``loss_drops``, ``outage_drops``; per wiring link
``packets``. They go into ``<bag>_run/radio.json`` and the report.
"""
from __future__ import annotations

import dataclasses
import json
import re

from payload_common import validate

TABLE = 'payload_radio'
FAMILY = 'bridge'
MAX_LOSS = 0.5
LOSS_SCALE = 1_000_000
OUTAGE_SET = 'outage'


@dataclasses.dataclass(frozen=True)
class Outage:
    """An outage of drone ``drone``'s radio link (``None``: every link), sim seconds."""

    drone: int | None
    start_s: float
    duration_s: float

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def drones(self, n_drones: int) -> tuple:
        return tuple(range(1, n_drones + 1)) if self.drone is None else (self.drone,)


def check_loss(p) -> float:
    """``p`` as a float in [0, 0.5], or ValueError naming the option."""
    msg = f'--radio-loss must be in [0, {MAX_LOSS}] (a fraction of the radio packets), got {p!r}'
    try:
        value = validate.nonnegative('--radio-loss', p)
    except ValueError:
        raise ValueError(msg) from None
    if value > MAX_LOSS:
        raise ValueError(msg)
    return value


def parse_outage(text: str, n_drones: int = 4) -> Outage:
    """``'[I:]T:D'`` -> :class:`Outage` (I in 1..n_drones, T >= 0, D > 0, sim seconds)."""
    parts = str(text).split(':')
    if len(parts) not in (2, 3):
        raise ValueError(f'--radio-outage expects [I:]T:D (drone, start and duration in sim '
                         f'seconds), got {text!r}')
    drone = None
    if len(parts) == 3:
        if not re.fullmatch(r'\d+', parts[0].strip()):
            raise ValueError(f'--radio-outage {text!r}: drone index must be an integer')
        drone = int(parts[0])
        if not 1 <= drone <= n_drones:
            raise ValueError(f'--radio-outage {text!r}: drone index must be in 1..{n_drones}')
    try:
        start = validate.nonnegative('T', parts[-2].strip())
    except ValueError:
        raise ValueError(f'--radio-outage {text!r}: start T must be a number >= 0 s') from None
    try:
        duration = validate.positive('D', parts[-1].strip())
    except ValueError:
        raise ValueError(f'--radio-outage {text!r}: duration D must be a number > 0 s') from None
    return Outage(drone, start, duration)


def radio_port(i: int) -> str:
    return f'p-drone_{i}'


PAYLOAD_PORT, WORLD_PORT = 'p-payload', 'p-world'


def chain_names(n_drones: int) -> list:
    return [f'radio_{i}_{d}' for i in range(1, n_drones + 1) for d in ('down', 'up')]


def ruleset(loss: float, n_drones: int = 4) -> str:
    """The ``nft -f`` script of the fault table (idempotent: the table is recreated)."""
    loss = check_loss(loss)
    threshold = int(round(loss * LOSS_SCALE))
    lines = [f'table {FAMILY} {TABLE}', f'delete table {FAMILY} {TABLE}',
             f'table {FAMILY} {TABLE} {{',
             f'  set {OUTAGE_SET} {{ type ifname; }}']
    for name in chain_names(n_drones):
        for c in ('packets', 'loss_drops', 'outage_drops'):
            lines.append(f'  counter {name}_{c} {{ }}')
    for i in range(1, n_drones + 1):
        lines.append(f'  counter wiring_{i}_packets {{ }}')
    lines.append('  counter wiring_payload_packets { }')
    lines.append('  counter inter_drone_packets { }')
    lines += ['  chain forward {', '    type filter hook forward priority 0; policy accept;']
    lines.append(f'    iifname "{WORLD_PORT}" oifname "{PAYLOAD_PORT}" '
                 'counter name wiring_payload_packets accept')
    lines.append(f'    iifname "{PAYLOAD_PORT}" oifname "{WORLD_PORT}" '
                 'counter name wiring_payload_packets accept')
    for i in range(1, n_drones + 1):
        port = radio_port(i)
        lines.append(f'    iifname "{WORLD_PORT}" oifname "{port}" '
                     f'counter name wiring_{i}_packets accept')
        lines.append(f'    iifname "{port}" oifname "{WORLD_PORT}" '
                     f'counter name wiring_{i}_packets accept')
        lines.append(f'    iifname "{PAYLOAD_PORT}" oifname "{port}" jump radio_{i}_down')
        lines.append(f'    iifname "{port}" oifname "{PAYLOAD_PORT}" jump radio_{i}_up')
    drones = ', '.join(f'"{radio_port(i)}"' for i in range(1, n_drones + 1))
    lines.append(f'    iifname {{ {drones} }} oifname {{ {drones} }} '
                 'counter name inter_drone_packets accept')
    lines.append('  }')
    for i in range(1, n_drones + 1):
        for d, drone_side in (('down', 'oifname'), ('up', 'iifname')):
            name = f'radio_{i}_{d}'
            lines += [f'  chain {name} {{',
                      f'    counter name {name}_packets',
                      f'    {drone_side} @{OUTAGE_SET} counter name {name}_outage_drops drop']
            if threshold > 0:
                lines.append(f'    numgen random mod {LOSS_SCALE} < {threshold} '
                             f'counter name {name}_loss_drops drop')
            lines += ['    accept', '  }']
    lines.append('}')
    return '\n'.join(lines) + '\n'


def outage_command(drone: int, start: bool) -> str:
    """``nft`` command (one line) that starts or ends drone ``drone``'s radio outage."""
    verb = 'add' if start else 'delete'
    return f'{verb} element {FAMILY} {TABLE} {OUTAGE_SET} {{ "{radio_port(drone)}" }}'


class OutageSchedule:
    """Which radio links are out, and the changes to apply since the last call.

    An outage starts at the first sim time >= T and ends at sim time T + D, or once
    ``D * wall_per_sim`` seconds of wall time have passed since it started, whichever comes
    first. In real time the two coincide (``wall_per_sim`` is ``1 / sim.realtime_factor``:
    on a slowed clock D seconds of sim time take D / factor of wall time); in lockstep
    (``wall_per_sim`` 1) an outage stalls sim time (the simulator waits for the commands),
    so there it lasts D seconds of wall time and the RELIABLE QoS delivers what was held
    back afterwards. Overlapping outages of one link merge.
    """

    def __init__(self, outages, n_drones: int = 4, wall_per_sim: float = 1.0) -> None:
        if not wall_per_sim > 0.0 or wall_per_sim == float('inf'):
            raise ValueError(f'wall_per_sim must be positive and finite, got {wall_per_sim}')
        self.outages = list(outages)
        self.n_drones = n_drones
        self.wall_per_sim = float(wall_per_sim)
        self.out: set = set()
        self._wall_start: dict = {}
        self._done: set = set()

    def _active(self, k: int, o: Outage, t_s: float, wall_s: float) -> bool:
        if k in self._done or t_s < o.start_s:
            return False
        self._wall_start.setdefault(k, wall_s)
        if t_s >= o.end_s or wall_s - self._wall_start[k] >= o.duration_s * self.wall_per_sim:
            self._done.add(k)
            return False
        return True

    def update(self, t_s: float, wall_s: float) -> list:
        """``[(drone, started: bool), ...]`` to apply now (sorted), and remember them.

        ``t_s``: the newest sim time seen [s]; ``wall_s``: a monotonic wall clock [s].
        """
        now = {i for k, o in enumerate(self.outages) if self._active(k, o, t_s, wall_s)
               for i in o.drones(self.n_drones)}
        changes = [(i, True) for i in sorted(now - self.out)]
        changes += [(i, False) for i in sorted(self.out - now)]
        self.out = now
        return changes

    def finished(self) -> bool:
        return len(self._done) == len(self.outages)


def parse_counters(nft_json: str) -> dict:
    """``nft -j list counters table bridge payload_radio`` -> ``{name: packets}``."""
    data = json.loads(nft_json)
    out = {}
    for item in data.get('nftables', []):
        c = item.get('counter')
        if c and c.get('table') == TABLE:
            out[c['name']] = int(c['packets'])
    return out


def link_report(counters: dict, n_drones: int = 4) -> dict:
    """Per drone: radio down/up (packets, loss and outage drops, delivered) and wiring."""
    links = {}
    for i in range(1, n_drones + 1):
        entry = {}
        for d in ('down', 'up'):
            name = f'radio_{i}_{d}'
            pk = counters.get(f'{name}_packets', 0)
            ld = counters.get(f'{name}_loss_drops', 0)
            od = counters.get(f'{name}_outage_drops', 0)
            entry[f'radio_{d}'] = {'packets': pk, 'loss_drops': ld, 'outage_drops': od,
                                   'delivered': pk - ld - od}
        entry['wiring'] = {'packets': counters.get(f'wiring_{i}_packets', 0)}
        links[f'drone_{i}'] = entry
    links['payload_wiring'] = {'packets': counters.get('wiring_payload_packets', 0)}
    links['inter_drone'] = {'packets': counters.get('inter_drone_packets', 0)}
    return links


def report_lines(radio: dict) -> list:
    """Markdown lines of the radio section of a report (from ``radio.json``)."""
    lines = ['## Radio (separate hosts)', '',
             f'- hosts: {radio.get("hosts")}, run {radio.get("run_id")}; radio loss '
             f'{radio.get("loss", 0):g}; outages: '
             + (', '.join(f'{"all" if o["drone"] is None else "drone " + str(o["drone"])} '
                          f'{o["start_s"]:g} s + {o["duration_s"]:g} s'
                          for o in radio.get('outages', [])) or 'none')]
    for a in radio.get('applied', []):
        lines.append(f'- outage of drone {a["drone"]}\'s radio applied at sim '
                     f'{a["start_sim_s"]} s, ended at sim {a.get("end_sim_s")} s '
                     f'({a.get("wall_s")} s of wall time)')
    lines += ['', '| link | direction | packets | lost (random) | lost (outage) | delivered |',
              '|---|---|---|---|---|---|']
    for name, entry in radio.get('links', {}).items():
        if name in ('payload_wiring', 'inter_drone'):
            label = ('payload wiring (world <-> payload)' if name == 'payload_wiring'
                     else 'drone <-> drone (DDS discovery only)')
            lines.append(f'| {label} | both | {entry["packets"]} | - | - | all |')
            continue
        for d, label in (('down', 'payload -> drone'), ('up', 'drone -> payload')):
            r = entry[f'radio_{d}']
            lines.append(f'| {name} radio | {label} | {r["packets"]} | {r["loss_drops"]} | '
                         f'{r["outage_drops"]} | {r["delivered"]} |')
        lines.append(f'| {name} wiring (world <-> drone) | both | '
                     f'{entry["wiring"]["packets"]} | - | - | all |')
    return lines + ['']
