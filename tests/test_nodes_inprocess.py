"""Nodes constructed in this process (fresh Context, parameter_overrides): descriptors,
read-only physical constants, and bad parameters raising at construction."""
import pytest

pytestmark = pytest.mark.ros


def _node(cls, context, namespace=None, **overrides):
    from rclpy.parameter import Parameter
    extra = {} if namespace is None else {'namespace': namespace}
    return cls(context=context, parameter_overrides=[Parameter(k, value=v)
                                                     for k, v in overrides.items()], **extra)


def test_agent_declares_the_agent_role_only(rclpy_context):
    from drone_agent.drone_agent_node import DroneAgentNode
    from payload_common import params
    node = _node(DroneAgentNode, rclpy_context, namespace='drone_2', drone_index=2)
    try:
        names = set(node._parameters)
        assert {s.name for s in params.specs_for(params.AGENT)} <= names
        assert not any(n.startswith('drones.') for n in names)  # no drone mass or inertia
        desc = node.describe_parameter('link.length')
        assert desc.read_only and 'length l' in desc.description
        k_q = node.describe_parameter('gains.tracking.k_q')
        assert k_q.floating_point_range[0].from_value == 0.0
    finally:
        node.destroy_node()


def test_read_only_constant_cannot_be_changed_at_run_time(rclpy_context):
    from payload_sim.sim_node import PayloadSimNode
    from rclpy.parameter import Parameter
    node = _node(PayloadSimNode, rclpy_context)
    try:
        result = node.set_parameters([Parameter('payload.mass', value=9.0)])[0]
        assert not result.successful
        assert node.get_parameter('payload.mass').value == 5.0
    finally:
        node.destroy_node()


@pytest.mark.parametrize('overrides,match', [
    ({'gains.paper.amfc3.q': [1.0, -1.0, 1.0]}, "'gains.paper.amfc3.q'"),
    ({'link.length': 0.0}, "'link.length'"),
    ({'drone_index': 0}, 'drone_index'),
])
def test_bad_parameters_raise_at_construction(rclpy_context, overrides, match):
    from drone_agent.drone_agent_node import DroneAgentNode
    from payload_common.ros.ros_params import ParameterError
    with pytest.raises(ParameterError, match=match):
        _node(DroneAgentNode, rclpy_context, **overrides)


@pytest.mark.parametrize('cli,name,value', [
    (['-p', 'duration_s:=20'], 'duration_s', 20.0),
    (['-p', 'payload.inertia_diag:=[1, 2, 3]'], 'payload.inertia_diag', [1.0, 2.0, 3.0]),
])
def test_integer_override_of_a_float_parameter_becomes_a_double(
        ros_domain_id, monkeypatch, cli, name, value):
    """The command line as a node process sees it (sys.argv and rclpy.init's args), with
    and without a parameter file: the value is declared as DOUBLE (DOUBLE_ARRAY)."""
    import sys
    import rclpy
    from payload_bringup.fly import default_params_file
    from payload_sim.sim_node import PayloadSimNode
    from rclpy.parameter import Parameter
    for files in ([], ['--params-file', str(default_params_file())]):
        argv = ['payload_sim_node', '--ros-args', *files, *cli]
        monkeypatch.setattr(sys, 'argv', argv)
        context = rclpy.context.Context()
        rclpy.init(args=argv, context=context, domain_id=ros_domain_id)
        try:
            node = PayloadSimNode(context=context)
            param = node.get_parameter(name)
            kind = Parameter.Type.DOUBLE if isinstance(value, float) else \
                Parameter.Type.DOUBLE_ARRAY
            assert param.type_ == kind
            got = list(param.value) if isinstance(value, list) else param.value
            assert got == value
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)


def test_a_float_for_an_integer_parameter_stays_a_type_error(ros_domain_id, monkeypatch):
    import sys
    import rclpy
    from payload_common.ros.ros_params import ParameterError
    from payload_sim.sim_node import PayloadSimNode
    argv = ['payload_sim_node', '--ros-args', '-p', 'seed:=1.5']
    monkeypatch.setattr(sys, 'argv', argv)
    context = rclpy.context.Context()
    rclpy.init(args=argv, context=context, domain_id=ros_domain_id)
    try:
        with pytest.raises(ParameterError, match="'seed'.*allowed range"):
            PayloadSimNode(context=context)
    finally:
        rclpy.try_shutdown(context=context)


def test_command_line_overrides_parse_like_rcl():
    from payload_common.ros.ros_params import command_line_overrides
    argv = ['node', 'x:=1', '--ros-args', '--params-file', 'f.yaml', '-p', 'a:=20',
            '--param', 'b:=abc', '-r', '__ns:=/d', '-p', 'c:=[1, 2.5]', '--', '-p', 'd:=1',
            '--ros-args', '-p', 'a:=2.0']
    out = command_line_overrides(argv)
    assert out == {'a': (2.0, '2.0'), 'b': ('abc', 'abc'), 'c': ([1, 2.5], '[1, 2.5]')}
