"""Separate hosts (network namespaces, nftables radio faults) as root: topology and
addressing, clean-up (end, Ctrl-C, SIGKILL of ./fly), radio-only faults shown with counters,
no packet on a real interface, and short lockstep flights across hosts (clean, lossy with
RELIABLE QoS, an outage).

CI runs as root (.ci/run installs nftables); elsewhere these tests skip and say why.
"""
import ipaddress
import json
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest
import yaml

from payload_bringup import faults, hosts, netns

pytestmark = [
    pytest.mark.skipif(os.geteuid() != 0, reason='needs root: network namespaces, veth '
                       'links and nftables (CI runs as root)'),
    pytest.mark.skipif(shutil.which('ip') is None, reason='needs iproute2 (ip)'),
]
needs_nft = pytest.mark.skipif(shutil.which('nft') is None, reason='needs nftables (nft): '
                               'tools/install_nftables.sh, or .ci/run as root')
BENCH = ipaddress.ip_network('198.18.0.0/15')
ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def nothing_left_behind():
    """Every test leaves no namespace, link, lock file or process of its own behind."""
    before = netns.leftovers()
    yield
    after = netns.leftovers()
    assert after == before, f'left behind: {after}'


def _root_links() -> dict:
    out = json.loads(subprocess.run(['ip', '-j', '-s', 'link', 'show'], capture_output=True,
                                    text=True, check=True).stdout)
    return {link['ifname']: link for link in out}


def _ns_links(ns: str) -> list:
    return json.loads(subprocess.run(['ip', '-n', ns, '-j', 'addr', 'show'],
                                     capture_output=True, text=True, check=True).stdout)


def test_topology_and_addressing():
    root_before = set(_root_links())
    with netns.Topology(private_shm=False) as topo:
        assert set(_root_links()) == root_before        # nothing made in the root namespace
        names = netns.list_netns()
        assert set(topo.namespaces) <= set(names)
        for host in netns.HOSTS:
            links = {link['ifname']: link for link in _ns_links(topo.ns(host))}
            assert set(links) == {'lo', netns.HOST_IFACE}, host
            pl0 = links[netns.HOST_IFACE]
            assert pl0['address'] == netns.host_mac(host)
            v4 = [a for a in pl0['addr_info'] if a['family'] == 'inet']
            assert [(a['local'], a['prefixlen']) for a in v4] == [(netns.host_address(host), 24)]
            assert ipaddress.ip_address(v4[0]['local']) in BENCH
            assert not [a for a in pl0['addr_info'] if a['family'] == 'inet6']  # IPv6 off
            routes = topo.run_in(host, ['ip', 'route', 'show']).stdout
            assert 'default' not in routes
            assert sorted(r.split()[0] for r in routes.splitlines()) == \
                ['198.18.0.0/24', '224.0.0.0/4']
            neigh = topo.run_in(host, ['ip', 'neigh', 'show']).stdout
            for other in netns.HOSTS:
                if other != host:
                    assert f'{netns.host_address(other)} dev pl0 lladdr ' \
                           f'{netns.host_mac(other)} PERMANENT' in neigh
        br = json.loads(topo.run_in('bridge', ['ip', '-j', '-d', 'link', 'show']).stdout)
        ports = {link['ifname']: link for link in br}
        assert set(ports) == {'lo', netns.BRIDGE, *(netns.bridge_port(h) for h in netns.HOSTS)}
        for host in netns.HOSTS:
            port = ports[netns.bridge_port(host)]
            assert port['master'] == netns.BRIDGE
            assert port['linkinfo']['info_kind'] == 'veth'
            # The peer of every bridge port is in a namespace of this run (link-netns id).
            assert 'link_netnsid' in port
        # Two hosts talk; a real address is unreachable (no default route).
        probe = ('import socket,sys; s=socket.socket(socket.AF_INET, socket.SOCK_DGRAM); '
                 's.connect((sys.argv[1], 9)); print("ok")')
        assert topo.run_in('world', [sys.executable, '-c', probe, '198.18.0.14']).returncode == 0
        bad = topo.run_in('world', [sys.executable, '-c', probe, '192.0.2.1'], check=False)
        assert bad.returncode != 0 and 'unreachable' in bad.stderr
    assert not set(topo.namespaces) & set(netns.list_netns())


def test_two_topologies_never_collide():
    with netns.Topology() as a, netns.Topology() as b:
        assert a.run_id != b.run_id
        assert not set(a.namespaces) & set(b.namespaces)
        # A stale-run sweep leaves live runs alone.
        assert netns.cleanup_stale() == []
        assert set(a.namespaces) | set(b.namespaces) <= set(netns.list_netns())


def test_close_ends_processes_inside_and_removes_everything():
    topo = netns.Topology().create()
    proc = subprocess.Popen(topo.wrap('drone_2', ['sleep', '300']))
    try:
        time.sleep(0.5)
        assert proc.poll() is None
        assert proc.pid in netns.netns_pids(topo.ns('drone_2'))
        # The process has a /dev/shm of its own (private tmpfs), not the machine's.
        mounts = pathlib.Path(f'/proc/{proc.pid}/mountinfo').read_text().splitlines()
        shm = [m for m in mounts if m.split()[4] == '/dev/shm']
        assert shm and 'payload_shm' in shm[-1]
    finally:
        topo.close()
    assert proc.wait(5) != 0
    assert netns.leftovers(topo.run_id) == {'namespaces': [], 'links': [], 'locks': []}


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie that nobody reaped yet counts as ended)."""
    try:
        return pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0] \
            != 'Z'
    except (OSError, IndexError):
        return False


_KILLED_RUN = r'''
import subprocess, sys, time
from payload_bringup import hosts
run = hosts.HostsRun(loss=0.2).create()
p = subprocess.Popen(run.wrap('payload_controller', ['sleep', '300']))
print(run.topology.run_id, p.pid, flush=True)
time.sleep(300)
'''


@needs_nft
def test_sigkilled_run_is_cleaned_by_the_next_one():
    """SIGKILL of the process that owns a run: its processes die with it (pdeathsig); the
    namespaces stay until ``./fly cleanup`` (or the next run) removes them."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    owner = subprocess.Popen([sys.executable, '-c', _KILLED_RUN], stdout=subprocess.PIPE,
                             text=True, env=env)
    try:
        run_id, child = owner.stdout.readline().split()
        # Kill the owner once the child runs its command (the wrapper has set its
        # parent-death signal by then; before that, only the clean-up would end it).
        deadline = time.monotonic() + 10
        while pathlib.Path(f'/proc/{child}/comm').read_text().strip() != 'sleep':
            assert time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        owner.kill()
        owner.wait()
    deadline = time.monotonic() + 5
    while _alive(int(child)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(int(child)), 'child survived its owner'
    left = netns.leftovers(run_id)
    assert len(left['namespaces']) == 7 and left['locks'] == [f'{run_id}.lock']
    out = subprocess.run([str(ROOT / 'fly'), 'cleanup'], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert f'removed leftovers of run {run_id}' in out.stdout
    assert netns.leftovers(run_id) == {'namespaces': [], 'links': [], 'locks': []}


_SENDER = r'''
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
for k in range(int(sys.argv[3])):
    s.sendto(b'x' * 64, (sys.argv[1], int(sys.argv[2])))
    if k % 50 == 49:
        time.sleep(0.002)
'''
_RECEIVER = r'''
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
try:    # a queue for every datagram of a burst even while this process waits for a core
    s.setsockopt(socket.SOL_SOCKET, 33, 8 << 20)    # SO_RCVBUFFORCE (root)
except OSError:
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
s.bind(('0.0.0.0', int(sys.argv[1])))
print('bound', flush=True)
s.settimeout(1.5)
n = {}
try:
    while True:
        _, (src, _) = s.recvfrom(2048)
        n[src] = n.get(src, 0) + 1
except socket.timeout:
    pass
print(repr(n), flush=True)
'''


def _udp_exchange(run, n: int) -> dict:
    """world and payload each send ``n`` datagrams to drone_1: what drone_1 received.

    The senders start once the receiver says it is bound (a datagram that arrives before
    the bind is dropped by drone_1's host, not by the network: under load, a fixed 0.5 s
    did not cover the receiver's start, docs/test_flakes.md cause 5), and the receiver's
    queue holds a whole burst."""
    topo = run.topology
    recv = subprocess.Popen([*topo.exec_argv('drone_1'), sys.executable, '-c', _RECEIVER,
                             '5555'], stdout=subprocess.PIPE, text=True)
    try:
        assert recv.stdout.readline().strip() == 'bound', 'receiver did not start'
        for src in ('world', 'payload'):
            topo.run_in(src, [sys.executable, '-c', _SENDER, netns.host_address('drone_1'),
                              '5555', str(n)])
        out, _ = recv.communicate(timeout=30)
    finally:
        if recv.poll() is None:
            recv.kill()
            recv.wait()
    got = eval(out)  # noqa: S307 - a dict literal printed by our own receiver
    return {h: got.get(netns.host_address(h), 0) for h in ('world', 'payload')}


@needs_nft
def test_faults_touch_the_radio_only_shown_by_counters():
    """30 % radio loss, then an outage of drone 1's radio: drone 1 gets every datagram of
    its wiring (world) and only the undropped ones of its radio (payload); the nftables
    counters of the radio account for every missing one, the wiring's see no drop, and the
    hosts' own accounting agrees end to end."""
    n = 2000
    with hosts.HostsRun(loss=0.3) as run:
        got = _udp_exchange(run, n)
        c = run.fault_counters()
        assert got['world'] == n                                  # wiring: nothing lost
        assert c['wiring_1_packets'] == n
        assert c['radio_1_down_packets'] == n
        lost = c['radio_1_down_loss_drops']
        assert got['payload'] == n - lost
        # Binomial(2000, 0.3): mean 600, sd 20.5; +-5 sd.
        assert 600 - 103 < lost < 600 + 103
        assert c['radio_1_down_outage_drops'] == 0
        assert sum(c[f'radio_{i}_{d}_packets'] for i in (2, 3, 4) for d in ('down', 'up')) == 0
        acct = run.host_counters()
        assert acct['world']['tx_to_drone_1'] == acct['drone_1']['rx_from_world'] == n
        assert acct['payload']['tx_to_drone_1'] == n
        assert acct['drone_1']['rx_from_payload'] == n - lost
        # Outage of drone 1's radio: everything from payload is dropped, wiring untouched.
        run.topology.run_in('bridge', ['nft', faults.outage_command(1, True)])
        got = _udp_exchange(run, 500)
        c2 = run.fault_counters()
        assert got == {'world': 500, 'payload': 0}
        assert c2['radio_1_down_outage_drops'] == 500
        assert c2['wiring_1_packets'] == n + 500
        run.topology.run_in('bridge', ['nft', faults.outage_command(1, False)])
        got = _udp_exchange(run, 200)
        assert got['world'] == 200 and 100 < got['payload'] < 200


class _RealInterfaceSniffer:
    """Counts frames with a 198.18.0.0/15 IPv4 address on the machine's real interfaces
    (an AF_PACKET socket in the root namespace: reads only, changes nothing)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
        self.sock.settimeout(0.2)
        self.frames = 0
        self.bench_frames = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            if addr[0] == 'lo':
                continue
            self.frames += 1
            if len(data) >= 34 and data[12:14] == b'\x08\x00':
                src = ipaddress.ip_address(data[26:30])
                dst = ipaddress.ip_address(data[30:34])
                if src in BENCH or dst in BENCH:
                    self.bench_frames += 1

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.sock.close()


def _fly(tmp_path, *args, timeout_s=240):
    bag = tmp_path / 'bag'
    proc = subprocess.run([str(ROOT / 'fly'), '--hosts', 'netns', '--no-figures', '--quiet',
                           '--bag', str(bag), *args], capture_output=True, text=True,
                          timeout=timeout_s)
    return proc, bag


def _radio(bag) -> dict:
    return json.loads((pathlib.Path(str(bag) + '_run') / 'radio.json').read_text())


@needs_nft
@pytest.mark.graph
def test_lockstep_flight_across_hosts_sends_nothing_through_a_real_interface(tmp_path):
    real = [n for n, link in _root_links().items() if n != 'lo']
    before = {n: _root_links()[n]['stats64'] for n in real}
    sniffer = _RealInterfaceSniffer()
    try:
        proc, bag = _fly(tmp_path, '--duration', '2')
    finally:
        sniffer.stop()
    after = {n: _root_links()[n]['stats64'] for n in real}
    assert proc.returncode == 0, proc.stdout + proc.stderr
    radio = _radio(bag)
    bridge_pkts = sum(p['rx_packets'] for n, p in radio['bridge_ports'].items()
                      if n.startswith('p-'))
    real_pkts = sum(after[n]['tx']['packets'] - before[n]['tx']['packets'] +
                    after[n]['rx']['packets'] - before[n]['rx']['packets'] for n in real)
    assert bridge_pkts > 10_000
    assert sniffer.bench_frames == 0, f'{sniffer.bench_frames} frames of 198.18/15 outside'
    # Had the run's packets gone out, the real interfaces would have carried at least as
    # many as the bridge; the machine's own, unrelated traffic goes on meanwhile.
    assert real_pkts < bridge_pkts, (real_pkts, bridge_pkts)
    for i in range(1, 5):
        link = radio['links'][f'drone_{i}']
        assert link['radio_down']['packets'] > 400 and link['radio_up']['packets'] > 100
        assert link['wiring']['packets'] > 1000
        assert link['radio_down']['delivered'] == link['radio_down']['packets']
        # End to end: the drone received every unicast packet the payload and world sent.
        acct = radio['host_counters']
        assert acct['payload'][f'tx_to_drone_{i}'] == acct[f'drone_{i}']['rx_from_payload']
        assert acct['world'][f'tx_to_drone_{i}'] == acct[f'drone_{i}']['rx_from_world']
    report = (pathlib.Path(str(bag) + '_report') / 'report.md').read_text()
    assert '## Radio (separate hosts)' in report


@needs_nft
@pytest.mark.graph
def test_lossy_lockstep_flight_with_reliable_qos_flies_to_the_end(tmp_path):
    """10 % radio loss in lockstep: RELIABLE QoS repairs every loss (slower); the wiring
    loses nothing and the radio's drops are counted."""
    proc, bag = _fly(tmp_path, '--duration', '2', '--radio-loss', '0.1')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    radio = _radio(bag)
    acct = radio['host_counters']
    for i in range(1, 5):
        down = radio['links'][f'drone_{i}']['radio_down']
        frac = down['loss_drops'] / down['packets']
        assert 0.05 < frac < 0.15, (i, down)
        assert acct['world'][f'tx_to_drone_{i}'] == acct[f'drone_{i}']['rx_from_world']
        sent = acct['payload'][f'tx_to_drone_{i}']
        assert acct[f'drone_{i}']['rx_from_payload'] < sent
    summary = yaml.safe_load((pathlib.Path(str(bag) + '_run') / 'summary.yaml').read_text())
    assert summary['steps'] == 400


@needs_nft
@pytest.mark.graph
def test_outage_of_all_radio_links_is_applied_and_the_flight_goes_on(tmp_path):
    """All radio links out from sim 1 s for 0.5 s: applied at the first /clock >= 1 s, the
    lockstep stalls for 0.5 s of wall time, then the flight goes on to the end."""
    proc, bag = _fly(tmp_path, '--duration', '2.5', '--radio-outage', '1:0.5')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    radio = _radio(bag)
    assert [a['drone'] for a in radio['applied']] == [1, 2, 3, 4]
    for a in radio['applied']:
        assert 1.0 <= a['start_sim_s'] <= 1.05 + 1e-9
        assert 0.5 <= a['wall_s'] <= 0.8   # D of wall time (sim time stalls), + a poll
    # The lockstep runs until a set-point is missing, then only the writers with unacked
    # samples send (heartbeats, repairs every 50 ms): at least one link shows the outage's
    # drops, not necessarily all four (measured: 10 drops on drone 1's link only, once).
    links = [radio['links'][f'drone_{i}'] for i in range(1, 5)]
    assert sum(k[f'radio_{d}']['outage_drops'] for k in links for d in ('down', 'up')) > 0
    assert all(k[f'radio_{d}']['loss_drops'] == 0 for k in links for d in ('down', 'up'))
    summary = yaml.safe_load((pathlib.Path(str(bag) + '_run') / 'summary.yaml').read_text())
    assert summary['steps'] == 500


@needs_nft
@pytest.mark.graph
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGKILL])
def test_interrupted_fly_leaves_nothing_behind(tmp_path, sig):
    """Ctrl-C on ./fly: it removes everything itself, exit 130. SIGKILL: its node processes
    die with it; ``./fly cleanup`` removes the namespaces."""
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([str(ROOT / 'fly'), '--hosts', 'netns', '--duration', '60',
                             '--no-figures', '--quiet', '--bag', str(bag)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        pids_file = pathlib.Path(str(bag) + '_run') / 'pids.yaml'
        deadline = time.monotonic() + 120
        while not (pids_file.exists() and bag.exists()):
            assert time.monotonic() < deadline and proc.poll() is None, 'no flight started'
            time.sleep(0.2)
        pids = yaml.safe_load(pids_file.read_text())
        time.sleep(3)
        os.kill(proc.pid, sig)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in pids.values()):
        assert time.monotonic() < deadline, f'processes survived: {pids}'
        time.sleep(0.1)
    if sig == signal.SIGINT:
        assert proc.returncode == 130, out
    else:
        assert netns.leftovers()['namespaces'], 'a SIGKILLed run cannot clean up itself'
        done = subprocess.run([str(ROOT / 'fly'), 'cleanup'], capture_output=True, text=True,
                              timeout=120)
        assert done.returncode == 0, done.stdout + done.stderr
