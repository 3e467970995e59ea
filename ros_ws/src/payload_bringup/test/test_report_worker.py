"""payload_bringup.report.FigureWorker: the 3D figures drawn in a forked child beside the 2D
ones (what the child returns, raises or dies of reaches the caller)."""
import os
import pathlib
import time

import pytest

from payload_bringup import report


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
