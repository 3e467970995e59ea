"""The parameter schema, the generated YAML file and the checks on bad values."""
import pathlib

import pytest

from payload_common import params

YAML = pathlib.Path(__file__).resolve().parents[2] / 'payload_bringup' / 'config' / \
    'payload_transport.yaml'


def test_committed_yaml_is_the_generated_one():
    assert YAML.read_text() == params.schema_yaml(), 'run tools/gen_params_yaml.py'


def test_yaml_loads_to_the_defaults():
    assert params.load_files([YAML]) == params.defaults()


def test_overlay_and_override_order(tmp_path):
    extra = tmp_path / 'extra.yaml'
    extra.write_text('/**:\n  ros__parameters:\n    payload:\n      mass: 7.0\n    seed: 3\n')
    flat = params.load_files([YAML, extra], {'seed': 4})
    assert flat['payload.mass'] == 7.0 and flat['seed'] == 4


@pytest.mark.parametrize('name,value,match', [
    ('payload.mass', -1.0, r"'payload.mass' = -1.0 is out of its allowed range \[1e-06, inf\]"),
    ('payload.mass', float('nan'), 'must be finite'),
    ('drones.mass', [1.0, 1.0, 1.0], 'must have 4 elements'),
    ('sim.substeps', 2.5, "'sim.substeps' must be int"),
    ('controller', 'fast', 'must be one of'),
    ('no.such.param', 1.0, 'unknown parameter'),
])
def test_bad_values_name_the_parameter_and_range(name, value, match):
    with pytest.raises(ValueError, match=match):
        params.resolve({name: value})


def test_agents_never_read_drone_mass_or_inertia():
    names = {s.name for s in params.specs_for(params.AGENT)}
    assert not any(n.startswith('drones.') for n in names)
    assert 'payload.mass' not in names
    ctrl = {s.name for s in params.specs_for(params.CTRL)}
    assert not any(n.startswith('drones.') for n in ctrl)


def test_gains_view_selects_the_controller():
    flat = params.defaults()
    flat['controller'] = 'paper'
    view = params.gains_view(flat)
    assert view['vel_ff_gain'] == 0.0 and view['amfc2.beta2'] == 1e-3
    flat['controller'] = 'tracking'
    assert params.gains_view(flat)['vel_ff_gain'] == 1.0


def test_only_the_baseline_agent_can_read_an_assumed_drone_mass_or_inertia():
    """The paper's claim: ``paper`` and ``tracking`` need no drone mass or inertia. The
    baseline's own model (``gains.baseline.assumed_*``) reaches an agent only through
    ``gains_view`` with ``controller: baseline`` (how every core reads its gains)."""
    assumed = {'gains.baseline.assumed_drone_mass', 'gains.baseline.assumed_drone_inertia_diag'}
    agent = {s.name for s in params.specs_for(params.AGENT)}
    assert assumed <= agent
    assert not assumed & {s.name for s in params.specs_for(params.CTRL)}
    assert not assumed & {s.name for s in params.specs_for(params.SIM)}
    for ctrl in ('paper', 'tracking'):
        view = params.gains_view(params.resolve({'controller': ctrl}, params.AGENT))
        names = ' '.join(view)
        assert 'mass' not in names and 'inertia' not in names, ctrl
    view = params.gains_view(params.resolve({'controller': 'baseline'}, params.AGENT))
    assert view['assumed_drone_mass'] == params.DRONE_MASS_NOMINAL
    assert view['assumed_drone_inertia_diag'] == params.DRONE_INERTIA_NOMINAL
    # the simulator's truth and the baseline's default model are the same nominal drones
    assert params.SCHEMA['drones.mass'].default == params.DRONE_MASS_NOMINAL
    assert params.SCHEMA['drones.inertia_diag'].default == params.DRONE_INERTIA_NOMINAL
