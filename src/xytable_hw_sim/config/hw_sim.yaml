# Parameters of the xytable hardware emulator (sim_node). SI units. The plant's true friction,
# inertia and scaling parameters come from table2.yaml (converted to SI in table2.py) and can be
# overridden here or with --set, e.g.  plant.y.coulomb_pos_n: 13.0
xytable_hw_sim:
  ros__parameters:
    clock_mode: lockstep          # lockstep | realtime
    sample_rate_hz: 200.0         # sample rate [Hz], 100 .. 2000
    seed: 1                       # torque-ripple generator seed
    ripple_enabled: true          # torque ripple 2 a_n (rand - 0.5) on/off
    max_samples: 0                # stop after this many samples (0: run until shut down)
    travel_limits_m: [0.3, 1.3, 0.3, 1.3]   # end stops [x_min, x_max, y_min, y_max] [m]: the 1 x 1 m working area
    setpoint_timeout_s: 0.05      # realtime watchdog: no valid setpoint for this long -> fault [s]
    lockstep_timeout_s: 2.0       # lockstep: controller silent this long (wall) -> fault [s]
    required_subscribers: 1       # start sampling once this many nodes subscribe to table/encoder
    start_timeout_s: 30.0         # give up waiting for subscribers after this long (wall) [s]
    finish_linger_s: 0.5          # after the last sample, stay this long (wall) [s]
    da_min: -2048                 # lowest DA code [counts] (12-bit converter)
    da_max: 2047                  # highest DA code [counts]
    diagnostics_period_s: 1.0     # /diagnostics period (wall clock) [s]
    start_paused: false           # lockstep: hold the clock at sample 0 until ~/step or ~/resume
    fault:                        # fault injection (off): an obstacle that blocks one axis
      obstacle_axis: ""           # "" none | x | y
      obstacle_position_m: 1.0    # where it is on that axis [m]
      obstacle_from_s: 0.0        # it appears this long after sampling starts (sample clock) [s]
