"""Agents out for a moment in real time, in process and deterministic (tools/agent_outage.py,
no ROS; docs/realtime.md), with the radio one period old as in real time:

- a restarted agent joins a flight under way (drone_agent.agent_control step 8, the
  take-over of its own-weight estimate from the drone's attitude): drone 3's agent out for
  a moment and restarted from its initial states as the graph's runner restarts it. These
  restarts were lost before the take-over (the controller's PINV non-finite 1-2 s later:
  29 of the tool's 90-case grid); each must now fly on within 5 cm of the reference;
- an all-links radio outage of 0.5 s (issue 11's --radio-outage 20:0.5) is flown through
  by extrapolation with the default agent.max_input_age_s.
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


@pytest.mark.parametrize('max_age', [None, 0.2])
def test_an_all_links_radio_outage_of_half_a_second_is_flown_through_by_extrapolation(max_age):
    """Every agent without radio for 0.5 s at 20 s: with the default agent.max_input_age_s
    (1 s) the agents extrapolate through it and the payload stays within 2 cm; with the
    former 0.2 s they fall into the hold (the payload taken as at rest) and the flight is
    lost after the radio returns (docs/realtime.md, "How long to extrapolate")."""
    over = {} if max_age is None else {'agent.max_input_age_s': max_age}
    flat = params.load_files([fly.default_params_file()], {
        'controller': 'tracking', 'seed': 4, 'duration_s': 24.0, **over})
    r = agent_outage.outcome(flat, 3, float('inf'), float('inf'), radio_delay=1,
                             radio_outage=(20.0, 0.5))
    if max_age is None:
        assert r['lost_at_s'] is None and r['err_after_m'] <= 0.02, r
    else:
        assert r['lost_at_s'] is not None and 20.5 < r['lost_at_s'] < 24.0, r
