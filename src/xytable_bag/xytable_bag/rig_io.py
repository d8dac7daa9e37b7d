"""The rig's topics as the recorder and the replay meet them: the message class of each type,
the QoS the contract's publishers offer on each topic (and its rosbags form for a bag's
offered_qos_profiles), and the recorder's readiness entries."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64
from xytable_common.qos import (CLOCK_QOS, DIAGNOSTICS_QOS, PARAMETER_CHANGES_QOS, REFERENCE_QOS,
                                RUN_END_QOS, STREAM_QOS)
from xytable_contract.topics import (CLOCK_TOPIC, DIAGNOSTICS_TOPIC, PARAMETER_CHANGES_TOPIC,
                                     PATH_TOPIC, REFERENCE_TOPIC, RUN_END_TOPIC)
from xytable_common.node_utils import ConfigError
from xytable_contract.topics import absolute
from xytable_msgs.msg import (AmplifierSetpoint, ControllerState, EncoderSample,
                              ParameterChange, PlantTruth, ReferenceChunk)

MSG_CLASSES = {
    'rosgraph_msgs/msg/Clock': Clock, 'diagnostic_msgs/msg/DiagnosticArray': DiagnosticArray,
    'xytable_msgs/msg/EncoderSample': EncoderSample,
    'xytable_msgs/msg/AmplifierSetpoint': AmplifierSetpoint,
    'xytable_msgs/msg/PlantTruth': PlantTruth, 'xytable_msgs/msg/ReferenceChunk': ReferenceChunk,
    'xytable_msgs/msg/ControllerState': ControllerState, 'std_msgs/msg/UInt64': UInt64,
    'xytable_msgs/msg/ParameterChange': ParameterChange,
    'sensor_msgs/msg/JointState': JointState, 'geometry_msgs/msg/PointStamped': PointStamped,
    'nav_msgs/msg/Path': Path,
}
_ZERO = QosTime(0, 0)


def rosbags_qos(profile) -> Qos:
    """rclpy QoSProfile -> rosbags Qos (for the bag's offered_qos_profiles)."""
    return Qos(QosHistory(int(profile.history)), int(profile.depth),
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               _ZERO, _ZERO, QosLiveliness.AUTOMATIC, _ZERO, False)


def topic_qos(topic: str):
    """The QoS the rig's publishers offer on a topic (the contract)."""
    if topic == absolute(REFERENCE_TOPIC):
        return REFERENCE_QOS
    if topic == DIAGNOSTICS_TOPIC:
        return DIAGNOSTICS_QOS
    if topic == CLOCK_TOPIC:
        return CLOCK_QOS
    if topic in (absolute(RUN_END_TOPIC), absolute(PATH_TOPIC)):
        return RUN_END_QOS
    if topic == absolute(PARAMETER_CHANGES_TOPIC):
        return PARAMETER_CHANGES_QOS
    return STREAM_QOS


def parse_expect(entries) -> dict:
    """``['/table/encoder', '/diagnostics=2']`` -> {topic: publishers required}."""
    expect = {}
    for entry in entries:
        if not entry:
            continue
        topic, _, count = entry.partition('=')
        try:
            expect[topic] = int(count) if count else 1
        except ValueError:
            raise ConfigError(f'xytable_recorder: wait_for_publishers entry {entry!r}: COUNT must '
                              'be an integer, e.g. /diagnostics=2') from None
    return expect
