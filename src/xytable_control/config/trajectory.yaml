# Parameters of the xytable trajectory node: eq. (8) plus the run-in/run-out time law. SI units.
xytable_trajectory:
  ros__parameters:
    sample_rate_hz: 200.0          # sample rate the reference is generated for [Hz]
    center_x_m: 0.8                # a [m]
    center_y_m: 0.8                # b [m]
    radius_m: 0.2                  # R_d [m]
    omega_rad_s: 3.5903916041026207   # omega_d = 4 pi / 3.5 [rad/s]
    psi0_rad: 1.5707963267948966   # psi_0: pi/2 circle, other values ellipse, 0 a line [rad]
    cycle_s: 3.5                   # duration of one cycle [s]
    cycles: 4                      # number of cycles
    run_in_s: 1.0                  # smooth run-in and run-out duration [s]
    start_hold_s: 0.25             # rest before the run-in [s]
    end_hold_s: 0.5                # rest after the run-out [s]
    chunk_samples: 100             # samples per published ReferenceChunk
    lookahead_s: 1.0               # keep the published reference this far ahead of the rig [s]
