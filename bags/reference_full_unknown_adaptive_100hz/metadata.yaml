rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    clock_mode: lockstep
    cycles: '2'
    hardware: emulator
    parameters: '{"xytable_hw_sim": {"clock_mode": "lockstep", "sample_rate_hz": 100.0,
      "seed": 7, "ripple_enabled": true, "initial_position_m": [0.8445041867912629,
      0.6050144175636353], "max_samples": 976, "setpoint_timeout_s": 0.05, "lockstep_timeout_s":
      2.0, "required_subscribers": 2, "start_timeout_s": 30.0, "da_min": -2048, "da_max":
      2047, "diagnostics_period_s": 1.0, "table2_file": "", "frame_id": "xytable",
      "plant.x.mass_kg": 46.5, "plant.x.coulomb_pos_n": 45.0, "plant.x.coulomb_neg_n":
      45.0, "plant.x.viscous_pos_nspm": 6.0, "plant.x.viscous_neg_nspm": 6.0, "plant.x.periodic_pos_n":
      12.5, "plant.x.periodic_neg_n": 12.5, "plant.x.periodic_freq_radpm": 103.09278350515463,
      "plant.x.periodic_phase_pos_rad": -84.02061855670102, "plant.x.periodic_phase_neg_rad":
      -86.08247422680412, "plant.x.ripple_n": 6.25, "plant.x.da_gain_counts_per_n":
      8.0605, "plant.x.encoder_offset_m": 0.28, "plant.x.encoder_scale_m_per_count":
      3.5316e-06, "plant.y.mass_kg": 4.3, "plant.y.coulomb_pos_n": 12.5, "plant.y.coulomb_neg_n":
      12.5, "plant.y.viscous_pos_nspm": 10.0, "plant.y.viscous_neg_nspm": 10.0, "plant.y.periodic_pos_n":
      3.5, "plant.y.periodic_neg_n": 3.5, "plant.y.periodic_freq_radpm": 95.23809523809523,
      "plant.y.periodic_phase_pos_rad": -75.23809523809524, "plant.y.periodic_phase_neg_rad":
      -78.09523809523809, "plant.y.ripple_n": 2.5, "plant.y.da_gain_counts_per_n":
      31.8878, "plant.y.encoder_offset_m": 1.17, "plant.y.encoder_scale_m_per_count":
      1.62999e-05, "wait_for_subscribers": ["/table/truth=1", "/controller/state=1",
      "/table/setpoint=2", "/trajectory/reference=2", "/clock=1", "/diagnostics=1",
      "/trajectory/request=1"], "recorder_lag_limit": 400}, "xytable_controller":
      {"sample_rate_hz": 100.0, "mode": "adaptive", "friction_model": "full", "direction_dependent":
      true, "initial_fraction": 0.0, "initial_parameters_file": "", "save_parameters_file":
      "", "omega_c_rad_s": 25.132741228718345, "beta_c": 0.7, "da_min": -2048, "da_max":
      2047, "reference_wait_s": 5.0, "adaptation.convergence_time_s": 1.0, "adaptation.detune":
      1.0, "adaptation.design_velocity_rms_mps": 0.5077706251520011, "adaptation.design_accel_rms_mps2":
      1.8230576496693398, "adaptation.gains": "", "adaptation.freeze_on_saturation":
      false, "adaptation.projection": false, "adaptation.projection_factor": 3.0,
      "adaptation.dead_zone_mps": 0.0, "adaptation.leakage_per_s": 0.0, "kalman.model":
      "ca", "kalman.process_noise": 200.0, "calibration.x.encoder_offset_m": 0.28,
      "calibration.x.encoder_scale_m_per_count": 3.5316e-06, "calibration.x.da_gain_counts_per_n":
      8.0605, "calibration.y.encoder_offset_m": 1.17, "calibration.y.encoder_scale_m_per_count":
      1.62999e-05, "calibration.y.da_gain_counts_per_n": 31.8878, "nominal.x.mass_kg":
      46.5, "nominal.x.coulomb_pos_n": 45.0, "nominal.x.coulomb_neg_n": 45.0, "nominal.x.viscous_pos_nspm":
      6.0, "nominal.x.viscous_neg_nspm": 6.0, "nominal.x.periodic_pos_n": 12.5, "nominal.x.periodic_neg_n":
      12.5, "nominal.x.periodic_phase_pos_rad": -84.02061855670104, "nominal.x.periodic_phase_neg_rad":
      -86.08247422680412, "nominal.x.periodic_freq_radpm": 103.09278350515464, "nominal.y.mass_kg":
      4.3, "nominal.y.coulomb_pos_n": 12.5, "nominal.y.coulomb_neg_n": 12.5, "nominal.y.viscous_pos_nspm":
      10.0, "nominal.y.viscous_neg_nspm": 10.0, "nominal.y.periodic_pos_n": 3.5, "nominal.y.periodic_neg_n":
      3.5, "nominal.y.periodic_phase_pos_rad": -75.23809523809524, "nominal.y.periodic_phase_neg_rad":
      -78.0952380952381, "nominal.y.periodic_freq_radpm": 95.23809523809524}, "xytable_trajectory":
      {"sample_rate_hz": 100.0, "center_x_m": 0.8, "center_y_m": 0.8, "radius_m":
      0.2, "omega_rad_s": 3.5903916041026207, "psi0_rad": 1.5707963267948966, "cycle_s":
      3.5, "cycles": 2, "run_in_s": 1.0, "start_hold_s": 0.25, "end_hold_s": 0.5,
      "chunk_samples": 100, "lookahead_s": 1.0}, "xytable_recorder": {"flush_period_s":
      0.25, "linger_s": 0.5, "compression": "zstd", "use_sim_time": true}}'
    project_version: 0.1.0
    ripple: 'true'
    sample_rate_hz: '100.0'
    scenario: full-unknown-adaptive
    seed: '7'
    sets: '["recorder.compression=zstd"]'
    total_samples: '976'
  duration:
    nanoseconds: 9760000000
  files:
  - duration:
      nanoseconds: 9760000000
    message_count: 4900
    path: reference_full_unknown_adaptive_100hz.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 4900
  relative_file_paths:
  - reference_full_unknown_adaptive_100hz.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 978
    topic_metadata:
      name: /clock
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 978
    topic_metadata:
      name: /table/encoder
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: xytable_msgs/msg/EncoderSample
      type_description_hash: 
        RIHS01_271988f6dc24109639427dd7c144682dc9514235026224b763bfd7ab0c14fa93
  - message_count: 976
    topic_metadata:
      name: /table/setpoint
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: xytable_msgs/msg/AmplifierSetpoint
      type_description_hash: 
        RIHS01_516f215beb6bed18a25ed97ad627888fa001fd087d20c812f6f8905b7efd26aa
  - message_count: 978
    topic_metadata:
      name: /table/truth
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: xytable_msgs/msg/PlantTruth
      type_description_hash: 
        RIHS01_be1133d4731697b83bbe021a5cf0c434d5dabc54fd8ad95bdb5f923817eedb20
  - message_count: 10
    topic_metadata:
      name: /trajectory/reference
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 200
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: xytable_msgs/msg/ReferenceChunk
      type_description_hash: 
        RIHS01_92bb3b00810e59b7f60aa6116aa1e539b00d93aac55cd2cf2749ed6abc9ac345
  - message_count: 976
    topic_metadata:
      name: /controller/state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: xytable_msgs/msg/ControllerState
      type_description_hash: 
        RIHS01_06c84e20a13afa4d5d84e28857df491cdeb0fe6fbc9dd482a58e3227b54dbec9
  - message_count: 4
    topic_metadata:
      name: /diagnostics
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 100
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: diagnostic_msgs/msg/DiagnosticArray
      type_description_hash: 
        RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
  version: 9
