"""Status codes and ranges of the contract (the message constants repeat them; a test checks
that they agree)."""

# xytable_msgs/EncoderSample.status
ENCODER_OK = 0          # amplifiers enabled, setpoints are being applied
ENCODER_FAULT = 1       # watchdog or safety fault latched: current is zero until re-armed
ENCODER_FINISHED = 2    # the hardware has stopped sampling (end of run); current is zero

# The sample rates the rig supports [Hz], and the default (the paper's Ts = 5 ms).
SAMPLE_RATE_MIN_HZ = 100.0
SAMPLE_RATE_MAX_HZ = 2000.0
DEFAULT_SAMPLE_RATE_HZ = 200.0
