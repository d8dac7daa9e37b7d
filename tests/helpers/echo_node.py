"""Echo node for the DDS smoke test: republishes every xytable message type it receives on
``smoke/<Type>`` to ``smoke/<Type>/echo``. Exits after ``--seconds``."""
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
import xytable_msgs.msg as M

TYPES = ['EncoderSample', 'AmplifierSetpoint', 'ReferenceSample', 'ReferenceChunk',
         'ControllerState', 'PlantTruth']


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    rclpy.init()
    node = rclpy.create_node('xytable_smoke_echo')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {}
    for name in TYPES:
        cls = getattr(M, name)
        pubs[name] = node.create_publisher(cls, f'smoke/{name}/echo', qos)
        node.create_subscription(cls, f'smoke/{name}', lambda m, n=name: pubs[n].publish(m), qos)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
