"""A finished run's verdict from its bag: what tripped, and the per-cycle tracking table that
./xytable run prints (faulted cycles marked and not evaluated)."""
from __future__ import annotations

import sys

from xytable_bringup.graph.run import PreparedRun


def hardware_fault(run) -> str:
    """What tripped during a run ('' if nothing), from the bag's diagnostics: the controller's
    safety trip (following error, soft travel limit) and the fault the hardware latched."""
    hw = next((v for k, v in run.diagnostics.items() if k.startswith('xytable_hw')), {})
    trip = run.diagnostics.get('xytable_controller', {}).get('safety_trip', '')
    faults = str(hw.get('faults', '0'))
    parts = [f'controller safety trip, {trip}'] if trip else []
    faulted = run.encoder_sample[run.encoder_status == 1]      # EncoderSample.STATUS_FAULT
    if (faults.isdigit() and int(faults) > 0) or hw.get('fault') == 'True':
        message = hw.get('_message', '')
        parts.append('hardware: ' + (hw.get('fault_reason') or (
            message if message.startswith('FAULT') else
            'a latched fault (the hardware gave no reason; a board reports counts only)')))
    elif len(faulted):   # the encoder stream says so even where no diagnostics were recorded
        parts.append(f'hardware: encoder samples report a latched FAULT from sample '
                     f'{int(faulted.min())} on')
    return '; '.join(parts)


def print_result(prep: PreparedRun, out=sys.stdout) -> str:
    """Per-cycle table and the bag's path; returns the hardware's latched fault ('' if none)."""
    from xytable_analysis.bag_io import load_run
    from xytable_analysis.metrics import cycles_from_encoder, cycles_from_truth
    from xytable_analysis.report import cycle_table
    run = load_run(prep.bag)
    print(cycle_table(cycles_from_encoder(run), 'tracking error (encoder), per cycle:'), file=out)
    truth = cycles_from_truth(run)
    if truth:
        print(cycle_table(truth, 'true tracking error (emulator truth), per cycle:'), file=out)
    print(f'bag: {prep.bag}', file=out, flush=True)
    return hardware_fault(run)
