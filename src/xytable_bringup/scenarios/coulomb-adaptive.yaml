# Scenario coulomb-adaptive: inertia + symmetric Coulomb, from nominal, adaptive (Fig. 3 bottom).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 3
description: 'inertia + symmetric Coulomb, from nominal, adaptive (Fig. 3 bottom)'
controller:            # overrides of the controller's packaged parameters
  mode: adaptive
  friction_model: coulomb
  direction_dependent: false
  initial_fraction: 1.0
