# Scenario viscous-adaptive: Coulomb + viscous, from nominal, adaptive (Fig. 4 bottom).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 5
description: 'Coulomb + viscous, from nominal, adaptive (Fig. 4 bottom)'
controller:            # overrides of the controller's packaged parameters
  mode: adaptive
  friction_model: viscous
  direction_dependent: true
  initial_fraction: 1.0
