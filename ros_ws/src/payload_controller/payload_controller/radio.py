"""What the payload's computer radios to each drone (pure; no ROS): one
payload_msgs/PayloadRadio per drone per payload sample (docs/realtime.md)."""
import numpy as np
from payload_common import frames
from payload_common import wire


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


class RadioPackers:
    """The four radio messages of one payload sample as CDR bytes: the bytes of
    ``wire.PAYLOAD_RADIO.encode(radio_values(...))`` for drones 1..4 from packers built
    once (``wire.Codec.packer``: the frame id and the drone index constant, one ``struct``
    call per message, no dict)."""

    def __init__(self) -> None:
        self._packs = [wire.PAYLOAD_RADIO.packer({'frame_id': frames.WORLD_NED,
                                                  'drone_index': i}) for i in range(1, 5)]

    def encode(self, state: dict, links, seq: int) -> list:
        """:func:`radio_values` of ``state`` and each of the four ``links`` (drones 1..4),
        encoded."""
        sample = (state['position'], state['orientation'], state['velocity_world'],
                  state['acceleration_world'], state['angular_velocity_body'],
                  state['angular_acceleration_body'])
        sec, nanosec, step, seq = state['sec'], state['nanosec'], state['step'], int(seq)
        return [pack(sec, nanosec, seq, step, *sample, floats(link.q_des_world),
                     floats(link.dq_des_world), link.force_des)
                for pack, link in zip(self._packs, links)]


def floats(values):
    """A float array's values as the encoder packs them (a sequence of floats as it is)."""
    return values.tolist() if type(values) is np.ndarray else values
