"""Offline analysis of xytable bags: per-cycle tracking error, parameter convergence, effort, timing; PNG figures in the manner of the paper."""
