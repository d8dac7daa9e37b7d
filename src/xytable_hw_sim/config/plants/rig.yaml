# The `rig` plant: the Appendix model (Table 2) with the real rig's dynamics that the paper
# names but does not quantify (Section 6, notes to Table 2). Every value below is an ASSUMPTION,
# chosen so that the paper's experimental statements hold on it (docs/rig/experiments.md
# checks each one with computed verdicts). The reasoning, per value:
#
# - Flexible transmission, 12 Hz, damping ratio 0.1, 0.47 of the inertia on the motor side.
#   Paper: "the first unmodeled resonant mode for x and y direction is quite close" to the
#   8 Hz bandwidth; "increasing the feedback gains ... readily caused unacceptable input
#   signals, eventually leading to repeated instances of saturation". The belts are tied to
#   the slides by "pre-loaded springs [that] are not very stiff". 12 Hz is 1.5x the
#   bandwidth. Lightly damped springs and belts give 0.1. The motor side (rotor, belt wheel,
#   for x the 60/13 transmission, the belt) takes about half of theta.
#   Chosen with the project's own controller (its Kalman prediction and PD), by trying values
#   in headless runs: with these the paper's gains are stable and twice omega_c saturates the
#   converter repeatedly (docs/rig/report.md computes both). The motor share decides how much
#   the adapted inertia's velocity feedback (theta^ Lambda, on top of K_v) costs at the
#   resonance: with 0.5 fast adaptation stayed stable; with 0.45 an adaptation of the
#   Coulomb model alone (Fig. 9) oscillated at any T_a that converges within a few cycles;
#   with 0.4 even the converged adaptive loop did not. 0.47 lies between. The encoder is on
#   the motor shaft, as on the rig (Section 2.1: "code-wheels are mounted on the motor
#   shafts").
# - Friction where the paper puts it. The periodic part comes from "the shaft and bearings"
#   of the motor: motor side. The Coulomb and viscous friction of the slides: half on the
#   carriage, beyond the spring. This alone makes the adapted model structurally incomplete,
#   as on the rig: it is what limits the adaptive result, by an improvement factor near the
#   paper's 12.
# - Backlash, 0.2 mm. Paper: "backlash has been observed, but is not modeled". A fraction of
#   a belt tooth's play; small against the 0.25 mm the Appendix reproduction reaches, so that
#   it shows without dominating.
# - Low-velocity friction (Stribeck), breakaway 1.4 x Coulomb, decaying over 5 mm/s. Paper:
#   "the model does not contain a specific low velocity friction term". A breakaway 30-50 %
#   above the Coulomb level and a Stribeck velocity of millimetres a second are typical of
#   lubricated slides (Armstrong-Helouvry 1991, the paper's reference for friction).
# - Coulomb drift, within +-10 %, RMS rate 0.02 / sqrt(s). Paper: the Coulomb friction
#   "changes with time and [its] determination is not very repeatable". About +-4 % over a
#   17.5 s run, the bound over a long session.
# - Current loop, first order, 300 Hz. Paper: "actuator and sensor dynamics are not
#   included". A PWM current amplifier with a few hundred Hz of bandwidth: 8 degrees of phase
#   at 40 Hz, near the resonance where the loop is tight.
# - No extra transport delay. The contract's one sample of computation delay is the paper's,
#   which its Kalman filter compensates ("to compensate for the time delay incurred by the
#   controller computations").
rig.delay_samples: 0
rig.x.resonance_hz: 12.0
rig.x.resonance_damping: 0.1
rig.x.motor_mass_fraction: 0.47
rig.x.encoder_side: motor
rig.x.carriage_friction_share: 0.5
rig.x.backlash_m: 0.0002
rig.x.stribeck_ratio: 1.4
rig.x.stribeck_velocity_mps: 0.005
rig.x.coulomb_drift: 0.1
rig.x.coulomb_drift_rate_per_s: 0.02
rig.x.current_loop_hz: 300.0
rig.x.current_loop_order: 1
rig.y.resonance_hz: 12.0
rig.y.resonance_damping: 0.1
rig.y.motor_mass_fraction: 0.47
rig.y.encoder_side: motor
rig.y.carriage_friction_share: 0.5
rig.y.backlash_m: 0.0002
rig.y.stribeck_ratio: 1.4
rig.y.stribeck_velocity_mps: 0.005
rig.y.coulomb_drift: 0.1
rig.y.coulomb_drift_rate_per_s: 0.02
rig.y.current_loop_hz: 300.0
rig.y.current_loop_order: 1
