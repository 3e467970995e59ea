"""The recorder's SIGINT/SIGTERM: a signal between taking messages and writing them loses
nothing.

With rclpy's handler Python raised KeyboardInterrupt wherever the recorder's main thread was;
once between taking a message from DDS and writing it, and the bag of a fresh-clone CI run
had one step missing in the middle (tests/test_bag_robustness.py). The recorder's own handler
(payload_bringup.recorder_node, module doc) only asks it to stop.
"""
import os
import signal
import time

import pytest

N_MESSAGES = 40


def _wait(predicate, timeout_s: float, what: str, spin) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, what
        spin()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_during_a_write_loses_no_message(rclpy_context, tmp_path, sig, monkeypatch):
    rclpy = pytest.importorskip('rclpy')
    from rclpy.parameter import Parameter
    from payload_bringup.recorder_node import RecorderNode
    from payload_common.ros.node_runtime import stop_on_signals
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    from std_msgs.msg import String

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    bag = tmp_path / 'bag'
    pub_node = rclpy.create_node('talker', context=rclpy_context)
    try:
        rec = stop_on_signals(RecorderNode(context=rclpy_context, parameter_overrides=[
            Parameter('bag_path', value=str(bag)),
            Parameter('topics', value=['/chatter:std_msgs/msg/String']),
            Parameter('discover', value=False)]))
        qos = rclpy.qos.QoSProfile(depth=1000, reliability=rclpy.qos.ReliabilityPolicy.RELIABLE)
        pub = pub_node.create_publisher(String, '/chatter', qos)
        sub = rec._subs['/chatter']
        _wait(lambda: sub.get_publisher_count() > 0 and pub.get_subscription_count() > 0,
              20.0, 'the recorder never matched the talker', lambda: time.sleep(0.05))
        for k in range(N_MESSAGES):
            pub.publish(String(data=str(k)))
        # A poll takes what is queued, then writes it as one batch (mcap_append): the signal
        # arrives between the two, with messages taken from DDS and not yet in the bag.
        from payload_bringup import mcap_append
        assert rec._appender is not None          # the recorder's own (batch) path
        write, calls = mcap_append.write_messages, []

        def write_with_a_signal(writer, appender, messages, t_ns):
            if messages and not calls:
                calls.append(len(messages))
                os.kill(os.getpid(), sig)
                t_end = time.monotonic() + 0.05     # Python bytecode: the handler runs here
                while time.monotonic() < t_end:
                    pass
            write(writer, appender, messages, t_ns)

        monkeypatch.setattr(mcap_append, 'write_messages', write_with_a_signal)
        got = []
        _wait(lambda: rec.count >= N_MESSAGES, 20.0,
              f'recorded {rec.count} of {N_MESSAGES}', lambda: (rec._poll(), time.sleep(0.01)))
        assert calls and calls[0] >= 1
        assert rec.done and rec.stop_signal == signal.Signals(sig).name
        rec.close()
        rec.destroy_node()
        store = get_typestore(Stores.ROS2_JAZZY)
        with Reader(bag) as reader:
            for conn, _ts, data in reader.messages():
                got.append(int(store.deserialize_cdr(data, conn.msgtype).data))
            assert reader.message_count == N_MESSAGES
        assert got == list(range(N_MESSAGES))
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
        pub_node.destroy_node()
