#!/usr/bin/env bash
# Re-record bags/reference, the small reference bag of the replay tests (tests/test_replay.py,
# tests/test_bag_readers.py), in one command:
#
#     tools/record_reference_bag.sh [DURATION_S]      (default 2.5 s: about 4 MB)
#
# Flies the paper scenario through the graph (./fly: recorder, controller, four agents,
# simulator over loopback DDS) with the tracking controller and seed 0, then replaces
# bags/reference with the new bag plus
#   bags/reference/params.yaml      every resolved parameter of the run (what each node got
#                                   with --params-file; the bag's /sim/params has only the
#                                   simulator's role): the replay tests configure the cores
#                                   from this file, so they follow whatever was recorded;
#   bags/reference/provenance.yaml  command, commit, modified files, date, size, steps.
# Extra options go to ./fly (e.g. --set gains.tracking.k_q=12.0). Commit the result with
#   git add bags/reference bags/README.md
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
duration=${1:-2.5}
shift || true
tmp=$(mktemp -d "${TMPDIR:-/tmp}/reference_bag.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
cmd=(./fly --duration "$duration" --controller tracking --seed 0 --bag "$tmp/reference"
     --no-figures --quiet "$@")
echo "record_reference_bag: ${cmd[*]}" >&2
"${cmd[@]}"
[ -f "$tmp/reference/metadata.yaml" ] || { echo "record_reference_bag: no bag written" >&2; exit 1; }
cp "$tmp/reference_run/params.yaml" "$tmp/reference/params.yaml"
source tools/env.sh
PAYLOAD_CMD="${cmd[*]}" "$PAYLOAD_VENV/bin/python" - "$tmp/reference" <<'PY'
import datetime, os, pathlib, subprocess, sys
import yaml
bag = pathlib.Path(sys.argv[1])
meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
git = lambda *a: subprocess.run(['git', *a], capture_output=True, text=True).stdout.rstrip()
mcap = sum(p.stat().st_size for p in bag.glob('*.mcap'))
prov = {
    'command': os.environ['PAYLOAD_CMD'].replace(str(bag), 'bags/reference'),
    'commit': git('rev-parse', 'HEAD'),
    'modified_files': [l[3:] for l in git('status', '--porcelain', '--untracked-files=no')
                       .splitlines() if l.strip()],
    'recorded_utc': datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M:%S'),
    'mcap_bytes': mcap,
    'messages': meta['message_count'],
    'duration_s': meta['duration']['nanoseconds'] * 1e-9,
    'topics': {t['topic_metadata']['name']: t['message_count']
               for t in meta['topics_with_message_count']},
}
(bag / 'provenance.yaml').write_text(yaml.safe_dump(prov, sort_keys=False))
print(f'record_reference_bag: {mcap / 1e6:.2f} MB, {prov["messages"]} messages, commit '
      f'{prov["commit"][:7]}, {len(prov["modified_files"])} modified file(s)', file=sys.stderr)
PY
rm -rf bags/reference bags/reference_report
mv "$tmp/reference" bags/reference
echo "record_reference_bag: bags/reference written; update bags/README.md if figures changed" >&2
