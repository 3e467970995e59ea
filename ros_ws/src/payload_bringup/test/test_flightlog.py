"""Tests of payload_bringup.flightlog: explicit fields, shapes checked, buffer -> log."""
import dataclasses

import numpy as np
from payload_bringup import flightlog
from payload_bringup.flightlog import FlightBuffer, FlightLog
import pytest


def test_every_signal_is_an_explicit_field():
    names = {f.name for f in dataclasses.fields(FlightLog)}
    assert set(flightlog.ROW_SHAPES) | {'t_ns', 'failure', 'wall_s'} == names
    assert not hasattr(FlightLog, '__getattr__')


def test_buffer_hands_out_the_rows_filled():
    buf = FlightBuffer(10)
    for k in range(4):
        buf.arrays['t_ns'][k] = k * 5_000_000
        buf.arrays['pos'][k] = [k, 2 * k, 3 * k]
        buf.steps = k + 1
    buf.failure = 'step 4: diverged'
    log = buf.finish()
    assert log.steps == 4 and log.failure == 'step 4: diverged'
    assert log.pos.shape == (4, 3) and log.drone_quat.shape == (4, 4, 4)
    assert log.t_ns.tolist() == [0, 5_000_000, 10_000_000, 15_000_000]
    np.testing.assert_allclose(log.t, [0.0, 0.005, 0.01, 0.015], rtol=1e-15, atol=0)
    assert np.all(np.isnan(log.thrust))        # never written: NaN, not zeros
    assert np.shares_memory(log.pos, buf.arrays['pos'])   # views, no copy


def test_wrong_shapes_are_rejected_with_the_field_name():
    log = FlightBuffer(3)
    log.steps = 3
    good = log.finish()
    with pytest.raises(ValueError, match='FlightLog.q_hat'):
        dataclasses.replace(good, q_hat=np.zeros((3, 3)))
    with pytest.raises(ValueError, match='FlightLog.pos'):
        dataclasses.replace(good, pos=np.zeros((2, 3)))


def test_head_keeps_the_first_rows():
    buf = FlightBuffer(5)
    buf.arrays['t_ns'][:] = np.arange(5)
    buf.steps = 5
    head = buf.finish().head(2)
    assert head.steps == 2 and head.signals()['t_ns'].tolist() == [0, 1]
