"""The QoS profiles of the xytable hardware contract (they need rclpy; the contract's topic
names, codes and protocol are the pure package ``xytable_contract``)."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def _profile(depth: int, reliability=ReliabilityPolicy.RELIABLE,
             durability=DurabilityPolicy.VOLATILE) -> QoSProfile:
    """A keep-last profile of ``depth`` (reliable and volatile unless said)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


# Per-sample streams: reliable and deep. A reader starved of CPU can drop samples at the
# transport; the writer repairs them from its history only if they are still in it when the
# reader's negative acknowledgement comes (after the writer's next heartbeat: 50 ms with the
# packaged transport profile, 3 s with Fast DDS's own default, xytable_common.transport), so
# the history covers several seconds of the fastest lockstep rate.
STREAM_QOS = _profile(10000)
# Reference chunks are published ahead of time; late joiners get what was already sent.
REFERENCE_QOS = _profile(200, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The run's length: said once, kept for a hardware that joins later.
RUN_END_QOS = _profile(1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Parameter changes during a run: few, each kept for a recorder or a tool that joins later.
PARAMETER_CHANGES_QOS = _profile(1000, durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = _profile(100)
CLOCK_QOS = _profile(10000)
# Realtime inputs of the control loop: the newest sample wins, best effort (as sensor data
# QoS). A controller that falls behind acts on the newest encoder sample, never on a backlog,
# and a sample lost in transport is lost, never repaired late: a reliable reader holds back
# newer samples until a lost one is repaired, a stall longer than the realtime watchdog
# allows (setpoint_timeout_s, 50 ms). The encoder history is a stall deep (32 samples: 32 ms
# at 1 kHz, 160 ms at 200 Hz) and handed to the controller whole: after a host stall it acts
# on the newest sample and its Kalman filter takes the measurements of the older ones (a
# shallower history would drop them, and a stall of a few samples would become a gap longer
# than max_bridged_samples: zero output). The amplifier stage keeps a few setpoints so that two arriving together are
# both latched at their instants. Publishers stay reliable with their deep history: the
# recorder's reliable subscriptions still get everything.
REALTIME_ENCODER_QOS = _profile(32, ReliabilityPolicy.BEST_EFFORT)
REALTIME_SETPOINT_QOS = _profile(4, ReliabilityPolicy.BEST_EFFORT)
