"""The per-cycle tables of a faulted run: the encoder and the truth tables leave out the same
cycles, whether the hardware latched a fault while the controller ran on or the controller
stopped first (a safety trip) and the hardware's watchdog latched later."""
import numpy as np

from xytable_analysis.bag_io import RunData
from xytable_analysis.metrics import cycles_from_encoder, cycles_from_truth, faulted_cycles


def _run(n=1000, cycle_len=300, state_until=None, fault_from=None) -> RunData:
    k = np.arange(n)
    run = RunData(path='synthetic')
    run.ref_sample, run.ref_phase = k, np.where(k < 100, 0, 1)
    run.ref_cycle = np.where(k < 100, 0, 1 + (k - 100) // cycle_len)
    run.ref_position = np.full((n, 2), 0.8)
    run.encoder_sample = k
    run.encoder_counts = np.zeros((n, 2), dtype=np.int64)
    run.encoder_status = np.zeros(n, dtype=np.int64)
    if fault_from is not None:
        run.encoder_status[fault_from:] = 1
    last = n if state_until is None else state_until
    run.state_sample = k[:last]
    run.phase, run.cycle = run.ref_phase[:last], run.ref_cycle[:last]
    run.status = np.zeros(last, dtype=np.int64)
    run.tracking_error = np.full((last, 2), 1e-3)
    run.truth_sample = k
    run.truth_position = np.full((n, 2), 0.8 - 1e-3)
    return run


def _faulted(rows):
    return sorted(r['cycle'] for r in rows if r.get('faulted'))


def test_a_clean_run_evaluates_every_cycle_in_both_tables():
    run = _run()
    assert faulted_cycles(run) == {}
    assert [r['cycle'] for r in cycles_from_encoder(run)] == [1, 2, 3]
    assert [r['cycle'] for r in cycles_from_truth(run)] == [1, 2, 3]


def test_a_controller_that_stopped_before_the_hardware_fault_leaves_out_the_same_cycles():
    # the controller's last state at sample 467 (cycle 2), the hardware's watchdog at 520
    run = _run(state_until=468, fault_from=520)
    assert faulted_cycles(run) == {2: 468, 3: 700}
    assert _faulted(cycles_from_encoder(run)) == _faulted(cycles_from_truth(run)) == [2, 3]
    enc = {r['cycle']: r for r in cycles_from_encoder(run)}
    assert enc[1]['y_max_mm'] > 0 and not enc[1].get('faulted')


def test_a_hardware_fault_under_a_running_controller_starts_at_the_fault():
    run = _run(fault_from=750)
    assert faulted_cycles(run) == {3: 750}
    assert _faulted(cycles_from_encoder(run)) == _faulted(cycles_from_truth(run)) == [3]
