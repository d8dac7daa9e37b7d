"""Comparing the recorded runs of two bags."""
import numpy as np


def assert_same_streams(a, b) -> None:
    """Two RunData (xytable_analysis.bag_io) hold the same run: every encoder sample, the
    controller's state and parameters, the DA commands and the emulator's truth, bit for bit."""
    np.testing.assert_array_equal(a.encoder_sample, b.encoder_sample)
    np.testing.assert_array_equal(a.encoder_counts, b.encoder_counts)
    np.testing.assert_array_equal(a.state_sample, b.state_sample)
    np.testing.assert_array_equal(a.parameters, b.parameters)
    np.testing.assert_array_equal(a.da_command, b.da_command)
    np.testing.assert_array_equal(a.truth_position, b.truth_position)
