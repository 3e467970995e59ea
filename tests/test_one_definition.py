"""One home for each geometric quantity, checked on the syntax tree of every module.

- ``payload_common.geometry`` is the only module that builds the Assumption-1 joint table
  or the eq. (16) formation directions (a literal table of four 3-rows with negated
  entries), and the joint-offset parameters are read only to be handed to it.
- ``payload_common.so3`` is the only module that writes a cross product or a skew matrix
  (``np.cross``, a Levi-Civita ``einsum``, a function named ``*skew*`` / ``*cross*``).

Package modules and ``tools/`` are checked (tests may compute things independently).
"""
import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros_ws' / 'src'
GEOMETRY = SRC / 'payload_common' / 'payload_common' / 'geometry.py'
SO3 = SRC / 'payload_common' / 'payload_common' / 'so3.py'
JOINT_KEYS = {'payload.joint_offset_x', 'payload.joint_offset_y'}


def _modules():
    paths = [p for p in sorted(SRC.glob('*/*/*.py')) if p.parent.name == p.parents[1].name]
    paths += sorted((ROOT / 'tools').glob('*.py'))
    assert len(paths) > 30, paths
    return [(p, ast.parse(p.read_text(), str(p))) for p in paths]


def _rel(path):
    return str(path.relative_to(ROOT))


def _negated_table(node) -> bool:
    """A literal [[..3..] x4] (list or tuple) with a negated name/attribute in a row."""
    if not isinstance(node, (ast.List, ast.Tuple)) or len(node.elts) != 4:
        return False
    rows = node.elts
    if not all(isinstance(r, (ast.List, ast.Tuple)) and len(r.elts) == 3 for r in rows):
        return False
    return any(isinstance(e, ast.UnaryOp) and isinstance(e.op, ast.USub)
               and isinstance(e.operand, (ast.Name, ast.Attribute)) for r in rows for e in r.elts)


def test_joint_and_formation_tables_only_in_geometry():
    bad = []
    for path, tree in _modules():
        if path == GEOMETRY:
            continue
        bad += [f'{_rel(path)}:{n.lineno}' for n in ast.walk(tree) if _negated_table(n)]
    assert not bad, f'joint offsets / formation directions written outside geometry: {bad}'


def test_the_detector_finds_a_table():
    tree = ast.parse('rho = np.array([[d1, 0.0, 0.0], [-d1, 0.0, 0.0], [0.0, d2, 0.0], '
                     '[0.0, -d2, 0.0]])')
    assert any(_negated_table(n) for n in ast.walk(tree))
    tree = ast.parse('q = [[-h1, 0.0, c1], [h1, 0.0, c1], [0.0, -h2, c2], [0.0, h2, c2]]')
    assert any(_negated_table(n) for n in ast.walk(tree))


def _is_joint_call(call) -> bool:
    func = call.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, 'id', '')
    return name in ('joint_offset', 'joint_offsets')


def test_joint_offset_parameters_go_straight_to_geometry():
    """``flat['payload.joint_offset_x']`` only goes to geometry.joint_offset(s) (or ``d1=``)."""
    bad = []
    for path, tree in _modules():
        allowed = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and _is_joint_call(node):
                allowed.update(id(a) for a in node.args)
            if isinstance(node, ast.keyword) and node.arg in ('d1', 'd2'):
                allowed.add(id(node.value))      # a config's scalars d1, d2 (PinvConfig)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant)
                    and node.slice.value in JOINT_KEYS and id(node) not in allowed):
                bad.append(f'{_rel(path)}:{node.lineno}')
    assert not bad, f'joint offsets read without geometry.joint_offset(s): {bad}'


def _cross_or_skew(node) -> bool:
    if isinstance(node, (ast.FunctionDef, ast.Lambda)):
        name = getattr(node, 'name', '')
        return 'skew' in name.lower() or 'cross' in name.lower()
    if isinstance(node, ast.Attribute) and node.attr == 'cross':
        return isinstance(node.value, ast.Name) and node.value.id in ('np', 'numpy')
    if isinstance(node, ast.Call) and getattr(node.func, 'attr', '') == 'einsum':
        spec = node.args[0] if node.args else None
        return isinstance(spec, ast.Constant) and str(spec.value).startswith('ijk,')
    return False


# The simulator's numba kernels cannot call so3 or validate (compiled code calls compiled
# code only): their scalar cross product is held equal to so3's, and their finiteness test
# only sends a non-finite integration back to the reference step, which raises validate's
# error (payload_sim/test/test_compiled.py).
KERNELS = SRC / 'payload_sim' / 'payload_sim' / 'kernels.py'
# The same for the control laws' kernels (drone_agent/test/test_agent_compiled.py holds the
# agent kernel's cross product equal to so3's; the controller kernel's non-finite checks
# send the step back to the reference, which raises its error:
# payload_controller/test/test_control_compiled.py).
KERNEL_FILES = (KERNELS, SRC / 'drone_agent' / 'drone_agent' / 'agent_kernels.py',
                SRC / 'payload_controller' / 'payload_controller' / 'control_kernels.py')


def test_cross_products_and_skew_matrices_only_in_so3():
    bad = []
    for path, tree in _modules():
        if path == SO3 or path in KERNEL_FILES:
            continue
        bad += [f'{_rel(path)}:{n.lineno}' for n in ast.walk(tree) if _cross_or_skew(n)]
    assert not bad, f'cross product / skew matrix written outside so3: {bad}'


# Every default lives in the parameter schema (payload_common/params.py): the cores' config
# dataclasses take their whole configuration (drone_agent/payload_controller ``config.build``)
# and carry no second copy of Table I. Optional structure that the schema does not set is
# listed here with its reason.
OPTIONAL_FIELDS = {
    ('AmfcConfig', 'a_hat_max'): 'no A_hat projection unless the schema gives a bound',
    ('AgentConfig', 'backend'): 'the form of the law, not a gain: config.build sets it from '
                                'control.backend; a config made by hand flies the reference',
    ('PayloadControlConfig', 'backend'): 'as AgentConfig.backend',
}


def _config_classes():
    import dataclasses

    from drone_agent import agent_control, link_kf
    from payload_common import amfc, levant
    from payload_controller import payload_control, pinv
    from payload_sim import dynamics, sensors
    classes = [agent_control.AgentConfig, agent_control.FeedForwardConfig,
               agent_control.WeightConfig,
               link_kf.LinkKfConfig, amfc.AmfcConfig, levant.LevantConfig,
               payload_control.PayloadControlConfig, pinv.PinvConfig,
               dynamics.SystemParams, sensors.SensorConfig]
    for cls in classes:
        assert dataclasses.is_dataclass(cls), cls
    return classes


def test_core_configs_have_no_defaults():
    import dataclasses
    bad = []
    for cls in _config_classes():
        for f in dataclasses.fields(cls):
            if not f.init or (cls.__name__, f.name) in OPTIONAL_FIELDS:
                continue
            if (f.default is not dataclasses.MISSING
                    or f.default_factory is not dataclasses.MISSING):
                bad.append(f'{cls.__name__}.{f.name}')
    assert not bad, f'defaults outside the parameter schema: {bad}'


def test_no_table1_helpers_in_the_cores():
    """No builder of a configuration from built-in numbers beside config.build."""
    from payload_controller import payload_control
    assert not hasattr(payload_control, 'paper_config')
    assert not hasattr(payload_control, 'tracking_config')
    from payload_sim import dynamics
    assert not hasattr(dynamics.SystemParams, 'from_paper')


VALIDATE = SRC / 'payload_common' / 'payload_common' / 'validate.py'


def _isfinite_call(node) -> bool:
    """A call of ``math.isfinite`` / ``np.isfinite`` / ``numpy.isfinite`` (or a bare
    ``isfinite`` imported by name)."""
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    return (isinstance(f, ast.Attribute) and f.attr == 'isfinite') or \
        (isinstance(f, ast.Name) and f.id == 'isfinite')


def test_finiteness_is_checked_only_in_validate():
    """One home for checks: every finite / positive / shape check of a value goes through
    ``payload_common.validate`` (the received-message checks of ``conversions`` too)."""
    bad = []
    for path, tree in _modules():
        if path == VALIDATE or path in KERNEL_FILES:
            continue
        bad += [f'{_rel(path)}:{n.lineno}' for n in ast.walk(tree) if _isfinite_call(n)]
    assert not bad, f'finiteness checked outside payload_common.validate: {bad}'


def test_the_isfinite_detector_finds_a_check():
    tree = ast.parse('import math\nif not math.isfinite(x):\n    raise ValueError(x)\n')
    assert any(_isfinite_call(n) for n in ast.walk(tree))
    assert not any(_isfinite_call(n) for n in ast.walk(ast.parse('validate.finite("x", x)')))


def test_received_messages_use_the_same_checks():
    """conversions' BadMessage carries validate's wording (one wording everywhere)."""
    import math

    import pytest
    from payload_common import conversions as cv
    with pytest.raises(cv.BadMessage, match='thrust must be a finite float'):
        cv.finite_float(math.nan, 'thrust')
    with pytest.raises(cv.BadMessage, match='v must be finite'):
        cv.finite_array((1.0, math.inf, 0.0), 'v')
    with pytest.raises(cv.BadMessage, match='q must be a unit quaternion'):
        cv.finite_array((0.0, 0.0, 0.0, 2.0), 'q', unit_norm=True)
    assert isinstance(cv.BadMessage('x'), ValueError)
