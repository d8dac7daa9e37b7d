name: rig_stability
description: >
  The adaptation's stability map on the rig plant (the real rig's dynamics,
  xytable_hw_sim/config/plants/rig.yaml): T_a of the convergence-time rule against the gain
  (diagonal, covariance) and the robust options (none, projection, leakage, a dead zone), from
  unknown parameters (0 %), 5 seeds; the Python engine (the compiled one mirrors the Appendix
  plant only). ./xytable reproduce --plant rig reads it (docs/rig/experiments.md).
scenario: full-unknown-adaptive
plant: rig
cycles: 4
sample_rate_hz: 200
engine: python
seeds: [1, 2, 3, 4, 5]
grid:
  controller.adaptation.convergence_time_s: [0.1, 0.15, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0]
  controller.adaptation.gain: [diagonal, covariance]
  robust: [none, projection, leakage, dead_zone]
quick:
  grid:
    controller.adaptation.convergence_time_s: [0.2, 1.0]
    controller.adaptation.gain: [covariance]
    robust: [none]
  seeds: [1]
  cycles: 2
