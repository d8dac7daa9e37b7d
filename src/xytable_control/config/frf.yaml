# Parameters of the frequency-response experiment (./xytable frf; the identification node with
# experiment: frf, xytable_control/frf_experiment.py). SI units. The scaling is the rig's data
# sheet, as in controller.yaml; nothing here is a model of the table: that is what it measures.
xytable_frf:
  ros__parameters:
    sample_rate_hz: 200.0          # must equal the hardware's rate [Hz]
    axes: y                        # x | y | both (x first)
    clock_mode: lockstep           # lockstep: every sample in order | realtime: the newest wins
    hold_s: 0.4                    # rest between strokes [s]
    # The multisine: a 4 s period (bins 0.25 Hz apart), its lines every 1 Hz on the bins
    # 4 j + 1 (1.25, 2.25, ... 59.25 Hz). The stroke speeds below put the periodic friction's
    # tone on a bin 4 j + 2 (2.5 Hz): it, its harmonics (4 j, 4 j + 2) and the sidebands it
    # makes of each line as the excitation moves the axis (4 j + 3, 4 j - 1) all fall on bins
    # the multisine leaves empty, not on the lines it measures.
    period_s: 4.0
    f_min_hz: 1.25
    f_max_hz: 60.0
    line_spacing_hz: 1.0
    flat_below_hz: 15.0            # amplitudes ~ sqrt(f) above, flat below [Hz]
    settle_s: 0.5                  # the start of each cruise the analysis leaves out [s]
    da_min: -2048                  # lowest DA code [counts]
    da_max: 2047                   # highest DA code [counts]
    calibration:                   # data-sheet scaling of the rig (as controller.yaml)
      x:
        encoder_offset_m: 0.28
        encoder_scale_m_per_count: 3.5316e-06
        da_gain_counts_per_n: 8.0605
      y:
        encoder_offset_m: 1.17
        encoder_scale_m_per_count: 1.62999e-05
        da_gain_counts_per_n: 31.8878
    experiment:
      x:
        window_m: [0.35, 1.25]     # strokes stay inside [lo, hi] [m]
        # cruise speed [m/s]: the friction keeps one sign under the excitation, and
        # v omega_p / 2 pi = 2.5 Hz (omega_p = 1 / 9.7 mm, the belt wheel's, known from its
        # geometry): the periodic friction's tone on a bin 4 j + 2
        velocity_mps: 0.152367
        accel_mps2: 1.0            # acceleration of the strokes [m/s^2]
        excitation_rms_n: 15.0     # RMS of the multisine force (0.3 m/s^2 on 46.5 kg; more makes the
                                   # flexible axis nonlinear, as on y) [N]
        strokes: 16                # constant-velocity strokes, alternating direction
        kp_npm: 15000.0            # position loop: a stabilising PD, stiff enough that the
        kd_nspm: 1000.0            # periodic friction moves the axis little [N/m], [N s/m]
      y:
        window_m: [0.35, 1.25]
        velocity_mps: 0.164934     # v omega_p / 2 pi = 2.5 Hz with omega_p = 1 / 10.5 mm
        accel_mps2: 1.0
        excitation_rms_n: 7.0      # about 1.6 m/s^2 on 4.3 kg: more would make the flexible axis
                                   # nonlinear (the carriage, beyond the spring, slips back) [N]
        strokes: 16
        kp_npm: 1500.0
        kd_nspm: 100.0
