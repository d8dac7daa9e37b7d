# Friction and inertia identified by ./xytable identify (xytable_analysis.identify).
# nominal: the controller's nominal model (./xytable run --nominal FILE); ci95: the
# half-widths of the 95 % intervals. Phases are in (-pi, pi] (the model uses them
# only through sin and cos).
nominal:
  x:
    mass_kg: 46.54273745844859
    coulomb_pos_n: 45.058655963765766
    coulomb_neg_n: 45.00879816402961
    viscous_pos_nspm: 5.9040302938396705
    viscous_neg_nspm: 6.011815336515228
    periodic_pos_n: 12.319749897115258
    periodic_neg_n: 12.245615167085814
    periodic_freq_radpm: 103.09830972638883
    periodic_phase_pos_rad: -2.342719112981515
    periodic_phase_neg_rad: 1.8782669551636182
  y:
    mass_kg: 4.2514640679586035
    coulomb_pos_n: 12.500392970061432
    coulomb_neg_n: 12.51826017293222
    viscous_pos_nspm: 10.02650355545569
    viscous_neg_nspm: 10.02975456464713
    periodic_pos_n: 3.47304556647196
    periodic_neg_n: 3.404642627915429
    periodic_freq_radpm: 95.26036419225585
    periodic_phase_pos_rad: 0.13752510193250544
    periodic_phase_neg_rad: -2.711902723183518
ci95:
  x:
    mass_kg: 0.031424282013438797
    coulomb_pos_n: 0.10820154067703114
    coulomb_neg_n: 0.10713923235540737
    viscous_pos_nspm: 0.20957047779285085
    viscous_neg_nspm: 0.20902154369338752
    periodic_pos_n: 0.10110736980607574
    periodic_neg_n: 0.10052013217172953
    periodic_freq_radpm: 0.020606385539527115
    periodic_phase_pos_rad: 0.008206933635052982
    periodic_phase_neg_rad: 0.008208663329704415
  y:
    mass_kg: 0.020700874175753028
    coulomb_pos_n: 0.05693734123972596
    coulomb_neg_n: 0.05777608130263337
    viscous_pos_nspm: 0.15012201738794484
    viscous_neg_nspm: 0.15081008720832767
    periodic_pos_n: 0.05181550029708517
    periodic_neg_n: 0.052862994101962955
    periodic_freq_radpm: 0.03955534659094984
    periodic_phase_pos_rad: 0.014919326367986917
    periodic_phase_neg_rad: 0.015526738010188619
identification:
  bag: runs/identify_s1
  seed: 1
  clock_mode: lockstep
  sample_rate_hz: 200.0
  hardware: emulator
  axes: both
  sets: []
  windows:
    x: 5174
    y: 2645
