"""Separate hosts for the graph: one Linux network namespace per computer (no rclpy here).

``./fly --hosts netns`` puts every node on a network stack of its own, as on the vehicles:

========== ============================== =============== ==================
host       nodes                          address         MAC
========== ============================== =============== ==================
world      payload_sim, recorder, fly     198.18.0.1/24   02:70:6c:00:00:01
payload    payload_controller             198.18.0.2/24   02:70:6c:00:00:02
drone_i    drone_agent i (i = 1..4)       198.18.0.1i/24  02:70:6c:00:00:1i
========== ============================== =============== ==================

Each host namespace ``<run>-<host>`` has ``lo`` and one veth end ``pl0``; the other end,
``p-<host>``, is a port of the bridge ``br0``, which sits in a namespace of its own,
``<run>-bridge``. ``<run>`` is ``pl`` + 8 hex digits, new for every run, so two runs (or two
tests) never collide; the addresses are the same in every run because every run has its own
bridge. Nothing is created in the machine's own (root) namespace: every link is made inside
the run's namespaces, there is no default route (only the /24 on ``pl0`` and a multicast
route for DDS discovery), no link to a real interface, IPv6 is off, neighbour entries and the
bridge's forwarding entries are static (no ARP, no router solicitation, no flooding of
unicast: the only packets on the bridge are the graph's, each on its own pair of ports).
Addresses are from 198.18.0.0/15, the block set aside for network benchmarking (RFC 2544).

**The radio and the wiring.** ``payload`` <-> ``drone_i`` is drone i's radio link;
``world`` <-> ``drone_i`` models the drone's own wiring (its sensors and motors: the
simulator is the physics) and ``world`` <-> ``payload`` the payload's own sensors. One
address per host, one bridge port per host: a link is a pair of bridge ports, and the fault
rules (:mod:`payload_bringup.faults`, nftables ``bridge`` family in the bridge namespace)
match the radio's port pairs only.

**DDS between hosts is UDP only.** Node processes get ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``
(inside these namespaces the bridge is the only network) and the Fast DDS profile
``tools/fastdds_netns.xml`` (``useBuiltinTransports=false`` and one UDPv4 transport: no
shared-memory transport). Besides, every host process gets a private ``/dev/shm`` (a tmpfs
of its own in a mount namespace of its own), so that no shared-memory segment can be shared
across hosts whatever the middleware does (measured in ``docs/netns.md``).

**Clean-up.** A run holds ``flock`` on ``/run/payload_netns/<run>.lock``. :meth:`Topology.close`
ends every process inside the run's namespaces by PID and deletes the namespaces (which
removes their links, bridge and nftables tables with them). A run killed by SIGKILL cannot do
this; its node processes die with it (``PR_SET_PDEATHSIG``), and :func:`cleanup_stale` (called
at the start of every ``--hosts netns`` run, and by ``./fly cleanup``) removes the namespaces
of every run whose lock is no longer held.
"""
from __future__ import annotations

import ctypes
import fcntl
import json
import os
import pathlib
import re
import secrets
import shutil
import signal
import subprocess
import time

PREFIX = 'pl'
RUN_ID_RE = re.compile(rf'^({PREFIX}[0-9a-f]{{8}})-([a-z0-9_]+)$')
LOCK_DIR = pathlib.Path('/run/payload_netns')
N_DRONES = 4
HOSTS = ('world', 'payload', *(f'drone_{i}' for i in range(1, N_DRONES + 1)))
BRIDGE_HOST = 'bridge'
BRIDGE = 'br0'
HOST_IFACE = 'pl0'
SUBNET_PREFIX = 24
MULTICAST_ROUTE = '224.0.0.0/4'
# Which host each process of the graph runs on (process name as graph.start_graph names it).
NODE_HOSTS = {'recorder': 'world', 'payload_sim': 'world', 'fault_scheduler': 'world',
              'payload_controller': 'payload',
              **{f'drone_{i}': f'drone_{i}' for i in range(1, N_DRONES + 1)}}
PROFILE_NAME = 'fastdds_netns.xml'
CLONE_NEWNET = 0x40000000


class NetnsError(RuntimeError):
    """Setting up or using the namespaces failed (the message says what to do)."""


def host_octet(host: str) -> int:
    """Last octet of ``host``'s address: world 1, payload 2, drone_i 10 + i."""
    if host == 'world':
        return 1
    if host == 'payload':
        return 2
    m = re.fullmatch(r'drone_(\d+)', host)
    if m and 1 <= int(m.group(1)) <= 99:
        return 10 + int(m.group(1))
    raise ValueError(f'unknown host {host!r} (world, payload or drone_<i>)')


def host_address(host: str) -> str:
    """IPv4 address of ``host`` (198.18.0.0/24, inside 198.18.0.0/15)."""
    return f'198.18.0.{host_octet(host)}'


def host_mac(host: str) -> str:
    """Fixed, locally administered MAC of ``host``'s interface (static neighbours)."""
    return f'02:70:6c:00:00:{host_octet(host):02x}'


def bridge_port(host: str) -> str:
    """Name of ``host``'s veth end on the bridge (inside the bridge namespace)."""
    host_octet(host)
    return f'p-{host}'


def host_of(process_name: str) -> str:
    """The host a graph process runs on (:data:`NODE_HOSTS`)."""
    try:
        return NODE_HOSTS[process_name]
    except KeyError:
        raise ValueError(f'no host for process {process_name!r}; known: '
                         f'{sorted(NODE_HOSTS)}') from None


def new_run_id() -> str:
    return f'{PREFIX}{secrets.token_hex(4)}'


def require_root(what: str = '--hosts netns') -> None:
    """Raise :class:`NetnsError` unless this process may create network namespaces."""
    if os.geteuid() != 0:
        raise NetnsError(f'{what} needs root (network namespaces, veth links, nftables); '
                         'run as root, or fly without --hosts')
    if shutil.which('ip') is None:
        raise NetnsError(f'{what} needs the `ip` command (Debian package iproute2)')


def profile_path() -> pathlib.Path:
    """``tools/fastdds_netns.xml`` of the project (``PAYLOAD_ROOT``)."""
    root = pathlib.Path(os.environ.get('PAYLOAD_ROOT', pathlib.Path.cwd()))
    path = root / 'tools' / PROFILE_NAME
    if not path.is_file():
        raise NetnsError(f'Fast DDS profile {path} not found (PAYLOAD_ROOT={root})')
    return path


def _run(argv: list, check: bool = True, input_text: str | None = None
         ) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(a) for a in argv], capture_output=True, text=True,
                          input=input_text, timeout=30)
    if check and proc.returncode != 0:
        raise NetnsError(f'`{" ".join(map(str, argv))}` failed ({proc.returncode}): '
                         f'{proc.stderr.strip() or proc.stdout.strip()}')
    return proc


def list_netns() -> list:
    """Names of the named network namespaces (``ip netns list``)."""
    out = _run(['ip', 'netns', 'list'], check=False).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def netns_pids(name: str) -> list:
    """PIDs of the processes inside namespace ``name`` (``ip netns pids``)."""
    out = _run(['ip', 'netns', 'pids', name], check=False).stdout
    return [int(p) for p in out.split() if p.isdigit()]


def _kill_pids(pids, timeout_s: float = 3.0) -> None:
    """SIGTERM each PID, then SIGKILL whatever is still alive after ``timeout_s``."""
    for sig, wait_s in ((signal.SIGTERM, timeout_s), (signal.SIGKILL, 2.0)):
        alive = []
        for pid in pids:
            try:
                os.kill(pid, sig)
                alive.append(pid)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait_s
        while alive and time.monotonic() < deadline:
            alive = [p for p in alive if pathlib.Path(f'/proc/{p}').exists()
                     and _state(p) != 'Z']
            time.sleep(0.05)
        pids = alive
        if not pids:
            return


def _state(pid: int) -> str:
    try:
        return pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except (OSError, IndexError):
        return 'X'


def delete_namespaces(names) -> None:
    """End every process inside each namespace (by PID), then delete the namespaces."""
    names = list(names)
    pids = sorted({p for n in names for p in netns_pids(n)} - {os.getpid()})
    if pids:
        _kill_pids(pids)
    for name in names:
        _run(['ip', 'netns', 'delete', name], check=False)


def _lock_path(run_id: str) -> pathlib.Path:
    return LOCK_DIR / f'{run_id}.lock'


def _lock_held(run_id: str) -> bool:
    """True when a live process holds the run's lock (a SIGKILLed run's lock is free)."""
    path = _lock_path(run_id)
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def leftovers(run_id: str | None = None) -> dict:
    """What exists of this project's runs (all runs, or one): namespaces, root-namespace
    links and lock files carrying the prefix. The clean-up test expects all empty."""
    def mine(name: str) -> bool:
        m = RUN_ID_RE.match(name)
        return bool(m) and (run_id is None or m.group(1) == run_id)

    links = []
    if shutil.which('ip'):
        out = _run(['ip', '-o', 'link', 'show'], check=False).stdout
        for line in out.splitlines():
            parts = line.split(':')
            if len(parts) > 1:
                name = parts[1].strip().split('@')[0]
                if name.startswith(PREFIX) and re.match(rf'^{PREFIX}[0-9a-f]{{8}}', name):
                    links.append(name)
    locks = sorted(p.name for p in LOCK_DIR.glob(f'{PREFIX}*.lock')
                   if run_id is None or p.name == f'{run_id}.lock') if LOCK_DIR.is_dir() else []
    return {'namespaces': sorted(n for n in list_netns() if mine(n)), 'links': links,
            'locks': locks}


def cleanup_stale(verbose: bool = False) -> list:
    """Remove the namespaces and lock files of every run whose lock nobody holds.

    A live run (another ``./fly`` or test) holds its lock and is left alone. Returns the
    names removed.
    """
    runs: dict = {}
    for name in list_netns():
        m = RUN_ID_RE.match(name)
        if m:
            runs.setdefault(m.group(1), []).append(name)
    if LOCK_DIR.is_dir():
        for path in LOCK_DIR.glob(f'{PREFIX}*.lock'):
            runs.setdefault(path.stem, [])
    removed = []
    for run_id, names in sorted(runs.items()):
        if _lock_held(run_id):
            continue
        delete_namespaces(names)
        _lock_path(run_id).unlink(missing_ok=True)
        removed += names
        if verbose:
            print(f'netns: removed leftovers of run {run_id}: {names or "lock file"}')
    return removed


def _setns(path: str) -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    fd = os.open(path, os.O_RDONLY)
    try:
        if libc.setns(fd, CLONE_NEWNET) != 0:
            err = ctypes.get_errno()
            raise NetnsError(f'setns({path}) failed: {os.strerror(err)}')
    finally:
        os.close(fd)


class Topology:
    """The namespaces, links and addresses of one run (a context manager).

    ``Topology().create()`` builds everything (and removes it again if any step fails);
    :meth:`close` removes everything; :meth:`wrap` turns a process's argv into one that runs
    on a host; :meth:`node_env` is the DDS environment of a node process.
    """

    def __init__(self, run_id: str | None = None, hosts=HOSTS, private_shm: bool = True
                 ) -> None:
        self.run_id = run_id or new_run_id()
        if not re.fullmatch(rf'{PREFIX}[0-9a-f]{{8}}', self.run_id):
            raise ValueError(f'run id must be {PREFIX} + 8 hex digits, got {self.run_id!r}')
        self.hosts = tuple(hosts)
        for host in self.hosts:
            host_octet(host)
        self.private_shm = private_shm
        self._lock_fd = None
        self._created: list = []
        self._root_netns_fd = None

    # names ---------------------------------------------------------------------------
    def ns(self, host: str) -> str:
        """Namespace name of ``host`` (or of the bridge, host ``'bridge'``)."""
        return f'{self.run_id}-{host}'

    @property
    def bridge_ns(self) -> str:
        return self.ns(BRIDGE_HOST)

    @property
    def namespaces(self) -> list:
        return [self.bridge_ns, *(self.ns(h) for h in self.hosts)]

    # life cycle ------------------------------------------------------------------------
    def create(self) -> 'Topology':
        require_root()
        cleanup_stale()
        LOCK_DIR.mkdir(parents=True, exist_ok=True)
        self._lock_fd = os.open(_lock_path(self.run_id), os.O_RDWR | os.O_CREAT, 0o600)
        fcntl.flock(self._lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.write(self._lock_fd, json.dumps({'pid': os.getpid(),
                                            'namespaces': self.namespaces}).encode())
        try:
            self._build()
        except BaseException:
            self.close()
            raise
        return self

    def _build(self) -> None:
        br = self.bridge_ns
        for name in self.namespaces:
            _run(['ip', 'netns', 'add', name])
            self._created.append(name)
            _run(['ip', '-n', name, 'link', 'set', 'lo', 'up'])
            self._sysctl(name, 'net.ipv6.conf.all.disable_ipv6', 1)
            self._sysctl(name, 'net.ipv6.conf.default.disable_ipv6', 1)
        _run(['ip', '-n', br, 'link', 'add', BRIDGE, 'type', 'bridge', 'stp_state', '0',
              'forward_delay', '0', 'mcast_snooping', '0'])
        for host in self.hosts:
            port, ns = bridge_port(host), self.ns(host)
            _run(['ip', '-n', br, 'link', 'add', port, 'type', 'veth', 'peer', 'name',
                  HOST_IFACE, 'netns', ns])
            _run(['ip', '-n', br, 'link', 'set', port, 'master', BRIDGE, 'up'])
            # Static forwarding entry and no unknown-unicast flooding: a host's unicast
            # reaches its destination's port only (multicast, i.e. discovery, is flooded).
            _run(['ip', 'netns', 'exec', br, 'bridge', 'fdb', 'replace', host_mac(host),
                  'dev', port, 'master', 'static'])
            _run(['ip', '-n', br, 'link', 'set', port, 'type', 'bridge_slave', 'flood', 'off',
                  'learning', 'off'])
            _run(['ip', '-n', ns, 'link', 'set', HOST_IFACE, 'address', host_mac(host)])
            _run(['ip', '-n', ns, 'addr', 'add', f'{host_address(host)}/{SUBNET_PREFIX}',
                  'dev', HOST_IFACE])
            _run(['ip', '-n', ns, 'link', 'set', HOST_IFACE, 'up'])
            _run(['ip', '-n', ns, 'route', 'add', MULTICAST_ROUTE, 'dev', HOST_IFACE])
            for other in self.hosts:
                if other != host:
                    _run(['ip', '-n', ns, 'neigh', 'replace', host_address(other), 'lladdr',
                          host_mac(other), 'dev', HOST_IFACE, 'nud', 'permanent'])
        _run(['ip', '-n', br, 'link', 'set', BRIDGE, 'up'])

    @staticmethod
    def _sysctl(ns: str, key: str, value) -> None:
        path = '/proc/sys/' + key.replace('.', '/')
        _run(['ip', 'netns', 'exec', ns, 'sh', '-c', f'echo {value} > {path}'])

    def close(self) -> None:
        """End every process in the run's namespaces, delete them, release the lock."""
        self.leave()
        delete_namespaces([n for n in self.namespaces if n in list_netns()])
        self._created.clear()
        if self._lock_fd is not None:
            _lock_path(self.run_id).unlink(missing_ok=True)
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> 'Topology':
        return self.create()

    def __exit__(self, *exc) -> None:
        self.close()

    # using it --------------------------------------------------------------------------
    def exec_argv(self, host: str) -> list:
        """Prefix that runs a command in ``host``'s namespace (``ip netns exec``), with a
        private /dev/shm, dying with its parent (SIGTERM on parent death)."""
        if host not in self.hosts and host != BRIDGE_HOST:
            raise ValueError(f'host {host!r} is not part of this topology {self.hosts}')
        argv = ['ip', 'netns', 'exec', self.ns(host)]
        if self.private_shm and host != BRIDGE_HOST:
            # ip netns exec gives the command a mount namespace of its own; mount a fresh
            # tmpfs on /dev/shm there (the root namespace's /dev/shm is not touched).
            argv += ['sh', '-c', 'mount -t tmpfs -o size=256m,mode=1777 payload_shm /dev/shm '
                     '&& exec setpriv --pdeathsig TERM -- "$@"', 'host-' + host]
        else:
            argv += ['setpriv', '--pdeathsig', 'TERM', '--']
        return argv

    def wrap(self, process_name: str, argv: list) -> list:
        """``argv`` run on the host of ``process_name`` (:data:`NODE_HOSTS`)."""
        return [*self.exec_argv(host_of(process_name)), *map(str, argv)]

    def run_in(self, host: str, argv: list, check: bool = True, input_text=None):
        """Run a short command in ``host``'s namespace (no private /dev/shm) and wait."""
        return _run(['ip', 'netns', 'exec', self.ns(host), *argv], check=check,
                    input_text=input_text)

    @staticmethod
    def node_env(env: dict) -> dict:
        """DDS environment of a process on a host: UDP only, discovery on the bridge."""
        env = dict(env)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
        env.pop('ROS_STATIC_PEERS', None)
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile_path())
        env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(profile_path())
        return env

    def enter(self, host: str) -> None:
        """Move the calling thread into ``host``'s network namespace (for the fly monitor:
        its DDS sockets are then on that host). :meth:`leave` moves it back."""
        if self._root_netns_fd is None:
            self._root_netns_fd = os.open(f'/proc/self/task/{os.getpid()}/ns/net',
                                          os.O_RDONLY)
        _setns(f'/run/netns/{self.ns(host)}')

    def leave(self) -> None:
        if self._root_netns_fd is not None:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.setns(self._root_netns_fd, CLONE_NEWNET)
            os.close(self._root_netns_fd)
            self._root_netns_fd = None

    def link_stats(self) -> dict:
        """Packets/bytes through each bridge port (``ip -s link`` in the bridge namespace):
        ``{port: {'rx_packets', 'tx_packets', 'rx_bytes', 'tx_bytes'}}``, from the bridge's
        side (rx = sent by the host)."""
        out = json.loads(_run(['ip', '-n', self.bridge_ns, '-s', '-j', 'link', 'show'])
                         .stdout)
        stats = {}
        for link in out:
            s = link.get('stats64') or link.get('stats') or {}
            stats[link['ifname']] = {'rx_packets': s['rx']['packets'],
                                     'tx_packets': s['tx']['packets'],
                                     'rx_bytes': s['rx']['bytes'],
                                     'tx_bytes': s['tx']['bytes']}
        return stats


def main(argv=None) -> int:
    """``./fly cleanup``: remove what killed runs left (namespaces, lock files)."""
    import argparse
    parser = argparse.ArgumentParser(prog='fly cleanup', description=(
        'Remove the network namespaces (with their links, nftables tables and processes) '
        'and lock files left by `./fly --hosts netns` runs that are no longer alive. Live '
        'runs are left alone.'))
    parser.parse_args(argv)
    try:
        require_root('fly cleanup')
    except NetnsError as exc:
        print(f'fly: error: {exc}')
        return 2
    removed = cleanup_stale(verbose=True)
    left = leftovers()
    print(f'fly cleanup: removed {len(removed)} namespaces; left (live runs): {left}')
    return 0
