"""payload_bringup.report.FigureWorker: the 3D figures drawn in a forked child beside the 2D
ones (what the child returns, raises or dies of reaches the caller)."""
import contextlib
import os
import pathlib
import time

import pytest

from payload_bringup import forked, report


def _paths(out, *names):
    paths = []
    for name in names:
        path = pathlib.Path(out) / name
        path.write_text(f'written by pid {os.getpid()}')
        paths.append(path)
    return paths


def _raise(_out):
    raise RuntimeError('no 3D today')


def _die(_out):
    os._exit(3)


def _sleep(_out):
    time.sleep(60)
    return []


def test_the_child_writes_the_files_and_returns_their_paths(tmp_path):
    with report.FigureWorker(_paths, tmp_path, 'a.gif', 'b.png') as worker:
        paths, error = worker.result()
    assert error is None
    assert paths == [tmp_path / 'a.gif', tmp_path / 'b.png']
    assert all(p.read_text() != f'written by pid {os.getpid()}' for p in paths)  # the child


def test_an_exception_in_the_child_is_the_error_text(tmp_path):
    with report.FigureWorker(_raise, tmp_path) as worker:
        paths, error = worker.result()
    assert paths == [] and error == 'RuntimeError: no 3D today'


def test_a_child_that_dies_is_an_error_not_a_hang(tmp_path):
    with report.FigureWorker(_die, tmp_path) as worker:
        paths, error = worker.result()
    assert paths == [] and 'exit code 3' in error


def test_leaving_the_block_early_ends_the_child(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with report.FigureWorker(_sleep, tmp_path) as worker:
            proc = worker._proc
            raise KeyboardInterrupt
    assert not proc.is_alive()


def test_without_fork_the_work_runs_here(tmp_path, monkeypatch):
    import multiprocessing
    monkeypatch.setattr(multiprocessing, 'get_all_start_methods', lambda: ['spawn'])
    with report.FigureWorker(_paths, tmp_path, 'c.png') as worker:
        paths, error = worker.result()
    assert error is None and paths[0].read_text() == f'written by pid {os.getpid()}'


def _mark(out, text):
    path = pathlib.Path(out) / 'warm.txt'
    path.write_text(text)


def _read_warm(out):
    return (pathlib.Path(out) / 'warm.txt').read_text(), os.getpid()


def _slow_file(out):
    time.sleep(0.5)
    (pathlib.Path(out) / 'late.txt').write_text('done')
    return 'done'


def test_a_worker_warms_first_then_runs_the_call_it_is_given(tmp_path):
    with forked.Forked(warm=lambda: _mark(tmp_path, 'warmed')) as worker:
        worker.submit(_read_warm, tmp_path)
        (text, pid), error = worker.result()
    assert error is None and text == 'warmed' and pid != os.getpid()
    with pytest.raises(RuntimeError, match='given already'):
        worker.submit(_read_warm, tmp_path)


def test_a_worker_never_given_a_call_ends_with_the_block(tmp_path):
    with forked.Forked(warm=lambda: None, wait=True) as worker:
        proc = worker._proc
    assert not proc.is_alive()


def test_wait_lets_the_child_finish_when_the_block_is_left_early(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with forked.Forked(_slow_file, tmp_path, wait=True):
            raise KeyboardInterrupt
    assert (tmp_path / 'late.txt').read_text() == 'done'


def _fail(*_args):
    raise RuntimeError('no figures today')


@pytest.mark.parametrize('use_worker', [False, True])
def test_failing_figures_do_not_lose_the_report(tmp_path, monkeypatch, use_worker):
    import synthetic_flight
    from payload_common import params
    monkeypatch.setattr(report, '_write_mpl', _fail)
    monkeypatch.setattr(report, '_write_gif', _fail)
    log = synthetic_flight.synthetic_log(200)
    with contextlib.ExitStack() as stack:
        worker = stack.enter_context(forked.Forked()) if use_worker else None
        m = report.report_log(log, params.defaults(), tmp_path / 'bag', figures=True,
                              out_dir=tmp_path / 'rep', worker=worker)
    text = (tmp_path / 'rep' / 'report.md').read_text()
    assert m is not None and '| payload position error RMS |' in text
    assert 'figures failed: RuntimeError: no figures today' in text
    assert 'flight.gif failed: RuntimeError: no figures today' in text


def _write_policy(out):
    (pathlib.Path(out) / 'policy.txt').write_text(str(os.sched_getscheduler(0)))


def _both_policies(out):
    return int((pathlib.Path(out) / 'policy.txt').read_text()), os.sched_getscheduler(0)


def test_the_warm_up_runs_at_idle_priority_and_the_call_at_the_one_before(tmp_path):
    with forked.Forked(warm=lambda: _write_policy(tmp_path)) as worker:
        worker.submit(_both_policies, tmp_path)
        (during, after), error = worker.result()
    assert error is None and after == os.sched_getscheduler(0)
    if os.geteuid() == 0:
        assert during == os.SCHED_IDLE != after


def _niceness():
    return os.nice(0)


def test_the_call_runs_at_the_niceness_asked(tmp_path):
    with forked.Forked(warm=lambda: None, nice=3) as worker:
        worker.submit(_niceness)
        value, error = worker.result()
    assert error is None and value == os.nice(0) + 3


def _wait_for(path, timeout_s=20.0):
    end = time.monotonic() + timeout_s
    while not path.exists() and time.monotonic() < end:
        time.sleep(0.01)
    return path.exists()


def _warm_until_go(out):
    """Warm until the parent creates ``go``; then record the policy it warmed at."""
    seen = _wait_for(pathlib.Path(out) / 'go')
    (pathlib.Path(out) / 'warm.txt').write_text(f'{int(seen)} {os.sched_getscheduler(0)}')


def _length_and_warm(out, data):
    seen, policy = (pathlib.Path(out) / 'warm.txt').read_text().split()
    return len(data), bool(int(seen)), int(policy)


def test_submit_returns_while_the_worker_is_still_warming(tmp_path):
    big = bytes(4_000_000)             # far more than a pipe holds: a write would block
    with forked.Forked(warm=lambda: _warm_until_go(tmp_path)) as worker:
        worker.submit(_length_and_warm, tmp_path, big)
        (tmp_path / 'go').touch()      # only once submit has returned
        (length, seen, _policy), error = worker.result()
    assert error is None and length == len(big)
    assert seen, 'submit blocked until the warm-up was over'


def test_hurry_lets_the_rest_of_the_warm_up_run_at_the_policy_before(tmp_path):
    with forked.Forked(warm=lambda: _warm_until_go(tmp_path)) as worker:
        worker.hurry()
        (tmp_path / 'go').touch()
        worker.submit(_length_and_warm, tmp_path, b'')
        (_length, seen, policy), error = worker.result()
    assert error is None and seen
    assert policy == os.sched_getscheduler(0)


def test_a_worker_that_ended_before_its_call_is_an_error_not_a_hang(tmp_path):
    with forked.Forked(warm=lambda: os._exit(4)) as worker:
        worker._proc.join()
        with pytest.raises(BrokenPipeError):
            worker.submit(_niceness)


def _part_file(_series, _info, out, part=slice(None)):
    if part.start == 5:
        raise RuntimeError('no second part today')
    path = pathlib.Path(out) / f'part{part.start}.txt'
    path.write_text(str(os.getpid()))
    return [path]


def test_the_figure_worker_draws_the_parts_in_two_processes(tmp_path, monkeypatch):
    """_write_mpl_parts in a warm worker: the first part there, each other one in a child
    it forks (the warm-up and the series are inherited); a part that fails is an error of
    its own, the others' figures are kept."""
    def parts(_series, _info, out, part=slice(None)):
        path = pathlib.Path(out) / f'part{part.start}.txt'
        path.write_text(str(os.getpid()))
        return [path]
    monkeypatch.setattr(report, '_write_mpl', parts)
    with forked.Forked(warm=lambda: None) as worker:
        worker.submit(report._write_mpl_parts, None, {}, tmp_path)
        got, error = worker.result()
    assert error is None
    assert [(list(map(str, p)), e) for p, e in got] == [
        ([str(tmp_path / 'part0.txt')], None), ([str(tmp_path / 'part5.txt')], None)]
    pids = {(tmp_path / f'part{k}.txt').read_text() for k in (0, 5)}
    assert len(pids) == 2 and str(os.getpid()) not in pids
    monkeypatch.setattr(report, '_write_mpl', _part_file)
    got = report._write_mpl_parts(None, {}, tmp_path)
    assert got[0] == ([tmp_path / 'part0.txt'], None)
    assert got[1] == ([], 'RuntimeError: no second part today')
