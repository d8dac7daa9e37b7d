# Scenario full-80: full model, 80 % of nominal, fixed (Fig. 6 top).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 8
description: 'full model, 80 % of nominal, fixed (Fig. 6 top)'
controller:            # overrides of the controller's packaged parameters
  mode: fixed
  friction_model: full
  direction_dependent: true
  initial_fraction: 0.8
