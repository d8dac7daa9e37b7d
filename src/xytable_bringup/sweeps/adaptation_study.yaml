name: adaptation_study
description: >
  The stability boundary and the convergence of the adaptation from unknown parameters (0 %):
  the convergence-time rule's T_a against the sample rate, for the diagonal gain (one per
  parameter) and the covariance gain (the running regressor covariance), over 20
  torque-ripple seeds, with the controller's defaults otherwise (docs/adaptation/report.md,
  ./xytable study).
scenario: full-unknown-adaptive
cycles: 4
sample_rate_hz: 200
engine: numba
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
grid:
  controller.adaptation.convergence_time_s: [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0]
  sample_rate_hz: [200, 500, 1000]
  controller.adaptation.gain: [diagonal, covariance]
quick:
  grid:
    controller.adaptation.convergence_time_s: [0.3, 1.0]
    sample_rate_hz: [200]
    controller.adaptation.gain: [diagonal, covariance]
  seeds: [1, 2]
  cycles: 2
