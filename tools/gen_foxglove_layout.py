#!/usr/bin/env python3
"""Embed the Foxglove user scripts into the layout and set its formation variables.

``ros_ws/src/payload_bringup/viewers/scripts/*.ts`` are the layout's user scripts (the
derived topics ``/studio_script/...`` its error plots draw); Foxglove keeps a layout's
scripts inside the layout file, so this tool copies each file into ``userNodes`` (key and
name: the file's stem) and sets the layout's global variables ``formation_r_x_m`` and
``formation_r_y_m`` to the defaults of ``formation.r_x`` / ``formation.r_y`` (the
parameter schema). Usage::

    python tools/gen_foxglove_layout.py           # rewrite the layout
    python tools/gen_foxglove_layout.py --check   # exit 1 if the layout is not up to date
"""
import argparse
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'ros_ws/src/payload_common'))
from payload_common import params  # noqa: E402

VIEWERS = ROOT / 'ros_ws/src/payload_bringup/viewers'
LAYOUT = VIEWERS / 'payload_transport.foxglove.json'
GLOBALS = {'formation_r_x_m': 'formation.r_x', 'formation_r_y_m': 'formation.r_y'}


def generated(layout: dict) -> dict:
    """``layout`` with the scripts and the formation variables of this checkout."""
    out = dict(layout)
    out['userNodes'] = {path.stem: {'name': path.stem, 'sourceCode': path.read_text()}
                        for path in sorted((VIEWERS / 'scripts').glob('*.ts'))}
    defaults = params.resolve({})
    out['globalVariables'] = {**layout.get('globalVariables', {}),
                              **{var: float(defaults[name]) for var, name in GLOBALS.items()}}
    return out


def render(layout: dict) -> str:
    return json.dumps(layout, indent=2) + '\n'


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--check', action='store_true', help='only check, exit 1 if stale')
    args = ap.parse_args()
    text = LAYOUT.read_text()
    new = render(generated(json.loads(text)))
    if args.check:
        if new != text:
            print(f'{LAYOUT.relative_to(ROOT)} is stale: run tools/gen_foxglove_layout.py')
            return 1
        return 0
    LAYOUT.write_text(new)
    print(f'wrote {LAYOUT.relative_to(ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
