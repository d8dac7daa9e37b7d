# A block of consecutive reference samples, streamed ahead of the sample clock so that the
# controller always holds the reference for the sample it computes.

std_msgs/Header header       # stamp = time of publication on the sample clock
uint32 sample_period_ns      # sample period Ts the reference was generated for [ns]
uint64 total_samples         # number of samples in the whole trajectory (last index + 1)
ReferenceSample[] samples    # consecutive samples, ascending `sample`
