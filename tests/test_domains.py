"""ROS_DOMAIN_ID claims: two runs on one machine never share a domain.

Before the claims, each test run derived its domains from its process id (pid % 50, then one
more per test): two concurrent runs whose offsets met flew on one domain, and a simulator
then counted the other run's agents as its own, a probe received the other run's messages.
"""
import os
import subprocess
import sys
import tempfile

import pytest

from payload_bringup.processes import CLAIMABLE_DOMAINS, claim_domain_id

_HOLDER = ('import sys\n'
           'from payload_bringup.processes import claim_domain_id\n'
           'claim = claim_domain_id(int(sys.argv[1]), sys.argv[2])\n'
           'print(claim.domain_id, flush=True)\n'
           'sys.stdin.read()\n')


def _holder(start: int, lock_dir) -> tuple:
    """Another process that claims a domain from ``start`` and holds it until stdin ends."""
    proc = subprocess.Popen([sys.executable, '-c', _HOLDER, str(start), str(lock_dir)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env={**os.environ, 'PYTHONPATH': os.pathsep.join(sys.path)})
    return proc, int(proc.stdout.readline())


def test_a_domain_held_by_another_process_is_skipped(tmp_path):
    proc, theirs = _holder(7, tmp_path)
    try:
        assert theirs == 8
        with claim_domain_id(7, tmp_path) as mine:
            assert mine.domain_id == 9
    finally:
        proc.stdin.close()
        proc.wait(10)
    with claim_domain_id(7, tmp_path) as again:  # freed when the holder ended
        assert again.domain_id == 8


def test_claims_in_one_process_differ_and_release_frees(tmp_path):
    a = claim_domain_id(0, tmp_path)
    b = claim_domain_id(0, tmp_path)
    assert (a.domain_id, b.domain_id) == (1, 2)
    a.release()
    with claim_domain_id(0, tmp_path) as c:
        assert c.domain_id == 1
    b.release()


def test_start_wraps_around_and_every_domain_held_is_an_error(tmp_path):
    claims = [claim_domain_id(99, tmp_path)]
    assert claims[0].domain_id == CLAIMABLE_DOMAINS[-1]
    try:
        claims += [claim_domain_id(99, tmp_path) for _ in CLAIMABLE_DOMAINS[1:]]
        assert sorted(c.domain_id for c in claims) == list(CLAIMABLE_DOMAINS)
        assert claims[1].domain_id == CLAIMABLE_DOMAINS[0]
        with pytest.raises(RuntimeError, match='every ROS_DOMAIN_ID'):
            claim_domain_id(0, tmp_path)
    finally:
        for c in claims:
            c.release()


def test_the_fixture_holds_its_domain_against_other_runs(ros_domain_id):
    """Another process (another test run) that starts at this test's domain gets another."""
    assert os.environ['ROS_DOMAIN_ID'] == str(ros_domain_id)
    lock_dir = os.environ.get('PAYLOAD_DOMAIN_LOCK_DIR') or tempfile.gettempdir()
    proc, theirs = _holder(ros_domain_id - 1, lock_dir)
    proc.stdin.close()
    proc.wait(10)
    assert theirs != ros_domain_id
