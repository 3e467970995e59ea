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
    """``[(topic, t_ns, cdr bytes)]`` of the flight's scene steps, in time order.

    All scenes at once (:func:`payload_common.scene.actual_marker_rows` and
    :func:`~payload_common.scene.desired_marker_rows`, encoded by
    :func:`payload_common.scene_cdr.encode_marker_arrays` and
    :func:`~payload_common.scene_cdr.encode_tf_messages`): the same bytes as the graph's
    per-step functions give for each step (``tests/test_scene_bags.py``)."""
    cfg = scene.SceneConfig.from_params(flat)
    steps = scene_steps(log.steps, flat)
    if not steps:
        return []
    ref_cfg = ctrl_config.build(flat)[0].reference
    dt_ns = dt_ns_from_rate(flat['rate_hz'])
    k = np.asarray(steps)
    t_ns = np.asarray(log.t_ns)[k].astype(np.int64)
    pos, quat = np.asarray(log.pos)[k], np.asarray(log.quat)[k]
    drone_pos, drone_quat = np.asarray(log.drone_pos)[k], np.asarray(log.drone_quat)[k]
    trails = [scene.trail_from_positions(cfg, dt_ns, pos, j) for j in range(len(steps))]
    windows = scene.reference_windows(lambda t: reference.sample(ref_cfg, t).pos_world,
                                      len(steps), dt_ns, cfg)
    tf = scene_cdr.encode_tf_messages(
        *scene.truth_transform_rows(pos, quat, drone_pos, drone_quat), t_ns)
    actual = scene_cdr.encode_marker_arrays(
        scene.actual_marker_rows(cfg, pos, quat, drone_pos, drone_quat, trails), t_ns)
    desired = scene_cdr.encode_marker_arrays(
        scene.desired_marker_rows(cfg, pos, quat, np.asarray(log.q_des)[k],
                                  np.asarray(log.ref_pos)[k], windows), t_ns)
    out = []
    for j, t in enumerate(t_ns.tolist()):
        out += [(TF, t, tf[j]), (SCENE, t, actual[j]), (SCENE, t, desired[j])]
    return out
