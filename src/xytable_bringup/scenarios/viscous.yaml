# Scenario viscous: Coulomb + viscous, direction dependent, nominal, fixed (Fig. 4 top).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 4
description: 'Coulomb + viscous, direction dependent, nominal, fixed (Fig. 4 top)'
controller:            # overrides of the controller's packaged parameters
  mode: fixed
  friction_model: viscous
  direction_dependent: true
  initial_fraction: 1.0
