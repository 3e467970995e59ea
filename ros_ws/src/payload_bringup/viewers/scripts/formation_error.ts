// Foxglove user script: formation error of the drone pairs, ground truth [m].
//
// Embedded in payload_transport.foxglove.json by tools/gen_foxglove_layout.py (edit this
// file, then run the tool). The definition is the analysis' (payload_bringup.metrics):
//   err_12_m = | |x_B . (p_1 - p_2)| - r_x |,  err_34_m = | |y_B . (p_3 - p_4)| - r_y |,
// with p_i the drones' positions and x_B, y_B the payload_frd axes (R_o^T (p_i - p_j)), all
// from the simulator's ground-truth odometries; min_drone_distance_m is the smallest
// distance between any two drones. r_x, r_y are the parameters formation.r_x and
// formation.r_y; the layout's variables formation_r_x_m and formation_r_y_m hold their
// defaults: set them (Foxglove's Variables panel) for a flight flown with other values.
// The five inputs of a step share its stamp; a step is output once all five are there.
import { Input } from "./types";

type Time = { sec: number; nanosec?: number; nsec?: number };
type Vec = { x: number; y: number; z: number };
type Quat = { x: number; y: number; z: number; w: number };
type GlobalVariables = { [name: string]: unknown };
type Output = {
  header: { stamp: Time; frame_id: string };
  err_12_m: number;
  err_34_m: number;
  min_drone_distance_m: number;
};

export const inputs = [
  "/sim/payload/odom",
  "/sim/drone_1/odom",
  "/sim/drone_2/odom",
  "/sim/drone_3/odom",
  "/sim/drone_4/odom",
];
export const output = "/studio_script/formation_error";

const MAX_PENDING = 64;
let pending: { [stamp: string]: { [topic: string]: any } } = {};

function stampKey(t: Time): string {
  return String(t.sec) + ":" + String(t.nanosec !== undefined ? t.nanosec : t.nsec);
}

function distance(name: string, globalVars: GlobalVariables): number {
  const value = Number(globalVars[name]);
  if (!(value > 0) || !isFinite(value)) {
    throw new Error("set the variable " + name + " to the flight's formation distance [m] > 0");
  }
  return value;
}

// v in payload_frd from v in world_ned: R_o^T v, q = q_world_payload (payload_frd -> world_ned).
function toBody(q: Quat, v: Vec): Vec {
  const ux = -q.x;
  const uy = -q.y;
  const uz = -q.z;
  const w = q.w;
  const cx = uy * v.z - uz * v.y;
  const cy = uz * v.x - ux * v.z;
  const cz = ux * v.y - uy * v.x;
  return {
    x: v.x + 2 * (w * cx + (uy * cz - uz * cy)),
    y: v.y + 2 * (w * cy + (uz * cx - ux * cz)),
    z: v.z + 2 * (w * cz + (ux * cy - uy * cx)),
  };
}

function sub(a: Vec, b: Vec): Vec {
  return { x: a.x - b.x, y: a.y - b.y, z: a.z - b.z };
}

export default function script(
  event:
    | Input<"/sim/payload/odom">
    | Input<"/sim/drone_1/odom">
    | Input<"/sim/drone_2/odom">
    | Input<"/sim/drone_3/odom">
    | Input<"/sim/drone_4/odom">,
  globalVars: GlobalVariables,
): Output | undefined {
  const r_x = distance("formation_r_x_m", globalVars);
  const r_y = distance("formation_r_y_m", globalVars);
  const msg = event.message as any;
  const key = stampKey(msg.header.stamp);
  const entry = pending[key] || {};
  entry[event.topic] = msg.pose.pose;
  if (Object.keys(entry).length < inputs.length) {
    pending[key] = entry;
    const keys = Object.keys(pending);
    if (keys.length > MAX_PENDING) {
      delete pending[keys[0]];
    }
    return undefined;
  }
  delete pending[key];
  const q: Quat = entry["/sim/payload/odom"].orientation;
  const p: Vec[] = [1, 2, 3, 4].map((i) => entry["/sim/drone_" + i + "/odom"].position);
  const d12 = toBody(q, sub(p[0], p[1]));
  const d34 = toBody(q, sub(p[2], p[3]));
  let dmin = Infinity;
  for (let i = 0; i < 4; i++) {
    for (let j = i + 1; j < 4; j++) {
      const d = sub(p[i], p[j]);
      dmin = Math.min(dmin, Math.sqrt(d.x * d.x + d.y * d.y + d.z * d.z));
    }
  }
  return {
    header: { stamp: msg.header.stamp, frame_id: "payload_frd" },
    err_12_m: Math.abs(Math.abs(d12.x) - r_x),
    err_34_m: Math.abs(Math.abs(d34.y) - r_y),
    min_drone_distance_m: dmin,
  };
}
