# Scenario full: full extended model, nominal, fixed (Fig. 5 top).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 6
description: 'full extended model, nominal, fixed (Fig. 5 top)'
controller:            # overrides of the controller's packaged parameters
  mode: fixed
  friction_model: full
  direction_dependent: true
  initial_fraction: 1.0
