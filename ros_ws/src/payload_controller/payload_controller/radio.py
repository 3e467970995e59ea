"""What the payload's computer radios to each drone (pure; no ROS): one
payload_msgs/PayloadRadio per drone per payload sample (docs/realtime.md)."""
from payload_common import frames


def radio_values(state: dict, link, index: int, seq: int) -> dict:
    """Fields of the radio message to drone ``index`` for ``wire.PAYLOAD_RADIO.encode``.

    Parameters
    ----------
    state : dict
        The decoded PayloadState sample the set-point was computed from: its stamp, step
        and what the payload transmits (pose, velocity, acceleration, angular velocity and
        acceleration; paper Sec. III, Remark 5) go out unchanged.
    link : payload_control link output
        ``q_des_world`` [-], ``dq_des_world`` [1/s] (world_ned), ``force_des`` [N].
    index : int
        Drone 1..4.
    seq : int
        Sequence number of this drone's radio messages.
    """
    return {'sec': state['sec'], 'nanosec': state['nanosec'], 'frame_id': frames.WORLD_NED,
            'seq': int(seq), 'step': state['step'], 'drone_index': int(index),
            'position': state['position'], 'orientation': state['orientation'],
            'velocity_world': state['velocity_world'],
            'acceleration_world': state['acceleration_world'],
            'angular_velocity_body': state['angular_velocity_body'],
            'angular_acceleration_body': state['angular_acceleration_body'],
            'q_des_world': link.q_des_world, 'dq_des_world': link.dq_des_world,
            'force_des': link.force_des}
