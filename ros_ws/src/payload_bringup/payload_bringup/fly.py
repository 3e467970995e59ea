"""``./fly``: fly the paper's scenario (or any other, through parameters) and report.

Modes:

- ``graph`` (default): the simulator, the payload controller, four drone agents and a
  recorder as separate processes over DDS (loopback), in lockstep sim time; the bag is
  recorded by the recorder node.
  ``--timing realtime``: the simulator paced to the wall clock, every node on its own
  trigger, dead nodes respawned; ``--kill I@T`` kills agent I at sim time T
  (docs/realtime.md).
- ``inprocess``: the same cores composed in one Python process (no DDS), same dataflow;
  writes the same ground-truth topics to a bag, so both modes are analysed by one code path.
Subcommands (argparse; ``fly SUBCOMMAND --help``):

- ``fly analyze BAG``: metrics, figures and a markdown report of a recorded bag
  (:mod:`payload_bringup.report`; also the ``analyze`` console script, :func:`analyze_main`).
- ``fly sweep FILE``: many in-process flights from a YAML sweep file (grids, zipped lists,
  cases), on a local process pool or a Dask cluster (``--scheduler``); a CSV and Markdown
  table and figures (:mod:`payload_bringup.sweep`).
- ``fly cleanup``: remove what killed ``--hosts netns`` runs left (payload_bringup.netns).

``--hosts netns`` (graph mode, root): every host on a network stack of its own, DDS over
UDP, radio faults with nftables (``--radio-loss``, ``--radio-outage``; payload_bringup.hosts).

Exit codes: 0 success; 1 the flight failed (a node died, commands timed out, diverged);
2 bad usage or parameters; 130 interrupted (Ctrl-C; the bag is closed and readable).
``fly analyze``: 0 report written, 1 no usable ground truth (or unreadable bag), 2 usage
error (bad option, no such path). ``fly sweep``: 0 every case flew its whole duration, 1 some
stopped early (listed in the table), 2 bad sweep file or usage.
"""
from __future__ import annotations

import argparse
import datetime
import pathlib
import sys

EXIT_OK, EXIT_FLIGHT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_NO_DATA = 1     # fly analyze: no usable ground truth
ANALYZE_DESCRIPTION = ('Metrics, figures (Figs. 4-10) and a markdown report of a flight bag '
                       '(rosbag2 MCAP of the graph contract, also truncated ones).')


def default_params_file() -> pathlib.Path:
    """The installed (or source) ``payload_transport.yaml``."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = pathlib.Path(get_package_share_directory('payload_bringup'), 'config',
                            'payload_transport.yaml')
        if path.is_file():
            return path
    except (ImportError, LookupError, ValueError):
        pass
    return pathlib.Path(__file__).resolve().parents[1] / 'config' / 'payload_transport.yaml'


def project_root() -> pathlib.Path:
    import os
    return pathlib.Path(os.environ.get('PAYLOAD_ROOT', pathlib.Path.cwd()))


def _parse_set(items) -> dict:
    out = {}
    for item in items or ():
        name, sep, text = item.partition('=')
        if not sep:
            raise ValueError(f'--set expects NAME=VALUE, got {item!r}')
        import yaml
        out[name.strip()] = yaml.safe_load(text)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='fly',
        description='Fly four quadrotors carrying one payload (graph over DDS, or in one '
                    'process), record a rosbag2 MCAP bag and report metrics and figures. '
                    '`fly analyze BAG` reports on a recorded bag; `fly sweep FILE` flies many '
                    'in-process cases from a YAML file (locally or on a Dask cluster).',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument('--mode', choices=('graph', 'inprocess'), default='graph',
                        help='graph: one process per node over DDS; inprocess: one process')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='flight duration in sim seconds (default: duration_s of the '
                             'parameter file, 60 s)')
    parser.add_argument('--params', action='append', default=[], metavar='FILE',
                        help='ROS 2 parameter file overlaid on the default '
                             'payload_transport.yaml (repeatable; later files win)')
    parser.add_argument('--controller', choices=('paper', 'tracking', 'baseline'),
                        default=None, help='controller configuration (default: the '
                        'parameter file\'s; baseline: the model-based scheme of refs [8], [9])')
    parser.add_argument('--seed', type=int, default=None, help='noise seed')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='override one parameter, e.g. --set payload.mass=7.0')
    parser.add_argument('--bag', default=None, metavar='DIR',
                        help='rosbag2 output folder (must not exist; default: a new folder '
                             'under bags/)')
    parser.add_argument('--timing', choices=('lockstep', 'realtime'), default=None,
                        help='lockstep: deterministic sim time, every node waits for its '
                             'inputs; realtime: the simulator paced to the wall clock, every '
                             'node on its own trigger (docs/realtime.md; default: the '
                             'parameter file\'s timing, lockstep)')
    parser.add_argument('--kill', action='append', default=[], metavar='I@T',
                        help='test aid: SIGKILL agent I (1..4) at sim time T [s] '
                             '(repeatable); in real time it is respawned and joins mid-flight')
    parser.add_argument('--respawn', type=int, default=None, metavar='N',
                        help='real time: restart dead nodes at most N times in all '
                             '(default 3)')
    parser.add_argument('--no-figures', action='store_true',
                        help='skip the figures (PNGs, flight.gif)')
    parser.add_argument('--quiet', action='store_true',
                        help='no progress bar (it is shown only when stderr is a terminal)')
    parser.add_argument('--hosts', choices=('single', 'netns'), default='single',
                        help='netns: world, payload and each drone on a network namespace of '
                             'its own, joined by a bridge (root; graph mode)')
    parser.add_argument('--radio-loss', default=None, metavar='P',
                        help='drop this fraction (0..0.5) of the radio packets (payload <-> '
                             'each drone; --hosts netns)')
    parser.add_argument('--radio-outage', action='append', default=[], metavar='[I:]T:D',
                        help='drone I\'s radio link (every link without I) out from sim time '
                             'T for D seconds (repeatable; --hosts netns)')
    sub = parser.add_subparsers(dest='command', metavar='{analyze,sweep,cleanup}',
                                title='subcommands (without one, fly flies)')
    add_analyze_arguments(sub.add_parser(
        'analyze', help='metrics, figures and a report of a recorded bag',
        description=ANALYZE_DESCRIPTION))
    from payload_bringup import sweep
    sweep.add_arguments(sub.add_parser(
        'sweep', help='many in-process flights from a YAML sweep file, a table and figures',
        description=sweep.DESCRIPTION, formatter_class=argparse.ArgumentDefaultsHelpFormatter))
    sub.add_parser('cleanup', help='remove what killed --hosts netns runs left (root)',
                   description='Remove the network namespaces, nftables tables and lock files '
                   'left by `fly --hosts netns` runs that are no longer alive.')
    return parser


def add_analyze_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``fly analyze`` (and of the ``analyze`` script)."""
    parser.add_argument('bag', help='rosbag2 folder (or its .mcap file)')
    parser.add_argument('--out', default=None, metavar='DIR',
                        help='output folder (default: <bag>_report beside the bag)')
    parser.add_argument('--no-figures', action='store_true',
                        help='skip the figures (PNGs, flight.gif)')
    return parser


def run_analyze(args) -> int:
    """``fly analyze``: report on ``args.bag``; return the exit code (module doc)."""
    from payload_bringup import report
    if not pathlib.Path(args.bag).exists():
        print(f'analyze: error: {args.bag}: no such file or folder', file=sys.stderr)
        return EXIT_USAGE
    m = report.report(args.bag, figures=not args.no_figures, out_dir=args.out)
    return EXIT_OK if m is not None else EXIT_NO_DATA


def analyze_main(argv=None) -> int:
    """The ``analyze`` console script: ``fly analyze`` on its own; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = add_analyze_arguments(argparse.ArgumentParser(prog='analyze',
                                                           description=ANALYZE_DESCRIPTION))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:   # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0)
    return run_analyze(args)


def run_sweep(args) -> int:
    """``fly sweep``: the cases of ``args.file`` over the default parameter file."""
    from payload_bringup import sweep
    try:
        extra = _parse_set(args.set)
    except ValueError as exc:
        print(f'fly sweep: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
    return sweep.main(args, [default_params_file()], extra,
                      lambda name: project_root() / 'out' / f'sweep_{name}_{stamp}')


def make_hosts(args):
    """A :class:`payload_bringup.hosts.HostsRun` for ``--hosts netns`` (None otherwise)."""
    if args.hosts != 'netns':
        if args.radio_loss is not None or args.radio_outage:
            raise ValueError('--radio-loss and --radio-outage need --hosts netns')
        return None
    if args.mode != 'graph':
        raise ValueError('--hosts netns needs --mode graph')
    from payload_bringup import faults, hosts, netns
    loss = faults.check_loss(args.radio_loss if args.radio_loss is not None else 0.0)
    outages = [faults.parse_outage(o, netns.N_DRONES) for o in args.radio_outage]
    netns.require_root()
    return hosts.HostsRun(loss, outages)


def supervision(args, flat: dict, hosts) -> tuple:
    """``(kills, max respawns)`` of ``--kill`` / ``--respawn`` (payload_bringup.supervise)."""
    from payload_bringup import supervise
    kills = [supervise.parse_kill(k) for k in args.kill]
    respawns = supervise.DEFAULT_RESPAWNS if args.respawn is None else args.respawn
    if respawns < 0:
        raise ValueError(f'--respawn must be >= 0, got {respawns}')
    if args.mode == 'inprocess' and (flat['timing'] != 'lockstep' or kills):
        raise ValueError('--mode inprocess is lockstep only (no --timing realtime, no --kill)')
    if hosts is not None and kills:
        raise ValueError('--kill is for one host (not --hosts netns)')
    return kills, respawns


def resolve_params(args) -> dict:
    from payload_common import params
    overrides = _parse_set(args.set)
    if args.duration is not None:
        overrides['duration_s'] = args.duration
    if args.controller is not None:
        overrides['controller'] = args.controller
    if args.seed is not None:
        overrides['seed'] = args.seed
    if args.timing is not None:
        overrides['timing'] = args.timing
    files = [default_params_file(), *args.params]
    return params.load_files(files, overrides), files, overrides


def default_bag_path(mode: str) -> pathlib.Path:
    stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
    return project_root() / 'bags' / f'{mode}_{stamp}'


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == 'analyze':
        return run_analyze(args)
    if args.command == 'sweep':
        return run_sweep(args)
    if args.command == 'cleanup':
        from payload_bringup import netns
        return netns.main([])
    try:
        flat, files, overrides = resolve_params(args)
        hosts = make_hosts(args)
        kills, respawns = supervision(args, flat, hosts)
        if args.mode != 'inprocess':
            from payload_bringup import graph
            graph.pick_domain_id()   # a bad ROS_DOMAIN_ID is a usage error, before set-up
    except (ValueError, RuntimeError) as exc:
        print(f'fly: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    bag = pathlib.Path(args.bag) if args.bag else default_bag_path(args.mode)
    if bag.exists():
        print(f'fly: error: bag folder {bag} exists already', file=sys.stderr)
        return EXIT_USAGE
    bag.parent.mkdir(parents=True, exist_ok=True)
    if args.mode == 'inprocess':
        from payload_bringup import inprocess
        return inprocess.fly(flat, bag, progress=not args.quiet, report=True,
                             figures=not args.no_figures)
    if hosts is None:
        from payload_bringup import graph
        from payload_bringup.processes import fork_allowed
        code = graph.fly(flat, files, overrides, bag, progress=not args.quiet, kills=kills,
                         max_respawns=respawns, fork_nodes=fork_allowed())
    else:
        from payload_bringup import hosts as hosts_mod
        code = hosts_mod.fly(hosts, flat, files, overrides, bag, progress=not args.quiet)
    if bag.exists() and code in (EXIT_OK, EXIT_FLIGHT_FAILED, EXIT_INTERRUPTED):
        from payload_bringup import report
        report.report(bag, figures=not args.no_figures)
    return code


if __name__ == '__main__':
    sys.exit(main())
