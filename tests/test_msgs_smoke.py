"""Every xytable message type crosses DDS between two real processes and comes back equal."""
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def _samples():
    import xytable_msgs.msg as M
    enc = M.EncoderSample(sample=12, sample_period_ns=5_000_000, x_counts=-12345, y_counts=678,
                          status=M.EncoderSample.STATUS_OK)
    enc.header.stamp.sec, enc.header.frame_id = 3, 'xytable'
    sp = M.AmplifierSetpoint(sample=13, x_da=-2048, y_da=2047)
    ref = M.ReferenceSample(sample=7, position=[0.8, 0.6], velocity=[0.1, -0.2],
                            acceleration=[1.0, 2.0], phase=M.ReferenceSample.PHASE_PATH, cycle=2)
    chunk = M.ReferenceChunk(sample_period_ns=5_000_000, total_samples=3000, samples=[ref, ref])
    st = M.ControllerState(sample=12, mode=M.ControllerState.MODE_ADAPTIVE, friction_model='full',
                           direction_dependent=True, parameters=np.arange(18, dtype=float),
                           da_command=[1, -1], saturated=[True, False], cycle=2)
    truth = M.PlantTruth(sample=12, position=[0.8, 0.7], velocity=[0.0, 0.1],
                         friction_force=[45.0, -12.5], stuck=[True, False], da_applied=[3, 4])
    return {'EncoderSample': enc, 'AmplifierSetpoint': sp, 'ReferenceSample': ref,
            'ReferenceChunk': chunk, 'ControllerState': st, 'PlantTruth': truth}


def test_each_message_type_round_trips_through_dds(ros_env):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    echo = subprocess.Popen([sys.executable, os.path.join(HERE, 'helpers', 'echo_node.py'), '30'],
                            env=ros_env)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('xytable_smoke_test')
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        samples = _samples()
        got = {}
        pubs = {}
        for name, msg in samples.items():
            pubs[name] = node.create_publisher(type(msg), f'smoke/{name}', qos)
            node.create_subscription(type(msg), f'smoke/{name}/echo',
                                     lambda m, n=name: got.setdefault(n, m), qos)
        deadline = time.monotonic() + 25.0
        while len(got) < len(samples) and time.monotonic() < deadline:
            for name, msg in samples.items():       # keep sending until echoed (handshake)
                if name not in got and pubs[name].get_subscription_count() > 0:
                    pubs[name].publish(msg)
            rclpy.spin_once(node, timeout_sec=0.1)
        assert set(got) == set(samples), f'not echoed: {set(samples) - set(got)}'
        for name, msg in samples.items():
            assert serialize_message(got[name]) == serialize_message(msg), name
        node.destroy_node()
    finally:
        rclpy.shutdown()
        echo.terminate()
        echo.wait(10)
