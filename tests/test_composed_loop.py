"""What a composed rig's one loop serves between the executor's turns, which come every 50 ms
(HotPath housekeeping): the recorder's poll (a HotPath tick) and the trajectory's reference
requests (a HotPath subscription). As an executor timer the poll waited for the turn, the
hardware ran its 400 samples ahead (recorder_lag_limit) and waited, and composed lockstep at
1 kHz stopped at 8000 samples/s whatever the engines; as an executor subscription the requests
waited for it too, and composed lockstep at 200 Hz ran at the reference horizon's 200 samples
a turn, 4000 samples/s. The bench's composed runs measure the rates."""
from __future__ import annotations

import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from xytable_bag.recorder_node import HOUSEKEEPING_S, RecorderNode
from xytable_bag.rig_io import topic_qos
from xytable_common.qos import STREAM_QOS
from xytable_contract.topics import absolute, ENCODER_TOPIC
from std_msgs.msg import UInt64
from xytable_contract.topics import REFERENCE_REQUEST_TOPIC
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


def test_the_trajectory_serves_a_request_between_the_executors_turns(ros_env):
    rclpy.init(args=['--ros-args', '-p', 'sample_rate_hz:=200.0', '-p', 'lookahead_s:=1.0'],
               domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        from xytable_control.trajectory_node import HOUSEKEEPING_S as TURN, TrajectoryNode
        traj = TrajectoryNode()
        first = traj._next                          # the lookahead, published at start
        peer = rclpy.create_node('trajectory_request_peer')
        pub = peer.create_publisher(UInt64, REFERENCE_REQUEST_TOPIC, STREAM_QOS)
        ex = SingleThreadedExecutor()
        ex.add_node(traj)
        end = time.monotonic() + 5.0
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.01)
        assert pub.get_subscription_count() >= 1, 'the trajectory never matched the publisher'
        traj.hot_path.spin_once(ex, timeout_s=0.005)    # the executor's turn: next in 50 ms
        start = time.monotonic()
        for k in (first + 10, first + 50, first + 30):      # queued: the newest is served
            pub.publish(UInt64(data=k))
        while time.monotonic() - start < 0.7 * TURN and traj._next == first:
            traj.hot_path.spin_once(ex, timeout_s=0.005)
        assert traj._next > first + 50, (first, traj._next)
        traj.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.shutdown()
