"""A restarted agent joins a flight under way (drone_agent.agent_control step 8, the
take-over of its own-weight estimate from the drone's attitude; docs/realtime.md).

In process and deterministic (tools/agent_outage.py, no ROS): drone 3's agent is out for a
moment and restarted from its initial states as the graph's runner restarts it, with the
radio one period old as in real time. These are restarts that were lost before the
take-over (the controller's PINV non-finite 1-2 s later: 29 of the tool's 90-case grid,
docs/realtime.md); each must now fly on with the payload within 5 cm of its reference.
"""
import pathlib
import sys

import pytest

from payload_bringup import fly
from payload_common import params

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'tools'))
import agent_outage  # noqa: E402


@pytest.mark.parametrize('kill, back', [(6.0, 6.035), (5.0, 5.1), (8.0, 8.3)])
def test_a_restarted_agent_joins_without_losing_the_flight(kill, back):
    flat = params.load_files([fly.default_params_file()], {
        'controller': 'tracking', 'seed': 4, 'duration_s': kill + 5.0})
    r = agent_outage.outcome(flat, 3, kill, back, radio_delay=1)
    assert r['lost_at_s'] is None, r
    assert r['err_after_m'] <= 0.05 and r['err_last_2s_m'] <= 0.02, r
