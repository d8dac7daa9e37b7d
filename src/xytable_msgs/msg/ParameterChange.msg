# A tunable parameter changed while the run went (ros2 param set, the parameter services),
# recorded with the sample from which it took effect.
std_msgs/Header header   # stamp: the time of that sample (the sample clock)
uint64 sample            # the first sample whose handling used the new value
string node              # the node's fully qualified name
string name              # the parameter
string value             # its new value (YAML)
string previous          # its value before (YAML)
