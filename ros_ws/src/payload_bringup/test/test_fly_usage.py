"""``./fly`` refuses a bad environment before it starts anything (exit 2, one line)."""
import pytest
from payload_bringup import fly


@pytest.mark.parametrize('value', ['150', '-1', 'seven'])
def test_bad_ros_domain_id_is_a_usage_error(monkeypatch, tmp_path, capsys, value):
    monkeypatch.setenv('ROS_DOMAIN_ID', value)
    bag = tmp_path / 'bag'
    assert fly.main(['--duration', '0.1', '--bag', str(bag), '--quiet']) == fly.EXIT_USAGE
    err = capsys.readouterr().err
    assert 'ROS_DOMAIN_ID must be an integer in [0, 101]' in err and repr(value) in err
    assert 'Traceback' not in err and not bag.exists()


def test_a_good_ros_domain_id_is_used(monkeypatch):
    from payload_bringup import graph
    monkeypatch.setenv('ROS_DOMAIN_ID', '42')
    assert graph.pick_domain_id() == 42
