"""``/tf`` and ``/viz/scene`` of an in-process flight, as the graph publishes them (no ROS).

The in-process bag writer (:func:`payload_bringup.bagwrite.write_flight`) adds these to
every bag, so that a bag of ``./fly --mode inprocess`` holds the same scene as one of the
graph: at every scene step (``k % viz.period_steps == 0``, :mod:`payload_common.scene`)

- ``/tf`` tf2_msgs/TFMessage: world_ned -> payload_frd and -> drone_<i>/base_link_frd
  (ground truth), what the simulator publishes;
- ``/viz/scene`` visualization_msgs/MarkerArray, the simulator's ground-truth part (payload,
  joints, links, drones with rotors, trail) and then the controller's desired part
  (desired links, reference and reference window), two messages as in the graph.

The controller draws the desired links from the payload pose it measures; the flight log
holds the true pose, which is the measured one (bit for bit) while the payload sensor
noises are zero (their default, ``noise.payload_*``); with payload noise the in-process
desired links start at the true joints instead.
"""
from __future__ import annotations

import numpy as np
from payload_common import reference, scene, scene_cdr, topics
from payload_common.lockstep import dt_ns_from_rate
from payload_controller import config as ctrl_config

TF, SCENE = topics.TF, topics.SCENE
TYPES = {name: topics.topic(name).type for name in (TF, SCENE)}


def scene_steps(n: int, flat: dict) -> list:
    """The scene steps among steps ``0 .. n-1`` (``k % viz.period_steps == 0``)."""
    cfg = scene.SceneConfig.from_params(flat)
    return [k for k in range(int(n)) if cfg.is_scene_step(k)]


def scene_messages(log, flat: dict) -> list:
    """``[(topic, t_ns, cdr bytes)]`` of the flight's scene steps, in time order."""
    cfg = scene.SceneConfig.from_params(flat)
    ref_cfg = ctrl_config.build(flat)[0].reference
    dt_ns = dt_ns_from_rate(flat['rate_hz'])
    steps = scene_steps(log.steps, flat)
    positions = np.asarray(log.pos)[steps]
    window = scene.ReferenceWindow(lambda t: reference.sample(ref_cfg, t).pos_world, dt_ns,
                                   cfg)
    out = []
    for j, k in enumerate(steps):
        t_ns = int(log.t_ns[k])
        tfs = scene.truth_transforms(log.pos[k], log.quat[k], log.drone_pos[k],
                                     log.drone_quat[k])
        actual = scene.actual_markers(cfg, log.pos[k], log.quat[k], log.drone_pos[k],
                                      log.drone_quat[k],
                                      scene.trail_from_positions(cfg, dt_ns, positions, j))
        desired = scene.desired_markers(cfg, log.pos[k], log.quat[k], log.q_des[k],
                                        log.ref_pos[k], window(k))
        out += [(TF, t_ns, scene_cdr.encode_tf_message(tfs, t_ns)),
                (SCENE, t_ns, scene_cdr.encode_marker_array(actual, t_ns)),
                (SCENE, t_ns, scene_cdr.encode_marker_array(desired, t_ns))]
    return out
