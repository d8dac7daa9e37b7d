name: adaptation_gains
description: >
  The adaptation's speed against its stability: the convergence-time rule's T_a and a common
  detune factor, from unknown parameters (0 %), over torque-ripple seeds.
scenario: full-unknown-adaptive
cycles: 4
sample_rate_hz: 200
engine: numba
seeds: [1, 2, 3, 4, 5]
grid:
  controller.adaptation.convergence_time_s: [0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0]
  sample_rate_hz: [200, 500, 1000]
quick:
  grid:
    controller.adaptation.convergence_time_s: [0.5, 2.0]
  seeds: [1, 2]
  cycles: 2
