# Scenario full-unknown-adaptive: full model, parameters unknown (0 %), adaptive (Fig. 7 bottom, Figs. 11-12): the headline experiment.
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 10
description: 'full model, parameters unknown (0 %), adaptive (Fig. 7 bottom, Figs. 11-12): the
  headline experiment'
default: true
controller:            # overrides of the controller's packaged parameters
  mode: adaptive
  friction_model: full
  direction_dependent: true
  initial_fraction: 0.0
