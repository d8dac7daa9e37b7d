# Scenario coulomb: inertia + symmetric Coulomb compensation, nominal, fixed (Fig. 3 top).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 2
description: 'inertia + symmetric Coulomb compensation, nominal, fixed (Fig. 3 top)'
controller:            # overrides of the controller's packaged parameters
  mode: fixed
  friction_model: coulomb
  direction_dependent: false
  initial_fraction: 1.0
