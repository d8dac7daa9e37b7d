name: appendix_stability
description: >
  The same map on the Appendix plant (the paper's simulation model), for the comparison
  with the rig: T_a of the convergence-time rule against the gain
  (diagonal, covariance) and the robust options (none, projection, leakage, a dead zone), from
  unknown parameters (0 %), 5 seeds, compiled engine.
scenario: full-unknown-adaptive
plant: appendix
cycles: 4
sample_rate_hz: 200
engine: numba
seeds: [1, 2, 3, 4, 5]
grid:
  controller.adaptation.convergence_time_s: [0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0]
  controller.adaptation.gain: [diagonal, covariance]
  robust: [none, projection, leakage, dead_zone]
quick:
  grid:
    controller.adaptation.convergence_time_s: [0.2, 1.0]
    controller.adaptation.gain: [covariance]
    robust: [none]
  seeds: [1]
  cycles: 2
