"""Hardware emulation of the XY-table rig (the Appendix model of de Jager): encoder counts out, DA counts in, friction, torque ripple, quantization, sample clock, amplifier safety."""
