xytable_recorder:
  ros__parameters:
    compression: zstd
    flush_period_s: 0.25
    linger_s: 0.5
    use_sim_time: true
