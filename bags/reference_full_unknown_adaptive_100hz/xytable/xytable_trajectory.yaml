xytable_trajectory:
  ros__parameters:
    center_x_m: 0.8
    center_y_m: 0.8
    chunk_samples: 100
    cycle_s: 3.5
    cycles: 2
    end_hold_s: 0.5
    lookahead_s: 1.0
    omega_rad_s: 3.5903916041026207
    psi0_rad: 1.5707963267948966
    radius_m: 0.2
    run_in_s: 1.0
    sample_rate_hz: 100.0
    start_hold_s: 0.25
