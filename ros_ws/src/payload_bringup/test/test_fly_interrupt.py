"""./fly --mode inprocess and Ctrl-C after the flight: exit 130 and a closed, readable bag,
whether the SIGINT reached this process (the bag writer finishes the bag) or the bag
writer (it closes the bag where it was)."""
from payload_bringup import analyze, bagwrite, fly, inprocess
from payload_common import params
import pytest


@pytest.fixture
def flat():
    return params.load_files([fly.default_params_file()], {'duration_s': 6.0, 'seed': 1})


def _interrupt(*_args, **_kwargs):
    raise KeyboardInterrupt


def test_ctrl_c_in_the_report_leaves_the_whole_bag(flat, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(inprocess, '_print_flight', _interrupt)
    assert inprocess.fly(flat, tmp_path / 'bag', progress=False, report=True) == 130
    assert 'interrupted (the bag is closed)' in capsys.readouterr().err
    _series, info = analyze.load_series(tmp_path / 'bag')
    assert info['reader'] == 'rosbag2' and info['n_steps'] == 1201


def test_ctrl_c_in_the_bag_writer_closes_the_bag_where_it_was(flat, tmp_path, monkeypatch):
    calls = []
    write_block = bagwrite._write_block

    def once_then_interrupt(*args):
        if calls:
            raise KeyboardInterrupt
        calls.append(1)
        write_block(*args)
    monkeypatch.setattr(bagwrite, '_write_block', once_then_interrupt)   # the forked child's
    assert inprocess.fly(flat, tmp_path / 'bag', progress=False) == 130
    _series, info = analyze.load_series(tmp_path / 'bag')
    assert info['reader'] == 'rosbag2'            # closed: metadata.yaml and the summary
    assert 0 < info['n_steps'] < 1201
