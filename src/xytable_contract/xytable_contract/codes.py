"""Status codes and ranges of the contract (the message constants repeat them; a test checks
that they agree)."""

# xytable_msgs/EncoderSample.status
ENCODER_OK = 0          # amplifiers enabled, setpoints are being applied
ENCODER_FAULT = 1       # watchdog or safety fault latched: current is zero until re-armed
ENCODER_FINISHED = 2    # the hardware has stopped sampling (end of run); current is zero

# xytable_msgs/ControllerState.status
CONTROLLER_OK = 0       # the control law's output is applied
CONTROLLER_HOLD = 1     # bad or missing input: a safe (zero) output is being held
CONTROLLER_STOPPED = 2  # the hardware reported a fault or the end of the run

# xytable_msgs/ReferenceSample.phase
REFERENCE_RUN_IN = 0    # smooth run-in from rest onto the path
REFERENCE_PATH = 1      # on the periodic path of eq. (8)
REFERENCE_HOLD = 2      # holding the end point at rest

# xytable_msgs/ControllerState.mode of the identification node, and its phases (the
# ControllerState.phase field in that mode; xytable_control.identification runs them)
CONTROLLER_MODE_IDENTIFY = 3
IDENTIFY_PHASE_HOLD = 0     # PD holding a fixed position
IDENTIFY_PHASE_MOVE = 1     # PD tracking the accelerating / decelerating part of a stroke
IDENTIFY_PHASE_CRUISE = 2   # PD tracking the constant-velocity part of a stroke
IDENTIFY_PHASE_FORCE = 3    # constant DA level, open loop
IDENTIFY_PHASE_BRAKE = 4    # PD tracking the stop after a constant-DA stroke
IDENTIFY_PHASE_NAMES = ('hold', 'move', 'cruise', 'force', 'brake')
# The identification node's name: its parameters key the run description in the bag.
IDENTIFY_NODE = 'xytable_identify'
FRF_NODE = 'xytable_frf'           # the frequency-response experiment, in the controller's place

# The hardware side's node name (the emulator and the driver: a drop-in for each other) and
# the name of its /diagnostics status.
HARDWARE_NODE = 'xytable_hw_sim'
HARDWARE_STATUS = HARDWARE_NODE + ': amplifiers'
# The keys of that status both implementations report (docs/hardware_contract.md; each adds
# its own): where the run is, the counters of what went wrong, and the latched fault.
HARDWARE_COUNTERS = ('late', 'missing', 'saturated', 'rejected', 'overruns', 'faults')
HARDWARE_KEYS = ('sample', 'max_samples', 'clock_mode', 'samples', *HARDWARE_COUNTERS, 'fault',
                 'fault_reason', 'lifecycle', 'segments', 'segment_starts', 'recorder_holds')

# The run's description in a bag directory (written at the start, kept through a crash).
RUN_INFO_FILE = 'xytable_run.yaml'
# What the recorder had on disk at its last flush (messages per topic, log-time span), updated
# every flush_period_s and at the close: what ./xytable repair measures its recovery against.
RECORDER_PROGRESS_FILE = 'recorder_progress.yaml'

# The sample rates the rig supports [Hz], and the default (the paper's Ts = 5 ms).
SAMPLE_RATE_MIN_HZ = 100.0
SAMPLE_RATE_MAX_HZ = 2000.0
DEFAULT_SAMPLE_RATE_HZ = 200.0
