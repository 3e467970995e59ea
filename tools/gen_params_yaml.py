#!/usr/bin/env python3
"""Write ros_ws/src/payload_bringup/config/payload_transport.yaml from the parameter schema."""
import pathlib
import sys

root = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(root / 'ros_ws/src/payload_common'))
from payload_common.params import schema_yaml  # noqa: E402

out = root / 'ros_ws/src/payload_bringup/config/payload_transport.yaml'
out.write_text(schema_yaml())
print(f'wrote {out}')
