# Scenario full-80-adaptive: full model, from 80 % of nominal, adaptive (Fig. 6 bottom).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 9
description: 'full model, from 80 % of nominal, adaptive (Fig. 6 bottom)'
controller:            # overrides of the controller's packaged parameters
  mode: adaptive
  friction_model: full
  direction_dependent: true
  initial_fraction: 0.8
