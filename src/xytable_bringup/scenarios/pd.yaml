# Scenario pd: PD feedback: theta^ = 0, no adaptation (Figs. 7 top, 8).
# Read by ./xytable run --scenario and ros2 launch xytable_bringup rig.launch.py scenario:=...
order: 1
description: 'PD feedback: theta^ = 0, no adaptation (Figs. 7 top, 8)'
controller:            # overrides of the controller's packaged parameters
  mode: pd
