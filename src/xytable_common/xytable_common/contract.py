"""Topic names and QoS profiles of the xytable hardware contract (one place for all nodes).

Names are relative so that a namespace (``__ns:=/rig2``) moves a whole rig; /clock and
/diagnostics are global by ROS convention.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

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

# Per-sample streams: reliable and deep. A reader starved of CPU can drop samples at the
# transport; the writer repairs them from its history only if they are still in it when the
# reader's negative acknowledgement comes (Fast DDS heartbeats every few seconds), so the
# history covers several seconds of the fastest lockstep rate.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# Reference chunks are published ahead of time; late joiners get what was already sent.
REFERENCE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
# Realtime inputs of the control loop: the newest sample wins, best effort (as sensor data
# QoS). A controller that falls behind acts on the newest encoder sample, never on a backlog
# (the dropped ones are bridged by its Kalman prediction), and a sample lost in transport is
# lost, never repaired late: a reliable reader holds back newer samples until a lost one is
# repaired, which stalled the loop for 50 ms in our runs and tripped the watchdog. The
# amplifier stage keeps a few setpoints so that two arriving together are both latched at
# their instants. Publishers stay reliable with their deep history: the recorder's reliable
# subscriptions still get everything.
REALTIME_ENCODER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                  reliability=ReliabilityPolicy.BEST_EFFORT,
                                  durability=DurabilityPolicy.VOLATILE)
REALTIME_SETPOINT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4,
                                   reliability=ReliabilityPolicy.BEST_EFFORT,
                                   durability=DurabilityPolicy.VOLATILE)
