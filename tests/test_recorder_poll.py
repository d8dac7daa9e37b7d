"""The recorder's poll is a tick of its HotPath (xytable_common.hot_path.HotPath.every), not an
executor timer. In a composed rig the one loop gives the executor its turn every 50 ms
(HOUSEKEEPING_S); as a timer the poll waited for that turn, the hardware ran its 400 samples
ahead (recorder_lag_limit) and waited, and composed lockstep at 1 kHz stopped at 8000
samples/s, whatever the engines. The bench's composed rounds measure the rate."""
from __future__ import annotations

import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from xytable_bag.recorder_node import HOUSEKEEPING_S, RecorderNode
from xytable_bag.rig_io import topic_qos
from xytable_contract.topics import absolute, ENCODER_TOPIC
from xytable_msgs.msg import EncoderSample


def test_the_recorder_writes_at_its_poll_period_between_the_executors_turns(ros_env, tmp_path):
    topic = absolute(ENCODER_TOPIC)
    rclpy.init(args=['--ros-args', '-p', f'bag_path:={tmp_path / "bag"}',
                     '-p', 'poll_period_s:=0.01'], domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        rec = RecorderNode()
        peer = rclpy.create_node('recorder_poll_peer')
        pub = peer.create_publisher(EncoderSample, topic, topic_qos(topic))
        ex = SingleThreadedExecutor()
        ex.add_node(rec)
        end = time.monotonic() + 5.0
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.01)
        assert pub.get_subscription_count() >= 1, 'the recorder never matched the publisher'
        rec.hot_path.spin_once(ex, timeout_s=0.005)     # the executor's turn: next in 50 ms
        start = time.monotonic()
        for k in range(20):
            pub.publish(EncoderSample(sample=k))
        # well inside the executor's next turn: only the poll's ticks can take them
        while time.monotonic() - start < 0.7 * HOUSEKEEPING_S:
            rec.hot_path.spin_once(ex, timeout_s=0.005)
        assert rec.counts[topic] == 20, rec.counts
        rec.safe_stop()
        rec.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.shutdown()
