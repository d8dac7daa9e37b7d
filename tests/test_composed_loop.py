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

from std_msgs.msg import UInt64
from xytable_bag.recorder_node import RecorderNode
from xytable_bag.rig_io import topic_qos
from xytable_common.hot_path import HOUSEKEEPING_S
from xytable_common.qos import STREAM_QOS
from xytable_contract.topics import absolute, ENCODER_TOPIC, REFERENCE_REQUEST_TOPIC
from xytable_msgs.msg import EncoderSample


def _between_turns(node, turn_s: float, pub, messages: list, done) -> None:
    """``node`` (a HotPath's) matched by ``pub``; right after the executor's turn (the next in
    ``turn_s``) ``messages`` are published, then the node's HotPath is spun until ``done()``
    or 0.7 of a turn has passed: only what the loop serves between turns can act on them."""
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    end = time.monotonic() + 5.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.01)
    assert pub.get_subscription_count() >= 1, f'{node.get_name()} never matched the publisher'
    node.hot_path.spin_once(ex, timeout_s=0.005)        # the executor's turn
    start = time.monotonic()
    for msg in messages:
        pub.publish(msg)
    while time.monotonic() - start < 0.7 * turn_s and not done():
        node.hot_path.spin_once(ex, timeout_s=0.005)


def test_the_recorder_writes_at_its_poll_period_between_the_executors_turns(ros_env, tmp_path):
    topic = absolute(ENCODER_TOPIC)
    rclpy.init(args=['--ros-args', '-p', f'bag_path:={tmp_path / "bag"}',
                     '-p', 'poll_period_s:=0.01'], domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        rec = RecorderNode()
        peer = rclpy.create_node('recorder_poll_peer')
        pub = peer.create_publisher(EncoderSample, topic, topic_qos(topic))
        # only the poll's ticks can take them before the executor's next turn
        _between_turns(rec, HOUSEKEEPING_S, pub, [EncoderSample(sample=k) for k in range(20)],
                       lambda: False)
        assert rec.counts[topic] == 20, rec.counts
        rec.safe_stop()
        rec.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.shutdown()


def test_the_trajectory_serves_a_request_between_the_executors_turns(ros_env):
    # one-sample chunks: the horizon served is the request served, + 1 (with chunks of 100
    # any of the three requests would have passed the check below)
    rclpy.init(args=['--ros-args', '-p', 'sample_rate_hz:=200.0', '-p', 'lookahead_s:=1.0',
                     '-p', 'chunk_samples:=1'], domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        from xytable_control.trajectory_node import TrajectoryNode
        traj = TrajectoryNode()
        first = traj._next                          # the lookahead, published at start
        peer = rclpy.create_node('trajectory_request_peer')
        pub = peer.create_publisher(UInt64, REFERENCE_REQUEST_TOPIC, STREAM_QOS)
        # queued together: the newest is served
        _between_turns(traj, HOUSEKEEPING_S, pub, [UInt64(data=first + d) for d in (10, 50, 30)],
                       lambda: traj._next >= first + 51)
        assert traj._next == first + 51, (first, traj._next)    # request first + 50, no more
        traj.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.shutdown()
