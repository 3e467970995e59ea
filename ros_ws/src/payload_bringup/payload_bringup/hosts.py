"""``./fly --hosts netns``: the graph on separate hosts with radio faults (no rclpy here).

:class:`HostsRun` ties :mod:`payload_bringup.netns` (namespaces, addresses) and
:mod:`payload_bringup.faults` (nftables rules) to the graph runner
(:func:`payload_bringup.graph.fly` takes it as ``hosts``): it wraps every node's command with
its host, gives the nodes their DDS environment, puts the fly monitor on the ``world`` host,
starts the outage scheduler, and at the end writes ``<bag>_run/radio.json`` (the counters
per link, read back from nftables, and what was applied), which the report picks up.

Besides the fault table, every host has a small accounting table (``inet payload_acct``:
unicast IPv4 packets sent to and received from each other host on ``pl0``), which shows
end to end that the wiring loses nothing and the radio loses what the fault counters say.
"""
from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys

from payload_bringup import faults, netns

ACCT_TABLE = 'payload_acct'
INSTALL_SCRIPT = 'tools/install_nftables.sh'


def ensure_nft() -> None:
    """Make sure ``nft`` exists: install Debian's ``nftables`` (root) or raise NetnsError."""
    if shutil.which('nft'):
        return
    root = pathlib.Path(os.environ.get('PAYLOAD_ROOT', pathlib.Path.cwd()))
    script = root / INSTALL_SCRIPT
    print('fly: nft (nftables) is missing; installing it with ' + str(script), file=sys.stderr)
    proc = subprocess.run(['bash', str(script)], capture_output=True, text=True)
    if proc.returncode != 0 or not shutil.which('nft'):
        raise netns.NetnsError('nftables (nft) is needed for --hosts netns and could not be '
                               f'installed: {(proc.stderr or proc.stdout).strip()[-400:]}; '
                               'install the Debian package nftables (apt-get install nftables)')


def acct_ruleset(host: str, hosts) -> str:
    """Accounting table of one host: unicast packets to/from each other host on pl0."""
    lines = [f'table inet {ACCT_TABLE} {{']
    others = [h for h in hosts if h != host]
    for o in others:
        lines += [f'  counter tx_to_{o} {{ }}', f'  counter rx_from_{o} {{ }}']
    lines += ['  chain output {', '    type filter hook output priority 0; policy accept;']
    for o in others:
        lines.append(f'    oifname "{netns.HOST_IFACE}" ip daddr {netns.host_address(o)} '
                     f'counter name tx_to_{o}')
    lines += ['  }', '  chain input {', '    type filter hook input priority 0; policy accept;']
    for o in others:
        lines.append(f'    iifname "{netns.HOST_IFACE}" ip saddr {netns.host_address(o)} '
                     f'pkttype host counter name rx_from_{o}')
    lines += ['  }', '}']
    return '\n'.join(lines) + '\n'


def _counters(out: str, table: str) -> dict:
    data = json.loads(out)
    return {c['counter']['name']: int(c['counter']['packets']) for c in data.get('nftables', [])
            if 'counter' in c and c['counter'].get('table') == table}


class HostsRun:
    """One run on separate hosts (a context manager around a :class:`netns.Topology`)."""

    def __init__(self, loss: float = 0.0, outages=(), run_id: str | None = None) -> None:
        self.loss = faults.check_loss(loss)
        self.outages = list(outages)
        self.topology = netns.Topology(run_id)
        self._saved_env: dict | None = None
        self.created = False

    # life cycle ------------------------------------------------------------------------
    def create(self) -> 'HostsRun':
        netns.require_root()
        ensure_nft()
        self.topology.create()
        try:
            t = self.topology
            t.run_in(netns.BRIDGE_HOST, ['nft', '-f', '-'],
                     input_text=faults.ruleset(self.loss, netns.N_DRONES))
            for host in t.hosts:
                t.run_in(host, ['nft', '-f', '-'], input_text=acct_ruleset(host, t.hosts))
        except BaseException:
            self.topology.close()
            raise
        self.created = True
        return self

    def close(self) -> None:
        self.leave_monitor()
        self.topology.close()
        self.created = False

    def __enter__(self) -> 'HostsRun':
        return self.create()

    def __exit__(self, *exc) -> None:
        self.close()

    # hooks of graph.fly ------------------------------------------------------------------
    def node_env(self, env: dict) -> dict:
        return self.topology.node_env(env)

    def wrap(self, name: str, argv: list) -> list:
        return self.topology.wrap(name, argv)

    def enter_monitor(self) -> None:
        """The fly monitor's DDS participant on the ``world`` host (UDP-only profile)."""
        self._saved_env = {k: os.environ.get(k) for k in
                           ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTRTPS_DEFAULT_PROFILES_FILE',
                            'FASTDDS_DEFAULT_PROFILES_FILE', 'ROS_STATIC_PEERS')}
        env = self.node_env(os.environ)
        for k in self._saved_env:
            if k in env:
                os.environ[k] = env[k]
            else:
                os.environ.pop(k, None)
        self.topology.enter('world')

    def leave_monitor(self) -> None:
        self.topology.leave()
        if self._saved_env is not None:
            for k, v in self._saved_env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            self._saved_env = None

    def observers(self) -> int:
        """Observers :meth:`start_extra` adds (the simulator's ``sim.wait_observers``): the
        fault scheduler says so on /graph/ready once its /clock subscription has matched.
        One that matched the simulator late saw no sim time of a short lockstep flight and
        applied no outage (fresh-clone CI, a 2.5 s flight with ``--radio-outage 1:0.5``)."""
        return 1 if self.outages else 0

    def start_extra(self, group, run_dir: pathlib.Path, wall_per_sim: float = 1.0) -> None:
        """Start the outage scheduler (when there are outages) on the world host
        (``wall_per_sim``: payload_bringup.faults.OutageSchedule)."""
        if not self.outages:
            return
        argv = [sys.executable, '-m', 'payload_bringup.fault_scheduler_node',
                '--bridge-ns', self.topology.bridge_ns, '--log', run_dir / 'outages.jsonl',
                '--wall-per-sim', repr(float(wall_per_sim))]
        for o in self.outages:
            argv += ['--outage', f'{o.drone}:{o.start_s!r}:{o.duration_s!r}' if o.drone
                     else f'{o.start_s!r}:{o.duration_s!r}']
        group.start('fault_scheduler', argv)

    # counters ----------------------------------------------------------------------------
    def fault_counters(self) -> dict:
        out = self.topology.run_in(netns.BRIDGE_HOST, ['nft', '-j', 'list', 'counters',
                                                       'table', faults.FAMILY, faults.TABLE])
        return faults.parse_counters(out.stdout)

    def host_counters(self) -> dict:
        out = {}
        for host in self.topology.hosts:
            text = self.topology.run_in(host, ['nft', '-j', 'list', 'counters', 'table', 'inet',
                                               ACCT_TABLE]).stdout
            out[host] = _counters(text, ACCT_TABLE)
        return out

    def report(self, run_dir: pathlib.Path | None = None) -> dict:
        """Counters and applied outages as a dict (and ``<run_dir>/radio.json``)."""
        applied = []
        log = run_dir / 'outages.jsonl' if run_dir else None
        if log is not None and log.is_file():
            starts = {}
            for line in log.read_text().splitlines():
                e = json.loads(line)
                if e['event'] == 'start':
                    starts[e['drone']] = e
                else:
                    s0 = starts.pop(e['drone'], None) or {}
                    applied.append({'drone': e['drone'], 'start_sim_s': s0.get('sim_s'),
                                    'end_sim_s': e['sim_s'],
                                    'wall_s': round(e['wall_s'] - s0['wall_s'], 3)
                                    if 'wall_s' in s0 else None})
            applied += [{'drone': d, 'start_sim_s': s0['sim_s'], 'end_sim_s': None,
                         'wall_s': None} for d, s0 in starts.items()]
        data = {'hosts': 'netns', 'run_id': self.topology.run_id, 'loss': self.loss,
                'outages': [{'drone': o.drone, 'start_s': o.start_s,
                             'duration_s': o.duration_s} for o in self.outages],
                'applied': sorted(applied, key=lambda a: (a['start_sim_s'] or 0, a['drone'])),
                'links': faults.link_report(self.fault_counters(), netns.N_DRONES),
                'host_counters': self.host_counters(),
                'bridge_ports': self.topology.link_stats(),
                'addresses': {h: netns.host_address(h) for h in self.topology.hosts}}
        if run_dir is not None:
            (run_dir / 'radio.json').write_text(json.dumps(data, indent=1) + '\n')
        return data


def fly(run: HostsRun, flat: dict, files, overrides, bag: pathlib.Path, progress: bool = True,
        **graph_kwargs) -> int:
    """``./fly --hosts netns``: create the hosts, fly the graph on them, write radio.json,
    remove everything (also on Ctrl-C, SIGTERM and failure). Returns the exit code.

    ``graph_kwargs`` go to :func:`payload_bringup.graph.fly` as they are (e.g. ``kills``).
    """
    import signal

    from payload_bringup import graph

    def on_term(*_):
        raise KeyboardInterrupt
    old = signal.signal(signal.SIGTERM, on_term)
    try:
        try:
            run.create()
        except (netns.NetnsError, OSError) as exc:
            print(f'fly: error: {exc}', file=sys.stderr)
            return graph.EXIT_USAGE
        outages = [f'{o.drone or "all"}:{o.start_s:g}:{o.duration_s:g}' for o in run.outages]
        print(f'fly: separate hosts, run {run.topology.run_id}: namespaces '
              f'{", ".join(run.topology.namespaces)}; radio loss {run.loss:g}, outages '
              f'{outages or "none"}', file=sys.stderr)
        code = graph.fly(flat, files, overrides, bag, progress=progress, hosts=run,
                         **graph_kwargs)
        run_dir = pathlib.Path(str(bag) + '_run')
        try:
            data = run.report(run_dir)
            drops = {k: sum(v[f'radio_{d}'][f'{c}_drops'] for d in ('down', 'up')
                            for c in ('loss', 'outage'))
                     for k, v in data['links'].items() if k.startswith('drone_')}
            print(f'fly: radio packets dropped per link {drops} ({run_dir / "radio.json"})',
                  file=sys.stderr)
        except (netns.NetnsError, OSError, ValueError) as exc:
            print(f'fly: warning: radio counters not read: {exc}', file=sys.stderr)
        return code
    except KeyboardInterrupt:
        return graph.EXIT_INTERRUPTED
    finally:
        run.close()
        signal.signal(signal.SIGTERM, old)
