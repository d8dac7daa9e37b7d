"""Topic names of the hardware contract (docs/hardware_contract.md)."""

ENCODER_TOPIC = 'table/encoder'            # xytable_msgs/EncoderSample, hardware -> controller
SETPOINT_TOPIC = 'table/setpoint'          # xytable_msgs/AmplifierSetpoint, controller -> hardware
TRUTH_TOPIC = 'table/truth'                # xytable_msgs/PlantTruth, emulator only (analysis)
REFERENCE_TOPIC = 'trajectory/reference'   # xytable_msgs/ReferenceChunk, trajectory -> controller
CONTROLLER_STATE_TOPIC = 'controller/state'  # xytable_msgs/ControllerState
CLOCK_TOPIC = '/clock'                     # rosgraph_msgs/Clock, the sample clock in lockstep
DIAGNOSTICS_TOPIC = '/diagnostics'         # diagnostic_msgs/DiagnosticArray
RECORDER_PROGRESS_TOPIC = 'recorder/progress'  # std_msgs/UInt64: last encoder sample recorded
# std_msgs/UInt64, controller -> trajectory: publish the reference up to this sample index;
# REFERENCE_DONE says the run is over.
REFERENCE_REQUEST_TOPIC = 'trajectory/request'
REFERENCE_DONE = 2**64 - 1


def absolute(topic: str, namespace: str = '') -> str:
    """The topic's absolute name (as a bag stores it) in a namespace ('' = the root)."""
    if topic.startswith('/'):
        return topic
    ns = namespace.rstrip('/')
    return f'{ns}/{topic}' if ns.startswith('/') else f'/{ns + "/" if ns else ""}{topic}'


# The rig's recorded topics (absolute names) and their message types.
RIG_TOPIC_TYPES = {
    absolute(ENCODER_TOPIC): 'xytable_msgs/msg/EncoderSample',
    absolute(SETPOINT_TOPIC): 'xytable_msgs/msg/AmplifierSetpoint',
    absolute(TRUTH_TOPIC): 'xytable_msgs/msg/PlantTruth',
    absolute(REFERENCE_TOPIC): 'xytable_msgs/msg/ReferenceChunk',
    absolute(CONTROLLER_STATE_TOPIC): 'xytable_msgs/msg/ControllerState',
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
    DIAGNOSTICS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
}
