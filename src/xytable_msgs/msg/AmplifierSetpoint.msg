# Current setpoints for the two amplifiers (controller -> hardware), in DA-converter counts.
#
# `sample` names the sample instant from which the setpoint is applied: the answer to
# EncoderSample k carries sample = k + 1. The hardware applies it over [t_(k+1), t_(k+2)).
# A setpoint that arrives after t_(k+1) is late: real hardware then applies it from the next
# sample instant on. Values outside [da_min, da_max] of the converter are rejected, not clipped.

std_msgs/Header header       # stamp = the sample instant t_k of the encoder sample it answers
uint64 sample                # sample index from which this setpoint applies (k + 1)
int32 x_da                   # x amplifier setpoint [DA counts]
int32 y_da                   # y amplifier setpoint [DA counts]
