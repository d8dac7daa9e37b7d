# Table 2 of de Jager, "Improving the tracking performance of mechanical systems by adaptive
# extended friction compensation": the simulation model parameters, verbatim, in the paper's
# units. This file is the emulator's truth. The one conversion to SI is
# xytable_hw_sim.table2.axis_params_from_table2(); nothing else reads these numbers.
# Where the paper lists a single value for "+ = -", both entries carry it.
x:
  theta_kg: 46.5              # inertia theta_1 [kg]
  a_c_pos_mN: 45000.0         # Coulomb friction a_c+ [mN]
  a_c_neg_mN: 45000.0         # Coulomb friction a_c- [mN]
  a_v_pos_mNs_per_mm: 6.0     # viscous friction a_v+ [mN s/mm]
  a_v_neg_mNs_per_mm: 6.0     # viscous friction a_v- [mN s/mm]
  b_p_pos_mN: 12500.0         # periodic friction amplitude b_p+ [mN]
  b_p_neg_mN: 12500.0         # periodic friction amplitude b_p- [mN]
  omega_p_rad_per_mm: 0.10309278350515463   # spatial frequency omega_p = 1/9.7 [rad/mm]
  phi_pos_over_omega_mm: -815.0   # phase phi_p+ / omega_p [mm]
  phi_neg_over_omega_mm: -835.0   # phase phi_p- / omega_p [mm]
  a_n_mN: 6250.0              # torque-ripple amplitude a_n [mN]
  K_counts_per_mN: 0.0080605  # amplifier gain K: setpoint / force [counts/mN]
  off_mm: 280.0               # encoder offset [mm]
  fac_mm_per_count: 0.0035316 # encoder scale [mm/count]
y:
  theta_kg: 4.3
  a_c_pos_mN: 12500.0
  a_c_neg_mN: 12500.0
  a_v_pos_mNs_per_mm: 10.0
  a_v_neg_mNs_per_mm: 10.0
  b_p_pos_mN: 3500.0
  b_p_neg_mN: 3500.0
  omega_p_rad_per_mm: 0.09523809523809523   # 1/10.5 [rad/mm]
  phi_pos_over_omega_mm: -790.0
  phi_neg_over_omega_mm: -820.0
  a_n_mN: 2500.0
  K_counts_per_mN: 0.0318878
  off_mm: 1170.0
  fac_mm_per_count: 0.0162999
