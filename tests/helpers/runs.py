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


def encoder_samples_written(bag: str) -> int:
    """How many encoder samples the recorder of a running run has written, by its progress
    file (at its last flush, every 0.25 s): how far a run is, which the bag's size no longer
    says (the reference path and chunks are written before the first sample)."""
    from xytable_bag.repair import recorder_progress
    doc = recorder_progress(bag) or {}
    return int((doc.get('messages') or {}).get('/table/encoder', 0))
