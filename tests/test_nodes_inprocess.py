"""Nodes constructed in this process (fresh Context, parameter_overrides): descriptors,
read-only physical constants, and bad parameters raising at construction."""
import pytest

pytestmark = pytest.mark.ros


def _node(cls, context, **overrides):
    from rclpy.parameter import Parameter
    return cls(context=context, parameter_overrides=[Parameter(k, value=v)
                                                     for k, v in overrides.items()])


def test_agent_declares_the_agent_role_only(rclpy_context):
    from drone_agent.drone_agent_node import DroneAgentNode
    from payload_common import params
    node = _node(DroneAgentNode, rclpy_context, drone_index=2)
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
    from payload_common.ros_params import ParameterError
    with pytest.raises(ParameterError, match=match):
        _node(DroneAgentNode, rclpy_context, **overrides)
