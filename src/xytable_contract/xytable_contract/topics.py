"""Topic names of the hardware contract (docs/hardware_contract.md)."""

ENCODER_TOPIC = 'table/encoder'            # xytable_msgs/EncoderSample, hardware -> controller
SETPOINT_TOPIC = 'table/setpoint'          # xytable_msgs/AmplifierSetpoint, controller -> hardware
TRUTH_TOPIC = 'table/truth'                # xytable_msgs/PlantTruth, emulator only (analysis)
REFERENCE_TOPIC = 'trajectory/reference'   # xytable_msgs/ReferenceChunk, trajectory -> controller
CONTROLLER_STATE_TOPIC = 'controller/state'  # xytable_msgs/ControllerState
CLOCK_TOPIC = '/clock'                     # rosgraph_msgs/Clock, the sample clock in lockstep
DIAGNOSTICS_TOPIC = '/diagnostics'         # diagnostic_msgs/DiagnosticArray
RECORDER_PROGRESS_TOPIC = 'recorder/progress'  # std_msgs/UInt64: last encoder sample recorded
# std_msgs/UInt64, controller -> hardware: the run's length in samples. The hardware finishes
# (zero current, a FINISHED sample) when its sample index reaches it, as with its own
# max_samples; the controller learns it from the reference (ReferenceChunk.total_samples).
RUN_END_TOPIC = 'table/run_end'
# xytable_msgs/ParameterChange, any node with tunable parameters: a change made during the run
# and the sample it took effect at (recorded)
PARAMETER_CHANGES_TOPIC = 'parameter_changes'
# std_msgs/Bool, hardware -> the graph (transient local): the sample clock is held (lockstep
# ~/pause, ~/step, or the hardware inactive) and a silent hardware is not a lost one. Not
# recorded: a paused run's bag is the bag of the run never paused.
PAUSED_TOPIC = 'table/paused'
# lifecycle_msgs/TransitionEvent, the managed hardware -> the controller: its ~/transition_event
# (the hardware's node name is xytable_hw_sim, codes.HARDWARE_NODE); one that leaves 'active'
# held zero current, and the controller re-enters the reference once commanding again
HARDWARE_TRANSITION_TOPIC = 'xytable_hw_sim/transition_event'
# Standard messages beside the contract's, for tools that do not know xytable_msgs (Foxglove,
# PlotJuggler, RViz), decimated (the controller's standard_rate_hz), SI:
JOINT_STATES_TOPIC = 'joint_states'        # sensor_msgs/JointState, axes x and y: measured
#                                            position [m], estimated velocity [m/s], applied
#                                            force [N]
POSITION_TOPIC = 'table/position'          # geometry_msgs/PointStamped, measured position [m]
REFERENCE_POINT_TOPIC = 'trajectory/reference_point'   # geometry_msgs/PointStamped [m]
PATH_TOPIC = 'trajectory/path'             # nav_msgs/Path, the whole reference, once per run
STANDARD_TOPICS = (JOINT_STATES_TOPIC, POSITION_TOPIC, REFERENCE_POINT_TOPIC, PATH_TOPIC)


def run_length(max_samples: int, run_end: int | None) -> int:
    """The sample at which the hardware finishes: the sooner of its own ``max_samples`` (0:
    none) and the run end the controller said (None: not said); 0 = no end."""
    ends = [int(v) for v in (max_samples, run_end) if v]
    return min(ends) if ends else 0


def run_end_reason(end: int, max_samples: int) -> str:
    """Why the hardware finishes at ``end`` (its own cap, or the run end it was told)."""
    return 'reached max_samples' if end == max_samples else 'end of the run'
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
    absolute(RUN_END_TOPIC): 'std_msgs/msg/UInt64',
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
    DIAGNOSTICS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    absolute(PARAMETER_CHANGES_TOPIC): 'xytable_msgs/msg/ParameterChange',
    absolute(JOINT_STATES_TOPIC): 'sensor_msgs/msg/JointState',
    absolute(POSITION_TOPIC): 'geometry_msgs/msg/PointStamped',
    absolute(REFERENCE_POINT_TOPIC): 'geometry_msgs/msg/PointStamped',
    absolute(PATH_TOPIC): 'nav_msgs/msg/Path',
}
