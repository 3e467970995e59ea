// Foxglove user script: payload position error, ground truth minus reference, world_ned [m].
//
// Embedded in payload_transport.foxglove.json by tools/gen_foxglove_layout.py (edit this
// file, then run the tool). Both inputs carry the sim time of control step k in their
// header stamp: /sim/payload/odom is the simulator's ground truth, /payload/reference the
// controller's reference position p_o^d(t). A pair with the same stamp gives one output
// message per step; an unpaired sample waits (at most MAX_PENDING of them).
import { Input } from "./types";

type Time = { sec: number; nanosec?: number; nsec?: number };
type Vec = { x: number; y: number; z: number };
type Output = {
  header: { stamp: Time; frame_id: string };
  x_m: number;
  y_m: number;
  z_m: number;
  norm_m: number;
};

export const inputs = ["/sim/payload/odom", "/payload/reference"];
export const output = "/studio_script/payload_position_error_world_ned";

const MAX_PENDING = 64;
let pending: { [stamp: string]: { truth?: Vec; ref?: Vec } } = {};

function stampKey(t: Time): string {
  return String(t.sec) + ":" + String(t.nanosec !== undefined ? t.nanosec : t.nsec);
}

export default function script(
  event: Input<"/sim/payload/odom"> | Input<"/payload/reference">,
): Output | undefined {
  const msg = event.message as any;
  const key = stampKey(msg.header.stamp);
  const entry = pending[key] || {};
  if (event.topic === "/sim/payload/odom") {
    entry.truth = msg.pose.pose.position;
  } else {
    entry.ref = msg.pose.position;
  }
  if (entry.truth === undefined || entry.ref === undefined) {
    pending[key] = entry;
    const keys = Object.keys(pending);
    if (keys.length > MAX_PENDING) {
      delete pending[keys[0]];
    }
    return undefined;
  }
  delete pending[key];
  const x = entry.truth.x - entry.ref.x;
  const y = entry.truth.y - entry.ref.y;
  const z = entry.truth.z - entry.ref.z;
  return {
    header: { stamp: msg.header.stamp, frame_id: "world_ned" },
    x_m: x,
    y_m: y,
    z_m: z,
    norm_m: Math.sqrt(x * x + y * y + z * z),
  };
}
