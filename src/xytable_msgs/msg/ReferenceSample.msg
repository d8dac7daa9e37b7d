# The desired motion of the table at one sample instant (SI units, REP-103).

uint8 PHASE_RUN_IN = 0       # smooth run-in from rest onto the path
uint8 PHASE_PATH = 1         # on the periodic path of eq. (8)
uint8 PHASE_HOLD = 2         # holding the end point at rest

uint64 sample                # sample index k this reference belongs to (time t_k)
float64[2] position          # desired [x, y] position [m]
float64[2] velocity          # desired [x, y] velocity [m/s]
float64[2] acceleration      # desired [x, y] acceleration [m/s^2]
uint8 phase                  # one of PHASE_*
uint32 cycle                 # path cycle number, 1-based; 0 during the run-in
