"""Closed-loop flights of the full scheme (in-process cores, no ROS graph).

The unmarked tests fly short pieces of the paper's Sec. IV scenario (seed 0) and assert
bounds consistent with the 60 s targets (docs/decisions.md, "Measured metrics"); the
``slow`` ones fly longer and check the settled-window targets themselves.

The key regression: with the literal eq. (2) ``u_par`` along the *actual* link
(``u_par_mode='projected'``) the scheme diverges within a few seconds (paper gains: ~2 s);
with ``'desired'`` (the default) it flies (docs/decisions.md, "u_par").
"""
import pathlib

import numpy as np
import pytest

from payload_bringup import inprocess, metrics
from payload_common import params

YAML = (pathlib.Path(__file__).resolve().parents[1]
        / 'ros_ws/src/payload_bringup/config/payload_transport.yaml')


def _fly(ctrl: str, duration: float, **over):
    flat = params.load_files([YAML], {'controller': ctrl, 'duration_s': duration, 'seed': 0,
                                      **over})
    return inprocess.run(flat)


def _metrics(log, t_from: float):
    s = metrics.FlightSeries(
        t=log.t, pos_world=log.pos, att_payload=log.quat, pos_ref_world=log.ref_pos,
        pos_drone_world=log.drone_pos, q1_world=log.q[:, 0], q1_est_world=log.q_hat[:, 0],
        q1_des_world=log.q_des[:, 0], dq1_world=log.dq[:, 0], dq1_est_world=log.dq_hat[:, 0],
        thrust=log.thrust, torque_body=log.torque_body)
    return metrics.compute_metrics(s, t_from=t_from)


def test_paper_configuration_flies_and_holds_formation():
    """paper gains, 10 s: no divergence (it used to diverge at ~2 s); after the start-up
    sag (errata 13) the formation, attitude and observer are within the 60 s targets."""
    log = _fly('paper', 10.0)
    assert log.failure == ''
    m = _metrics(log, t_from=5.0)
    assert max(m.euler_max_abs) <= 0.025
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.1
    assert m.q1_err_rms <= 1e-3


def test_tracking_configuration_converges():
    """tracking gains, 14 s (the reference starts moving after the 2 s hold and is on the
    trajectory from 8 s): bounded tracking error, attitude and formation."""
    log = _fly('tracking', 14.0)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert m.pos_err_max <= 0.06
    assert max(m.euler_max_abs) <= 0.02
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.05
    assert m.q1_err_rms <= 1e-3


def test_u_par_along_actual_link_diverges():
    """The literal eq. (2) projection on the actual link loses the tension stiffness of the
    inverted-pendulum links: the paper configuration diverges within 4 s."""
    log = _fly('paper', 4.0, **{'gains.paper.u_par_mode': 'projected'})
    assert 'diverged' in log.failure


@pytest.mark.slow
def test_paper_configuration_60s_targets():
    log = _fly('paper', 60.0)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert max(m.euler_max_abs) <= 0.025
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.1
    assert m.q1_err_rms <= 1e-3


@pytest.mark.slow
def test_tracking_configuration_30s():
    log = _fly('tracking', 30.0)
    assert log.failure == ''
    m = _metrics(log, t_from=10.0)
    assert m.pos_err_rms <= 0.03
    assert m.pos_err_max <= 0.06
    assert max(m.euler_max_abs) <= 0.02
    assert max(m.formation_err_x_max, m.formation_err_y_max) <= 0.05
    assert np.isfinite(m.torque_abs_max)
