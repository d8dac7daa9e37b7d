name: floor
description: >
  The fixed-nominal floor (scenario full: the exact nominal model, no adaptation) against the
  two choices of the loop that the ablation found to matter most: what the Kalman prediction
  takes as its force and which velocity decides the friction model's direction; 20 seeds,
  three sample rates (docs/adaptation/report.md, ./xytable study).
scenario: full
cycles: 4
sample_rate_hz: 200
engine: numba
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
grid:
  controller.kalman.input: [commanded, net]
  controller.friction_switch: [estimate, reference]
  sample_rate_hz: [200, 500, 1000]
quick:
  grid:
    controller.kalman.input: [commanded, net]
    sample_rate_hz: [200]
  seeds: [1]
  cycles: 2
