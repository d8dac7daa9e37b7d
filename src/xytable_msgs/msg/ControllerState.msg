# The controller's internal state, published once per encoder sample (for analysis and tuning).
#
# Parameter vector layout (18 entries, SI units), following Section 2.4 of the paper:
#   [0] theta_1  x inertia [kg]            [1] theta_2  y inertia [kg]
#   [2..5]   x, positive velocity: a_c+ [N], a_v+ [N s/m], a_p1+ [N], a_p2+ [N]
#   [6..9]   y, positive velocity: a_c+ [N], a_v+ [N s/m], a_p1+ [N], a_p2+ [N]
#   [10..13] x, negative velocity: a_c- [N], a_v- [N s/m], a_p1- [N], a_p2- [N]
#   [14..17] y, negative velocity: a_c- [N], a_v- [N s/m], a_p1- [N], a_p2- [N]
# with g+(q, qd) = a_c+ + a_v+ qd + a_p1+ sin(w_p q) + a_p2+ cos(w_p q)   (qd >= 0)
#      g-(q, qd) = -a_c- + a_v- qd + a_p1- sin(w_p q) + a_p2- cos(w_p q)  (qd < 0).
# Terms a friction model class does not use stay 0; without direction dependence the + and -
# entries are equal.

uint8 MODE_PD = 0            # theta = 0, no adaptation
uint8 MODE_FIXED = 1         # model-based compensation, no adaptation
uint8 MODE_ADAPTIVE = 2      # Slotine-Li adaptation, eq. (7)
uint8 MODE_IDENTIFY = 3      # identification experiment (identify_node): phase = experiment phase
                             # (xytable_control.identification.PHASE_*), cycle = its segment

uint8 STATUS_OK = 0
uint8 STATUS_HOLD = 1        # bad or missing input: a safe (zero) output is being held
uint8 STATUS_STOPPED = 2     # hardware reported a fault or the end of the run

std_msgs/Header header       # stamp = sample instant t_k of the encoder sample used
uint64 sample                # encoder sample index k this state was computed from
uint8 mode                   # one of MODE_*
uint8 status                 # one of STATUS_*
string friction_model        # none | coulomb | viscous | full
bool direction_dependent     # separate + and - friction parameters
float64[2] position_measured # encoder position at t_k, scaled [m]
float64[2] position_desired  # desired position at t_k [m]
float64[2] tracking_error    # q_d - q at t_k, from the measurement [m]
float64[2] position_estimate # Kalman prediction of the position at t_(k+1) [m]
float64[2] velocity_estimate # Kalman prediction of the velocity at t_(k+1) [m/s]
float64[2] s                 # Slotine-Li s = qd_tilde + Lambda q_tilde at t_(k+1) [m/s]
float64[2] force             # commanded force f [N]
int32[2] da_command          # commanded setpoint, after saturation [DA counts]
bool[2] saturated            # force exceeded the converter range
float64[18] parameters       # adapted parameter vector, layout above
uint8 phase                  # ReferenceSample.PHASE_* of the reference at t_k
uint32 cycle                 # ReferenceSample.cycle of the reference at t_k
