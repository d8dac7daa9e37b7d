# The `appendix` plant: the paper's simulation model (Appendix, Table 2), every effect of the
# real rig off. The default everywhere a run is started.
{}
