"""The repository stands alone: no tracked file points to a place on one machine.

Docs and code cite only files inside the repository (the paper's errata are
``docs/paper_errata.md``). Rejected in every tracked text file: absolute paths into a home or
work folder (``/work/...``, ``/root/...``, ``/home/...``, ``/Users/...``) and the folder
beside the clone (``../shared``). Rejected in documentation only (``*.md``, ``*.txt``): a
``/tmp/...`` path (a reproduce command makes its own folder, ``d=$(mktemp -d)``). Allowed:
system paths that code legitimately uses (``/dev/shm``, ``/proc``, ``/sys``, ``/usr/bin``),
and ``/tmp`` in code and tests. Binary files (a NUL byte; the reference bag) are not read,
nor this file (it spells the patterns out).
"""
import pathlib
import re
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
_START = r'(?<![\w.$/-])'   # an absolute path starts the token (not .../x/work/, $HOME/work)
ANYWHERE = re.compile(_START + r'/(?:work|root|home|Users)/|\.\./shared\b')
DOCS_ONLY = re.compile(_START + r'/tmp/')
DOC_SUFFIXES = {'.md', '.txt', '.rst'}


def tracked_files() -> list:
    try:
        out = subprocess.run(['git', 'ls-files', '-z'], cwd=ROOT, capture_output=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip('not a git checkout: no list of tracked files')
    return [ROOT / name for name in out.decode().split('\0') if name]


def offending_lines(name: str, text: str) -> list:
    """``[(line number, line)]`` of ``text`` (the file ``name``) that break the rule."""
    doc = pathlib.PurePath(name).suffix in DOC_SUFFIXES
    bad = []
    for no, line in enumerate(text.splitlines(), 1):
        if ANYWHERE.search(line) or (doc and DOCS_ONLY.search(line)):
            bad.append((no, line.strip()))
    return bad


@pytest.mark.parametrize('name, text, n_bad', [
    ('docs/x.md', 'see `/work/shared/notes/errata.md`', 1),
    ('docs/x.md', 'see ../shared/notes/errata.md', 1),
    ('pkg/x.py', "ERRATA = '/root/notes.md'", 1),
    ('docs/x.md', 'git clone . /tmp/p && cd /tmp/p', 1),
    ('docs/x.md', 'see [paper_errata.md](paper_errata.md); d=$(mktemp -d)', 0),
    ('pkg/x.py', "open('/dev/shm/x'); open('/proc/self/stat'); PATH='/usr/bin:/bin'", 0),
    ('tests/x.py', "bag_path = '/tmp/never_written'", 0),
    ('docs/x.md', 'the network/work/ split, $HOME/work/x, ./work/x', 0),
])
def test_rule_finds_what_it_should(name, text, n_bad):
    assert len(offending_lines(name, text)) == n_bad


def test_no_tracked_file_points_outside_the_repository():
    bad = []
    for path in tracked_files():
        if not path.is_file() or path == pathlib.Path(__file__).resolve():
            continue
        data = path.read_bytes()
        if b'\0' in data:
            continue
        rel = str(path.relative_to(ROOT))
        bad += [f'{rel}:{no}: {line}' for no, line in
                offending_lines(rel, data.decode(errors='replace'))]
    assert not bad, 'absolute paths to this machine in tracked files:\n' + '\n'.join(bad)
