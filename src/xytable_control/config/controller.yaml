# Parameters of the xytable controller node. SI units (REP-103).
#
# The nominal model below is the controller's own: it is the paper's design model (Table 2,
# stated in SI), which is what a control engineer would have from identification and data
# sheets. It is never read from the emulator's files; tests/test_nominal_model.py only checks
# that these numbers agree with the emulator's Table 2 so that "100 % nominal" means what the
# paper means.
xytable_controller:
  ros__parameters:
    sample_rate_hz: 200.0          # must equal the hardware's rate (checked on every sample) [Hz]
    mode: adaptive                 # pd | fixed | adaptive
    friction_model: full           # none | coulomb | viscous | full
    direction_dependent: true      # separate + and - friction parameter sets
    friction_switch: reference     # reference: sign of the reference velocity over the applied interval | estimate: of the estimated velocity (the paper)
    initial_fraction: 0.0          # theta^(t0) = fraction * nominal (1.0, 0.8, 0.0 in the paper)
    initial_parameters_file: ''    # YAML written at shutdown by a previous run ('' = none)
    save_parameters_file: ''       # where to write the adapted parameters at shutdown ('' = none)
    omega_c_rad_s: 25.132741228718345   # omega_c = 4 * 2 pi [rad/s] (Table 1)
    beta_c: 0.7                    # beta_c [-] (Table 1)
    da_min: -2048                  # lowest DA code [counts]
    da_max: 2047                   # highest DA code [counts]
    reference_wait_s: 0.0          # lockstep: wait this long (wall) for a missing reference [s]
    clock_mode: lockstep           # lockstep: every sample in order | realtime: the newest sample wins
    max_bridged_samples: 3         # missing encoder samples in a row bridged by prediction [samples]
    adaptation:
      convergence_time_s: 0.5      # T_a of the tuning rule [s]: chosen by docs/adaptation/report.md (./xytable study)
      detune: 1.0                  # divides every gain of the rule [-]
      design_velocity_rms_mps: 0.5077706251520011   # RMS speed of the design task [m/s]
      design_accel_rms_mps2: 1.8230576496693397     # RMS acceleration of the design task [m/s^2]
      gains: ''                    # 18 comma-separated Gamma^-1 entries ('' = tuning rule)
      gain: covariance             # covariance: the rule with the running regressor covariance | diagonal: one gain per parameter; chosen by docs/adaptation/report.md (./xytable study)
      covariance_memory_s: 3.5     # covariance gain: memory of the regressor covariance [s]
      freeze_on_saturation: false  # no adaptation while the DA command saturates (measured: no gain, off)
      projection: false            # keep theta^ within +-projection_factor * |nominal|
      projection_factor: 3.0       # [-]
      dead_zone_mps: 0.0           # no adaptation while |s| < dead zone [m/s]
      leakage_per_s: 0.0           # sigma-modification towards theta^(t0) [1/s]
    kalman:
      model: ca                    # ca (constant-acceleration disturbance) | cv (constant velocity)
      process_noise: 200.0         # ca: white jerk std [m/s^3]; cv: white acceleration std [m/s^2]
      mass_source: nominal         # inertia of the prediction: nominal | adapted (measured in kalman.py)
      input: net                   # force of the prediction: net (commanded less the model friction) | commanded (the paper)
    safety:                        # trips to zero current, latched (xytable_control/safety.py)
      following_error_m: [0.03, 0.03]   # |q_d - q| per axis [m]: PD peaks at ~11 mm, adaptive from 0 % at ~3 mm, R_d = 200 mm
      travel_min_m: [0.55, 0.55]   # soft limits [m]: the default task's extent +- 0.05 m
      travel_max_m: [1.05, 1.05]   #   (./xytable run sets them from the trajectory it runs)
    calibration:                   # data-sheet scaling of the rig
      x:
        encoder_offset_m: 0.28
        encoder_scale_m_per_count: 3.5316e-06
        da_gain_counts_per_n: 8.0605
      y:
        encoder_offset_m: 1.17
        encoder_scale_m_per_count: 1.62999e-05
        da_gain_counts_per_n: 31.8878
    nominal:
      x:
        mass_kg: 46.5
        coulomb_pos_n: 45.0
        coulomb_neg_n: 45.0
        viscous_pos_nspm: 6.0
        viscous_neg_nspm: 6.0
        periodic_pos_n: 12.5
        periodic_neg_n: 12.5
        periodic_phase_pos_rad: -84.02061855670104
        periodic_phase_neg_rad: -86.08247422680412
        periodic_freq_radpm: 103.09278350515464
      y:
        mass_kg: 4.3
        coulomb_pos_n: 12.5
        coulomb_neg_n: 12.5
        viscous_pos_nspm: 10.0
        viscous_neg_nspm: 10.0
        periodic_pos_n: 3.5
        periodic_neg_n: 3.5
        periodic_phase_pos_rad: -75.23809523809524
        periodic_phase_neg_rad: -78.0952380952381
        periodic_freq_radpm: 95.23809523809524
