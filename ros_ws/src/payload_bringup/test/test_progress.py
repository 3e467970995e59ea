"""Tests of payload_bringup.progress: the one bar, on stderr, only on a terminal."""
import time

from payload_bringup import progress


def test_no_bar_when_stderr_is_not_a_terminal(capsys):
    bar = progress.SimProgress(10.0, enabled=True)       # pytest's stderr is no tty
    bar.update(5.0, force=True)
    bar.close()
    assert list(progress.items(range(3), total=3)) == [0, 1, 2]
    out = capsys.readouterr()
    assert out.err == '' and out.out == ''


def test_flight_bar_reads_sim_seconds_and_real_time_factor(capsys):
    bar = progress.SimProgress(60.0, enabled='always')
    bar.start = time.monotonic() - 10.0                  # 10 s of wall time so far
    bar.update(20.0, force=True)
    bar.update(25.0)                                     # within 0.25 s: not redrawn
    bar.close()
    err = capsys.readouterr().err
    assert '\r[##########                    ]   20.0/60 s sim   2.0x real time ' in err
    assert '25.0' not in err and err.endswith('\n')


def test_disabled_bar_writes_nothing(capsys):
    bar = progress.SimProgress(60.0, enabled=False)
    bar.update(30.0, force=True)
    bar.close()
    assert not bar.enabled and capsys.readouterr().err == ''
