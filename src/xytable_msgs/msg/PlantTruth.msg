# The emulator's true state at a sample instant. For analysis only: a controller never
# subscribes to this topic, and real hardware does not publish it.

std_msgs/Header header       # stamp = sample instant t_k on the sample clock
uint64 sample                # sample index k
float64[2] position          # true [x, y] position z(t_k) [m]
float64[2] velocity          # true [x, y] velocity [m/s]
float64[2] friction_force    # Coulomb + periodic + viscous friction W + V over [t_(k-1), t_k), at its end [N]
float64[2] disturbance_force # torque-ripple force 2 a_n (rand - 0.5) held over [t_(k-1), t_k) [N]
float64[2] motor_force       # amplifier force u / K applied over [t_(k-1), t_k) [N]
int32[2] da_applied          # setpoint applied over [t_(k-1), t_k) [DA counts]
bool[2] stuck                # the axis is at rest (stuck) at t_k
