"""Separate hosts without root: addressing, fault options, the outage schedule, the nft
ruleset text and the counter report (payload_bringup.netns / faults / fly)."""
import ipaddress
import json

import pytest

from payload_bringup import faults, fly, netns


def test_addresses_macs_ports_are_unique_and_in_the_benchmark_block():
    block = ipaddress.ip_network('198.18.0.0/15')
    addrs = [ipaddress.ip_address(netns.host_address(h)) for h in netns.HOSTS]
    assert len(set(addrs)) == len(netns.HOSTS) == 6
    assert all(a in block for a in addrs)
    assert len({netns.host_mac(h) for h in netns.HOSTS}) == 6
    # Locally administered unicast MACs (second-lowest bit of the first octet set, lowest 0).
    assert all(int(netns.host_mac(h)[:2], 16) & 0b11 == 0b10 for h in netns.HOSTS)
    ports = [netns.bridge_port(h) for h in netns.HOSTS]
    assert len(set(ports)) == 6 and all(len(p) <= 15 for p in ports)
    assert netns.host_address('drone_3') == '198.18.0.13'
    with pytest.raises(ValueError):
        netns.host_address('drone_x')


def test_every_graph_process_has_a_host_and_the_roles_are_apart():
    assert netns.host_of('payload_sim') == netns.host_of('recorder') == 'world'
    assert netns.host_of('payload_controller') == 'payload'
    assert [netns.host_of(f'drone_{i}') for i in range(1, 5)] == \
        [f'drone_{i}' for i in range(1, 5)]
    with pytest.raises(ValueError, match='no host'):
        netns.host_of('mystery')


def test_run_names_carry_the_prefix_and_never_repeat():
    ids = {netns.new_run_id() for _ in range(200)}
    assert len(ids) == 200
    for rid in ids:
        topo = netns.Topology(rid)
        assert all(netns.RUN_ID_RE.match(n).group(1) == rid for n in topo.namespaces)
    with pytest.raises(ValueError, match='run id'):
        netns.Topology('nope')


def test_wrap_runs_the_command_in_its_hosts_namespace_with_private_shm():
    topo = netns.Topology('pl0123abcd')
    argv = topo.wrap('drone_2', ['/bin/agent', '--ros-args'])
    assert argv[:4] == ['ip', 'netns', 'exec', 'pl0123abcd-drone_2']
    assert argv[4:6] == ['sh', '-c'] and 'mount -t tmpfs' in argv[6] and '/dev/shm' in argv[6]
    assert argv[-2:] == ['/bin/agent', '--ros-args']
    env = topo.node_env({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'].endswith('tools/fastdds_netns.xml')


def test_fastdds_profile_is_udp_only():
    text = netns.profile_path().read_text()
    assert '<useBuiltinTransports>false</useBuiltinTransports>' in text
    assert '<type>UDPv4</type>' in text and 'SHM' not in text.split('-->', 1)[1]


@pytest.mark.parametrize('text, expected', [
    ('20:0.5', faults.Outage(None, 20.0, 0.5)),
    ('3:20:2', faults.Outage(3, 20.0, 2.0)),
    ('0:1', faults.Outage(None, 0.0, 1.0)),
])
def test_parse_outage(text, expected):
    assert faults.parse_outage(text) == expected


@pytest.mark.parametrize('text, match', [
    ('20', r'\[I:\]T:D'), ('1:2:3:4', r'\[I:\]T:D'), ('5:20:1', 'drone index'),
    ('0:20:1', 'drone index'), ('x:1', 'must be a number'), ('-1:1', 'start'), ('1:0', 'duration'),
    ('1:nan', 'duration'),
])
def test_parse_outage_rejects(text, match):
    with pytest.raises(ValueError, match=match):
        faults.parse_outage(text)


def test_check_loss_range():
    assert faults.check_loss('0.2') == 0.2
    assert faults.check_loss(0) == 0.0 and faults.check_loss(0.5) == 0.5
    for bad in (-0.01, 0.51, 'nan', 'x', float('inf')):
        with pytest.raises(ValueError, match='radio-loss'):
            faults.check_loss(bad)


def test_outage_follows_sim_time_and_ends_by_wall_time_when_sim_time_stalls():
    s = faults.OutageSchedule([faults.Outage(2, 1.0, 0.5), faults.Outage(None, 3.0, 0.2)])
    assert s.update(0.95, wall_s=10.0) == []
    assert s.update(1.0, wall_s=10.1) == [(2, True)]
    assert s.update(1.2, wall_s=10.2) == []
    assert s.update(1.5, wall_s=10.3) == [(2, False)]            # sim time T + D
    assert s.update(3.0, wall_s=11.0) == [(i, True) for i in range(1, 5)]
    assert s.update(3.05, wall_s=11.1) == []                      # lockstep: sim time stalls
    assert s.update(3.05, wall_s=11.21) == [(i, False) for i in range(1, 5)]  # D of wall
    assert s.finished()
    assert s.update(3.1, wall_s=12.0) == []                       # never again


def test_on_a_slowed_clock_the_wall_bound_scales_with_it():
    """sim.realtime_factor 0.25: D = 0.5 s of sim time takes 2 s of wall time; the wall
    bound (for lockstep stalls) must not end the outage after 0.5 s of wall time."""
    s = faults.OutageSchedule([faults.Outage(None, 20.0, 0.5)], wall_per_sim=4.0)
    assert s.update(20.0, wall_s=100.0) == [(i, True) for i in range(1, 5)]
    assert s.update(20.125, wall_s=100.5) == []                   # 0.5 s of wall: still out
    assert s.update(20.5, wall_s=102.0) == [(i, False) for i in range(1, 5)]
    stalled = faults.OutageSchedule([faults.Outage(1, 1.0, 0.5)], wall_per_sim=4.0)
    stalled.update(1.0, wall_s=0.0)
    assert stalled.update(1.0, wall_s=2.01) == [(1, False)]      # stalled: D * 4 of wall
    for bad in (0.0, -1.0, float('inf'), float('nan')):
        with pytest.raises(ValueError, match='wall_per_sim'):
            faults.OutageSchedule([], wall_per_sim=bad)


def test_overlapping_outages_merge():
    s = faults.OutageSchedule([faults.Outage(1, 1.0, 1.0), faults.Outage(None, 1.5, 1.0)])
    assert s.update(1.0, 0.0) == [(1, True)]
    assert s.update(1.5, 0.5) == [(2, True), (3, True), (4, True)]
    assert s.update(2.0, 1.0) == []            # drone 1 still out through the second one
    assert s.update(2.5, 1.5) == [(1, False), (2, False), (3, False), (4, False)]


def test_ruleset_drops_only_in_radio_chains_and_accepts_wiring_first():
    text = faults.ruleset(0.1)
    forward = text.split('chain forward {', 1)[1].split('}', 1)[0]
    assert 'drop' not in forward                        # no drop outside the radio chains
    for i in range(1, 5):
        assert (f'iifname "p-world" oifname "p-drone_{i}" counter name wiring_{i}_packets '
                'accept') in forward
        assert f'iifname "p-payload" oifname "p-drone_{i}" jump radio_{i}_down' in forward
        assert f'iifname "p-drone_{i}" oifname "p-payload" jump radio_{i}_up' in forward
        assert f'numgen random mod 1000000 < 100000 counter name radio_{i}_up_loss_drops drop' \
            in text
    assert 'numgen' not in faults.ruleset(0.0)
    assert faults.outage_command(3, True) == \
        'add element bridge payload_radio outage { "p-drone_3" }'


def test_counter_report_and_markdown():
    nft = {'nftables': [{'metainfo': {}}] + [
        {'counter': {'family': 'bridge', 'table': faults.TABLE, 'name': n, 'packets': p,
                     'bytes': 0}}
        for n, p in (('radio_1_down_packets', 100), ('radio_1_down_loss_drops', 9),
                     ('radio_1_down_outage_drops', 4), ('wiring_1_packets', 300))]}
    counters = faults.parse_counters(json.dumps(nft))
    links = faults.link_report(counters)
    assert links['drone_1']['radio_down'] == {'packets': 100, 'loss_drops': 9,
                                              'outage_drops': 4, 'delivered': 87}
    assert links['drone_1']['wiring'] == {'packets': 300}
    assert links['drone_2']['radio_up']['packets'] == 0
    md = '\n'.join(faults.report_lines({'hosts': 'netns', 'run_id': 'plx', 'loss': 0.1,
                                        'outages': [{'drone': None, 'start_s': 2.0,
                                                     'duration_s': 0.5}],
                                        'applied': [], 'links': links}))
    assert '| drone_1 radio | payload -> drone | 100 | 9 | 4 | 87 |' in md
    assert 'all 2 s + 0.5 s' in md


def test_fly_rejects_radio_options_without_hosts_and_bad_values(capsys):
    assert fly.main(['--radio-loss', '0.1', '--duration', '1']) == fly.EXIT_USAGE
    assert 'need --hosts netns' in capsys.readouterr().err
    assert fly.main(['--hosts', 'netns', '--radio-loss', '0.7']) == fly.EXIT_USAGE
    assert 'radio-loss' in capsys.readouterr().err
    assert fly.main(['--hosts', 'netns', '--radio-outage', '9:1:1']) == fly.EXIT_USAGE
    assert 'drone index' in capsys.readouterr().err
    assert fly.main(['--hosts', 'netns', '--mode', 'inprocess']) == fly.EXIT_USAGE


def test_fly_hosts_netns_needs_root(monkeypatch, capsys):
    monkeypatch.setattr(netns.os, 'geteuid', lambda: 1000)
    assert fly.main(['--hosts', 'netns', '--duration', '1']) == fly.EXIT_USAGE
    assert 'needs root' in capsys.readouterr().err
    assert netns.main([]) == 2


def test_process_group_runs_the_wrapped_command_and_keeps_the_plain_one(tmp_path):
    from payload_bringup.processes import ProcessGroup
    group = ProcessGroup(env=dict(netns.os.environ), log_dir=tmp_path)
    group.wrap = lambda name, argv: ['sh', '-c', f'echo on-{name}; exec "$@"', 'x', *argv]
    proc = group.start('drone_1', ['echo', 'hi'])
    assert proc.popen.wait(10) == 0
    assert proc.log_text().split() == ['on-drone_1', 'hi']
    assert proc.argv == ['echo', 'hi']          # a restart wraps it once again, not twice
