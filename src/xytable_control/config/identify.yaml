# Parameters of the friction identification node (identify_node): the experiment of Section 2.3
# (xytable_control/identification.py). SI units. The scaling is the rig's data sheet, as in
# controller.yaml; nothing here is a friction or inertia value: those are what it measures.
xytable_identify:
  ros__parameters:
    sample_rate_hz: 200.0          # must equal the hardware's rate [Hz]
    axes: both                     # x | y | both (x first)
    clock_mode: lockstep           # lockstep: every sample in order | realtime: the newest wins
    hold_s: 0.4                    # rest between strokes [s]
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
        window_m: [0.35, 1.25]     # strokes stay inside [lo, hi]: the 1 m travel less 5 cm a side [m]
        velocity_levels_mps: [0.15, 0.5, 0.8, 1.0, 1.2]   # cruise speeds of the constant-velocity strokes
        accel_mps2: 3.5            # acceleration of the strokes (below DA saturation with 46.5 kg) [m/s^2]
        repeats: 4                 # strokes per speed and direction (a_v +-: 95 % interval ~3.5 %)
        force_levels_n: [60.0, 80.0, 100.0]   # constant-DA strokes (the paper's experiment) [N]
        force_slot_s: 3.0          # length of one constant-DA stroke with its stop [s]
        kp_npm: 20000.0            # position loop, tuned by hand for ~20 rad/s on 46.5 kg [N/m]
        kd_nspm: 1500.0            # [N s/m]
      y:
        window_m: [0.35, 1.25]
        velocity_levels_mps: [0.1, 0.2, 0.35, 0.5, 0.7, 0.9]
        accel_mps2: 4.0
        repeats: 1
        force_levels_n: [16.0, 20.0, 25.0]
        force_slot_s: 3.0
        kp_npm: 2000.0             # ~21 rad/s on 4.3 kg
        kd_nspm: 120.0
