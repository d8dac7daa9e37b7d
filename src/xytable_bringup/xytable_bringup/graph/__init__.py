"""The node graph of a run: what a run is (run, run_params, scenarios), the hardware kinds
(hardware_kinds), its processes or one composed process (processes, nodes, rig_container),
the supervisor and the verdict (supervisor, results), the fault injector node."""
