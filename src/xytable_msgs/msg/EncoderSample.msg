# One reading of the rig's motor encoders, taken at a sample instant (hardware -> controller).
#
# Timing contract: the hardware samples the encoders at t_k = k * sample_period_ns and publishes
# this message immediately. A controller answers with an AmplifierSetpoint whose `sample` is k + 1;
# the hardware latches that setpoint at t_(k+1) and holds it until t_(k+2) (one sample of
# computation delay). Raw device units: no scaling is applied here.

uint8 STATUS_OK = 0          # amplifiers enabled, setpoints are being applied
uint8 STATUS_FAULT = 1       # watchdog or safety fault latched: current is zero until re-armed
uint8 STATUS_FINISHED = 2    # the hardware has stopped sampling (end of run); current is zero

std_msgs/Header header       # stamp = sample instant t_k on the sample clock; frame_id = rig name
uint64 sample                # sample index k, 0 at the first sample, +1 per sample period
uint32 sample_period_ns      # sample period Ts [ns]
int32 x_counts               # x-motor encoder position [counts]
int32 y_counts               # y-motor encoder position [counts]
uint8 status                 # one of STATUS_*
