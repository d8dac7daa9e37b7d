# Scenario full-adaptive: full extended model, from nominal, adaptive (Fig. 5 bottom).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 7
description: 'full extended model, from nominal, adaptive (Fig. 5 bottom)'
controller:            # overrides of the controller's packaged parameters
  mode: adaptive
  friction_model: full
  direction_dependent: true
  initial_fraction: 1.0
