"""The XML launch file starts what ``./fly`` starts (issue 13, item 5).

``launch`` and ``launch_ros`` are not wheels, so ``ros2 launch`` cannot run here; this test
reads ``payload_bringup/launch/payload_transport.launch.xml`` as launch_ros would (nodes,
``namespace``, ``<param from=...>`` files, ``<param name value [value-sep]>`` overrides,
``<remap>``, ``$(var ...)`` substitutions with the arguments' defaults or given values) and
compares it with the command lines that :func:`payload_bringup.graph.start_graph` builds
for ``./fly``: the same executables, namespaces, parameter files, parameters and
remappings. Where ./fly folds ``--controller``/``--duration`` into the parameter file it
writes, the launch file passes them as ``-p controller`` / ``-p duration_s``: those two are
checked against their roles (every node reads ``controller``, the simulator ``duration_s``).
"""
import pathlib
import re
import xml.etree.ElementTree as ET

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'ros_ws' / 'src' / 'payload_bringup' / 'launch' / 'payload_transport.launch.xml'
PARAMS_FILE = '/tmp/p/params.yaml'
BAG = '/tmp/p/bag'


def _subst(text: str, args: dict) -> str:
    def var(m):
        return args[m.group(1)]
    text = re.sub(r'\$\(var ([\w]+)\)', var, text)
    return re.sub(r'\$\(find-pkg-share ([\w]+)\)', r'<share of \1>', text)


def _value(text: str):
    return yaml.safe_load(text)        # launch_ros and rcl read parameter values as YAML


def parse_launch(path: pathlib.Path, given: dict) -> list:
    """``[{'package', 'executable', 'namespace', 'files', 'params', 'remaps'}]``."""
    root = ET.parse(path).getroot()
    assert root.tag == 'launch'
    args = {}
    for a in root.findall('arg'):
        name = a.get('name')
        if name in given:
            args[name] = given[name]
        else:
            assert a.get('default') is not None, f'argument {name} has no default'
            args[name] = _subst(a.get('default'), args)
    nodes = []
    for n in root.findall('node'):
        files, params = [], {}
        for p in n.findall('param'):
            if p.get('from') is not None:
                files.append(_subst(p.get('from'), args))
                continue
            text = _subst(p.get('value'), args)
            sep = p.get('value-sep')
            params[p.get('name')] = ([_value(x) for x in text.split(sep)] if sep
                                     else _value(text))
        remaps = {r.get('from'): r.get('to') for r in n.findall('remap')}
        if n.get('name'):
            remaps['__node'] = n.get('name')
        nodes.append({'package': n.get('pkg'), 'executable': n.get('exec'),
                      'namespace': n.get('namespace'), 'files': files, 'params': params,
                      'remaps': remaps})
    return nodes


def parse_ros_args(argv: list) -> dict:
    """What a ``--ros-args`` list of ./fly sets: files, -p overrides, remaps, namespace."""
    files, params, remaps, namespace = [], {}, {}, None
    assert argv[0] == '--ros-args'
    i = 1
    while i < len(argv):
        flag, arg = argv[i], argv[i + 1]
        if flag == '--params-file':
            files.append(arg)
        elif flag == '-p':
            name, _, text = arg.partition(':=')
            params[name] = _value(text)
        elif flag == '-r':
            src, _, dst = arg.partition(':=')
            if src == '__ns':
                namespace = dst
            else:
                remaps[src] = dst
        else:
            raise AssertionError(f'unexpected ROS argument {flag}')
        i += 2
    return {'files': files, 'params': params, 'remaps': remaps, 'namespace': namespace}


class _Recorder:
    """Stands in for a ProcessGroup: records what start_graph would start."""

    def __init__(self):
        self.started = []

    def start_node(self, name, package, executable, args, env=None):
        self.started.append({'package': package, 'executable': executable,
                             **parse_ros_args(list(args))})


def fly_nodes() -> list:
    from payload_bringup import graph
    group = _Recorder()
    graph.start_graph(group, pathlib.Path(PARAMS_FILE), pathlib.Path(BAG))
    return group.started


def test_launch_file_is_installed_by_setup_py():
    text = (LAUNCH.parents[1] / 'setup.py').read_text()
    assert "glob('launch/*.launch.xml')" in text


@pytest.mark.parametrize('given,extra', [
    ({'bag': BAG, 'params_file': PARAMS_FILE}, {'controller': 'tracking', 'duration_s': 60.0}),
    ({'bag': BAG, 'params_file': PARAMS_FILE, 'controller': 'paper', 'duration': '12.5'},
     {'controller': 'paper', 'duration_s': 12.5}),
])
def test_launch_file_starts_what_fly_starts(given, extra):
    from payload_common import params
    launched = parse_launch(LAUNCH, given)
    started = fly_nodes()
    key = lambda n: (n['package'], n['executable'], n['namespace'] or '')  # noqa: E731
    assert sorted(map(key, launched)) == sorted(map(key, started))
    roles = {'payload_sim': params.SIM, 'payload_controller': params.CTRL,
             'drone_agent': params.AGENT}
    by_key = {key(n): n for n in launched}
    for fly in started:
        node = by_key[key(fly)]
        assert node['files'] == fly['files'], key(fly)
        assert node['remaps'] == fly['remaps'], key(fly)
        want = dict(fly['params'])
        role = roles.get(fly['package'])
        if role is not None:       # what ./fly puts into its parameter file instead
            names = {s.name for s in params.specs_for(role)}
            want.update({k: v for k, v in extra.items() if k in names})
        assert node['params'] == want, key(fly)
    assert any(n['params'].get('duration_s') == extra['duration_s'] for n in launched)


def test_the_comparison_can_fail():
    """A launch file with one agent in the wrong namespace is told apart."""
    import tempfile
    text = LAUNCH.read_text().replace('namespace="/drone_4"', 'namespace="/drone_5"')
    with tempfile.NamedTemporaryFile('w', suffix='.xml') as f:
        f.write(text)
        f.flush()
        launched = parse_launch(pathlib.Path(f.name), {'bag': BAG})
    namespaces = {n['namespace'] for n in launched}
    assert '/drone_5' in namespaces and '/drone_4' not in namespaces
    fly_ns = {n['namespace'] for n in fly_nodes()}
    assert namespaces != fly_ns
